"""Tracking of smooth motion references: a C⁴ trapezoidal profile, reference derivatives, tracking metrics.

Backstepping (digest ``manipulator_bsmc.md`` §1.7) needs the position reference and its first three
derivatives (:func:`workbench.controllers.sliding_mode.reference_derivatives` takes them by CasADi
automatic differentiation in ``t``), so the reference must be C³:
:class:`~workbench.analysis.references.Sine` is smooth as it is, the corners of a
:class:`~workbench.analysis.references.TrapezoidalProfile` are rounded by
:class:`SmoothedTrapezoidalProfile`. :func:`simulate_tracking` runs a controller that carries its own
reference (the backstepping controllers) with :func:`~workbench.analysis.simulation.simulate`;
:func:`tracking_metrics` measures the response: tracking error, valve effort and chattering.
"""

from __future__ import annotations

from dataclasses import dataclass

import casadi as ca
import numpy as np

from workbench.analysis.references import Constant, Profile, TrapezoidalProfile
from workbench.analysis.simulation import TimeResponse, simulate
from workbench.errors import ParameterError
from workbench.plants.validation import require_non_negative, require_positive


def _ramp_integral(u):
    """Second integral of the smootherstep ``S(u) = 6u⁵ − 15u⁴ + 10u³`` (0 for u ≤ 0, 1 for u ≥ 1).

    ``∫∫S = u⁷/7 − u⁶/2 + u⁵/2`` on [0, 1] and ``1/7 + u(u − 1)/2`` beyond, so that the acceleration
    ``S`` is C², the position C⁴.
    """
    inside = u**5 * (u * (u / 7 - 0.5) + 0.5)
    beyond = 1 / 7 + u * (u - 1) / 2
    if isinstance(u, (ca.SX, ca.MX)):
        return ca.if_else(u <= 0, 0.0, ca.if_else(u < 1, inside, beyond))
    return 0.0 if u <= 0 else (inside if u < 1 else beyond)


@dataclass(frozen=True)
class SmoothedTrapezoidalProfile:
    """A :class:`~workbench.analysis.references.TrapezoidalProfile` with rounded corners, C⁴ in time.

    Every step of the trapezoid's acceleration (±``max_acceleration`` at the phase boundaries) is
    replaced by the smootherstep ``S(u) = 6u⁵ − 15u⁴ + 10u³``, ``u = (t − t_k)/τ``, rising over
    ``smoothing_time`` τ. This is the trapezoid convolved with the kernel ``S′(t/τ)/τ`` (unit area):
    distance, peak velocity and peak acceleration are kept (the last if the acceleration phase is at
    least τ), the jerk is bounded by ``1.875·max_acceleration/τ``, the motion lags the trapezoid by τ/2
    and ends τ later.

    Attributes
    ----------
    profile : TrapezoidalProfile
        The motion to smooth (distance m, velocity m/s, acceleration m/s², start s).
    smoothing_time : float
        τ in s (> 0).

    Examples
    --------
    >>> from workbench.analysis.references import TrapezoidalProfile
    >>> smooth = SmoothedTrapezoidalProfile(TrapezoidalProfile(distance=0.2, max_velocity=0.4,
    ...                                     max_acceleration=2.0, initial=0.4), smoothing_time=0.05)
    >>> round(float(smooth.value(2.0)), 12)
    0.6
    """

    profile: TrapezoidalProfile
    smoothing_time: float

    def __post_init__(self) -> None:
        require_positive(type(self).__name__, "smoothing_time", self.smoothing_time, "s")

    @property
    def _steps(self) -> tuple[tuple[float, float], ...]:
        """(time, sign) of the four acceleration steps of the trapezoid."""
        ramp, cruise, _ = self.profile.phases
        start = self.profile.time
        return ((start, 1.0), (start + ramp, -1.0), (start + ramp + cruise, -1.0), (start + 2 * ramp + cruise, 1.0))

    @property
    def duration(self) -> float:
        """Time from the start of the motion to rest, s."""
        return self._steps[-1][0] + self.smoothing_time - self.profile.time

    @property
    def breakpoints(self) -> tuple[float, ...]:
        times = {t + offset for t, _ in self._steps for offset in (0.0, self.smoothing_time)}
        return tuple(sorted(t for t in times if t > 0))

    def value(self, time):
        tau = self.smoothing_time
        sign = 1.0 if self.profile.distance >= 0 else -1.0
        shape = sum(step * _ramp_integral((time - t) / tau) for t, step in self._steps)
        return self.profile.initial + sign * self.profile.max_acceleration * tau**2 * shape


def simulate_tracking(servo, controller, duration: float, *, load_force: Profile = Constant(0.0),
                      initial=None, output_interval: float | None = None, rtol: float = 1e-8,
                      atol: float = 1e-10) -> TimeResponse:
    """:func:`~workbench.analysis.simulation.simulate` with the reference the controller carries.

    For a controller with a ``reference`` attribute (the backstepping controllers, whose feed-forward
    uses the reference's derivatives): the simulated command is then the one it was designed for.
    Arguments as for ``simulate``.
    """
    return simulate(servo, controller, controller.reference, duration, load_force=load_force, initial=initial,
                    output_interval=output_interval, rtol=rtol, atol=atol)


@dataclass(frozen=True)
class TrackingMetrics:
    """Tracking quality and valve effort of a response over a time window.

    Attributes
    ----------
    rms_error, max_error : float
        RMS and largest |position − reference|, m.
    rms_current : float
        RMS valve current, A.
    current_variation : float
        Total variation of the current per second, A/s (grows with chattering).
    high_frequency_fraction : float
        Share of the energy of the current (mean removed) above the cut-off frequency, in [0, 1]:
        the chattering measure.
    """

    rms_error: float
    max_error: float
    rms_current: float
    current_variation: float
    high_frequency_fraction: float


def tracking_metrics(response: TimeResponse, *, start: float = 0.0, cutoff: float = 50.0) -> TrackingMetrics:
    """Tracking error, valve effort and chattering of ``response`` from ``start`` on.

    Parameters
    ----------
    response : TimeResponse
    start : float
        Beginning of the window, s (e.g. after the initial transient).
    cutoff : float
        Frequency above which current energy counts as chattering, Hz (> 0).

    Returns
    -------
    TrackingMetrics
    """
    owner = "tracking_metrics"
    require_non_negative(owner, "start", start, "s")
    require_positive(owner, "cutoff", cutoff, "Hz")
    window = response.time >= start
    time = response.time[window]
    if time.size < 3:
        raise ParameterError("start", start, f"before the last samples of the response (ends at {response.time[-1]:g} s)",
                             owner)
    error = response.output("position")[window] - response.reference[window]
    current = response.output("current")[window]
    span = time[-1] - time[0]
    # the simulator's grid holds profile breakpoints as well: resample uniformly for the spectrum
    uniform = np.linspace(time[0], time[-1], time.size)
    spectrum = np.abs(np.fft.rfft(np.interp(uniform, time, current) - np.mean(current))) ** 2
    frequencies = np.fft.rfftfreq(uniform.size, d=uniform[1] - uniform[0])
    total = spectrum.sum()
    return TrackingMetrics(
        rms_error=float(np.sqrt(np.trapezoid(error**2, time) / span)),
        max_error=float(np.max(np.abs(error))),
        rms_current=float(np.sqrt(np.trapezoid(current**2, time) / span)),
        current_variation=float(np.sum(np.abs(np.diff(current))) / span),
        high_frequency_fraction=float(spectrum[frequencies > cutoff].sum() / total) if total > 0 else 0.0,
    )
