"""Frequency-domain and linear specs: margins, sensitivity, disk margin, bandwidth, stiffness, damping.

Measures come from the exact analysis (:mod:`workbench.analysis`); proxies are the smooth
constraints the CasADi tuner uses, written on real and imaginary parts (CasADi has no complex
type) at frequencies taken from the certified analysis of the current design — the crossover
frequencies become decision variables so the margin constraints are exact at the optimum.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import ClassVar

import casadi as ca
import numpy as np

from workbench.analysis.closed_loop import EVERY
from workbench.analysis.frequency import (
    frequency_grid,
    gain_crossovers,
    lowers_gain,
    peak,
    phase_crossovers,
    to_continuous,
)
from workbench.errors import ParameterError
from workbench.specs.base import Evidence, Proxy, Spec

#: |T|² at the −3 dB bandwidth, as :func:`workbench.analysis.frequency.bandwidth` measures it
HALF_POWER = 10 ** (-6 / 20)

#: phase crossovers with a gain margin this far above the limit are not pinned by the proxy, dB
UNPINNED_EXCESS_DB = 60.0


def _squared(pair):
    return pair[0] ** 2 + pair[1] ** 2


def _window(analysis, point: str, count: int = 40) -> np.ndarray:
    """Log grid from a decade below the gain crossover to past the phase crossover of the loop broken at
    ``point`` (proxy frequencies)."""
    margins = analysis.margins(point)
    low, high = margins.phase.frequency, margins.gain.frequency
    low = low / 10 if math.isfinite(low) else frequency_grid(analysis.loop.broken_at(point))[0] * 1e3
    high = high * 3 if math.isfinite(high) else low * 1e3
    return np.logspace(math.log10(low), math.log10(max(high, 10 * low)), count)


@dataclass(frozen=True, kw_only=True)
class LoopPointSpec(Spec):
    """A requirement on the loop broken at one point, or at every point (the default).

    Attributes
    ----------
    at : str
        ``"every"`` (certify at each loop-breaking point of the design and keep the worst), ``"valve_input"``,
        ``"position_feedback"`` or an inner feedback's name (``"pressure_feedback"``, …); see
        :func:`workbench.analysis.closed_loop.loop_points`.
    """

    at: str = EVERY

    def __post_init__(self) -> None:
        super().__post_init__()
        if not isinstance(self.at, str) or not self.at:
            raise ParameterError("at", self.at, f"{EVERY!r} or a loop-breaking point name", type(self).__name__)

    def points(self, analysis) -> tuple[str, ...]:
        """The points this spec is certified at; with ``every``, each distinct loop once (the valve input and
        the position feedback are one loop when the position is the only measured signal)."""
        if self.at != EVERY:
            return (self.at,)
        distinct, seen = [], set()
        for point in analysis.loop_points:
            loop = id(analysis.loop.broken_at(point))
            if loop not in seen:
                seen.add(loop)
                distinct.append(point)
        return tuple(distinct)

    def measure_point(self, analysis, point: str) -> float:
        """The measure with the loop broken at ``point``."""
        raise NotImplementedError

    def measure_at(self, evidence: Evidence) -> tuple[float, str]:
        values = [(self.measure_point(evidence.analysis, point), point) for point in self.points(evidence.analysis)]
        return max(values, key=lambda pair: self.normalized(float(pair[0])))

    def measure(self, evidence: Evidence) -> float:
        return self.measure_at(evidence)[0]

    def proxy(self, loop, evidence: Evidence) -> Proxy:
        proxy = Proxy()
        analysis = evidence.analysis
        for point in self.points(analysis):
            signal = analysis.loop.signal_of(point)
            part = self.point_proxy(lambda omega, signal=signal: loop.broken_loop_response(signal, omega),
                                    analysis, point)
            proxy.inequalities += part.inequalities
            proxy.equalities += part.equalities
            proxy.variables += part.variables
        return proxy

    def point_proxy(self, response, analysis, point: str) -> Proxy:
        """Smooth constraints on the loop broken at ``point``; ``response(ω)`` is its symbolic (Re, Im)."""
        raise NotImplementedError


@dataclass(frozen=True, kw_only=True)
class GainMarginSpec(LoopPointSpec):
    """Gain (amplitude) margin ≥ ``limit`` dB at the loop points ``at``, up and down (Rydberg eq. 4-25).

    The loop gain may rise by ``limit`` and, where a loop is stable only above some gain, fall by ``limit``.

    Proxy: at every phase crossover ω180 of the current design, a decision variable with
    ``Im L(jω180) = 0`` and ``−Re L(jω180)·10^(limit/20) ≤ 1`` (an upper crossover, |L| < 1) or
    ``−Re L(jω180) ≥ 10^(limit/20)`` (a lower one); exact at the optimum.
    Crossovers that appear during the solve are caught by the certificate and added on retry;
    so are crossings more than :data:`UNPINNED_EXCESS_DB` above the limit, which are left out:
    the loop passes there through the origin or next to it (|L| → 0 at the imaginary-axis zeros of
    acceleration feedback, say), where the normalised equality is ill-conditioned and no margin is at stake.
    """

    kind: ClassVar[str] = "gain_margin"
    unit: ClassVar[str] = "dB"
    sense: ClassVar[str] = "min"
    valid_range: ClassVar[tuple[float, float]] = (0.0, 60.0)

    def measure_point(self, analysis, point: str) -> float:
        return analysis.margins(point).gain.worst_db

    def point_proxy(self, response, analysis, point: str) -> Proxy:
        proxy = Proxy()
        factor = 10 ** (self.limit / 20)
        loop = analysis.loop.broken_at(point)
        for crossover in phase_crossovers(loop):
            if abs(crossover.value_db) > self.limit + UNPINNED_EXCESS_DB:
                continue
            w = ca.SX.sym("omega_180")
            real, imag = response(w)
            size = 10 ** (-crossover.value_db / 20)
            proxy.variables.append((w, crossover.frequency, crossover.frequency / 2, crossover.frequency * 2))
            proxy.equalities.append(imag / size)
            proxy.inequalities.append(1.0 + real / factor if lowers_gain(loop, crossover) else -real * factor - 1.0)
        return proxy


@dataclass(frozen=True, kw_only=True)
class PhaseMarginSpec(LoopPointSpec):
    """Phase margin ≥ ``limit`` degrees at the loop points ``at``.

    Proxy: at every gain crossover ωc, a decision variable with ``|L(jωc)|² = 1`` and
    ``Re L(jωc) ≥ −cos(limit)`` (exact at the optimum).
    """

    kind: ClassVar[str] = "phase_margin"
    unit: ClassVar[str] = "deg"
    sense: ClassVar[str] = "min"
    valid_range: ClassVar[tuple[float, float]] = (0.0, 90.0)

    def measure_point(self, analysis, point: str) -> float:
        return analysis.margins(point).phase.value_deg

    def point_proxy(self, response, analysis, point: str) -> Proxy:
        proxy = Proxy()
        for crossover in gain_crossovers(analysis.loop.broken_at(point)):
            w = ca.SX.sym("omega_c")
            value = response(w)
            proxy.variables.append((w, crossover.frequency, crossover.frequency / 2, crossover.frequency * 2))
            proxy.equalities.append(_squared(value) - 1.0)
            proxy.inequalities.append(-value[0] - math.cos(math.radians(self.limit)))
        return proxy


@dataclass(frozen=True, kw_only=True)
class SensitivityPeakSpec(LoopPointSpec):
    """Peak sensitivity ``Ms = max |1/(1 + L(jω))|`` ≤ ``limit`` (> 1) at the loop points ``at``.
    Proxy: ``Ms²·|1 + L|² ≥ 1`` on a grid."""

    kind: ClassVar[str] = "sensitivity_peak"
    unit: ClassVar[str] = ""
    sense: ClassVar[str] = "max"
    valid_range: ClassVar[tuple[float, float]] = (1.0, math.inf)

    def measure_point(self, analysis, point: str) -> float:
        return peak(analysis.loop.broken_at(point), lambda loop: 1.0 / abs(1.0 + loop))[0]

    def point_proxy(self, response, analysis, point: str) -> Proxy:
        real, imag = response(_window(analysis, point))
        return Proxy(inequalities=[1.0 - self.limit**2 * ((1 + real) ** 2 + imag**2)])


@dataclass(frozen=True, kw_only=True)
class DiskMarginSpec(LoopPointSpec):
    """Symmetric disk margin ``α = 1/max |(1 − L)/(2(1 + L))|`` ≥ ``limit`` (0 < α < 2) at the loop points ``at``.

    α guarantees stability for simultaneous gain changes in ``[(2 − α)/(2 + α), (2 + α)/(2 − α)]``
    and phase changes up to ``2·atan(α/2)`` (Seiler et al., 2020). Proxy: ``α²|1 − L|² ≤ 4|1 + L|²`` on a grid.
    """

    kind: ClassVar[str] = "disk_margin"
    unit: ClassVar[str] = ""
    sense: ClassVar[str] = "min"
    valid_range: ClassVar[tuple[float, float]] = (0.0, 2.0)

    def measure_point(self, analysis, point: str) -> float:
        worst = peak(analysis.loop.broken_at(point), lambda loop: abs(1.0 - loop) / (2.0 * abs(1.0 + loop)))[0]
        return 1.0 / worst

    def point_proxy(self, response, analysis, point: str) -> Proxy:
        real, imag = response(_window(analysis, point))
        return Proxy(inequalities=[self.limit**2 * ((1 - real) ** 2 + imag**2) / 4 - ((1 + real) ** 2 + imag**2)])


#: the channels a bandwidth spec can ask for (see :class:`BandwidthSpec`)
CHANNELS = ("feedback", "reference")

#: rad/s, where a stiffness spec measures when the static value is infinite (integral action) and no band is given
LOWEST_FREQUENCY = 0.1


@dataclass(frozen=True, kw_only=True)
class _ChannelBandwidth(Spec):
    """A −3 dB bandwidth of one channel.

    Attributes
    ----------
    channel : {"feedback", "reference"}
        ``feedback`` (the default): the complementary sensitivity ``L/(1 + L)`` of the position loop,
        inner feedbacks closed — what the feedback alone achieves, so feed-forward cannot meet the spec;
        ``reference``: position/reference with feed-forward, pre-filter and set-point weights (tracking).
    """

    channel: str = "feedback"

    def __post_init__(self) -> None:
        super().__post_init__()
        if self.channel not in CHANNELS:
            raise ParameterError("channel", self.channel, f"one of {CHANNELS}", type(self).__name__)

    def measure(self, evidence: Evidence) -> float:
        analysis = evidence.analysis
        return analysis.feedback_bandwidth if self.channel == "feedback" else analysis.bandwidth

    def measure_at(self, evidence: Evidence) -> tuple[float, str]:
        return self.measure(evidence), self.channel

    def _response(self, loop, omega: np.ndarray):
        return loop.tracking_response(omega) if self.channel == "reference" else loop.feedback_response(omega)


@dataclass(frozen=True, kw_only=True)
class BandwidthSpec(_ChannelBandwidth):
    """Closed-loop −3 dB bandwidth of ``channel`` ≥ ``limit`` rad/s. Proxy: ``|T| ≥ −3 dB`` at the limit and half of it."""

    kind: ClassVar[str] = "bandwidth_min"
    unit: ClassVar[str] = "rad/s"
    sense: ClassVar[str] = "min"

    def proxy(self, loop, evidence: Evidence) -> Proxy:
        return Proxy(inequalities=[HALF_POWER - _squared(self._response(loop, np.array([self.limit / 2, self.limit])))])


@dataclass(frozen=True, kw_only=True)
class MaximumBandwidthSpec(_ChannelBandwidth):
    """Closed-loop −3 dB bandwidth of ``channel`` ≤ ``limit`` rad/s (e.g. to stay below structural modes).
    Proxy: ``|T(j·limit)| ≤ −3 dB``."""

    kind: ClassVar[str] = "bandwidth_max"
    unit: ClassVar[str] = "rad/s"
    sense: ClassVar[str] = "max"

    def proxy(self, loop, evidence: Evidence) -> Proxy:
        return Proxy(inequalities=[_squared(self._response(loop, np.array([self.limit]))) - HALF_POWER])


@dataclass(frozen=True, kw_only=True)
class StaticStiffnessSpec(Spec):
    """Closed-loop stiffness ``|ΔF_L/ΔXp|`` ≥ ``limit`` N/m (Appendix 1, slide c1), static or over a band.

    Without a band the static value ``−ΔF_L/ΔXp`` at ω → 0 is measured; where it is infinite (integral
    action) the stiffness at ``omega_min`` (default :data:`LOWEST_FREQUENCY`) is, so integral action cannot
    meet the spec by itself. With ``omega_max`` the smallest dynamic stiffness over
    ``[omega_min or 0, omega_max]`` is measured (the static value included from 0).
    Proxy: the DC compliance and the compliance on a grid over the band (with the certified worst frequency).

    Attributes
    ----------
    omega_min, omega_max : float or None
        rad/s.
    """

    omega_min: float | None = None
    omega_max: float | None = None

    kind: ClassVar[str] = "static_stiffness"
    unit: ClassVar[str] = "N/m"
    sense: ClassVar[str] = "min"

    def __post_init__(self) -> None:
        super().__post_init__()
        for name in ("omega_min", "omega_max"):
            value = getattr(self, name)
            if value is not None and not (isinstance(value, (int, float)) and 0 < value < math.inf):
                raise ParameterError(name, value, "> 0 rad/s", type(self).__name__)
        if self.omega_min is not None and self.omega_max is not None and not self.omega_min <= self.omega_max:
            raise ParameterError("omega_max", self.omega_max, f">= omega_min = {self.omega_min:g} rad/s",
                                 type(self).__name__)

    def band(self, analysis) -> tuple[float, float] | None:
        """The band measured, rad/s (``None``: the static value)."""
        finite = math.isfinite(analysis.static_stiffness)
        if self.omega_max is None and self.omega_min is None and finite:
            return None
        low = self.omega_min if self.omega_min is not None else (0.0 if finite else LOWEST_FREQUENCY)
        return low, self.omega_max if self.omega_max is not None else low

    def measure_at(self, evidence: Evidence) -> tuple[float, str]:
        band = self.band(evidence.analysis)
        if band is None:
            return evidence.analysis.static_stiffness, "static"
        value, omega = evidence.analysis.minimum_stiffness(*band)
        return value, "static" if omega == 0 else f"{omega:.4g} rad/s"

    def measure(self, evidence: Evidence) -> float:
        return self.measure_at(evidence)[0]

    def proxy(self, loop, evidence: Evidence) -> Proxy:
        proxy = Proxy(inequalities=[-loop.static_compliance() * self.limit - 1.0])
        band = self.band(evidence.analysis)
        if band is not None:
            low, high = band
            grid = list(np.logspace(math.log10(low if low > 0 else high * 1e-3), math.log10(high), 20))
            worst = evidence.analysis.minimum_stiffness(*band)[1]
            grid += [worst] if worst > 0 else []
            compliance = loop.compliance_response(np.array(sorted(grid)))
            proxy.inequalities.append(_squared(compliance) * self.limit**2 - 1.0)
        return proxy


@dataclass(frozen=True, kw_only=True)
class DynamicComplianceSpec(Spec):
    """``max |ΔXp/ΔF_L(jω)|`` over the band ``[low, high]`` rad/s ≤ ``limit`` m/N (Rydberg §7.1.2). Proxy: on a grid."""

    band: tuple[float, float]

    kind: ClassVar[str] = "dynamic_compliance"
    unit: ClassVar[str] = "m/N"
    sense: ClassVar[str] = "max"

    def __post_init__(self) -> None:
        super().__post_init__()
        low, high = self.band
        if not 0 < low < high:
            raise ParameterError("band", self.band, "(low, high) rad/s with 0 < low < high", type(self).__name__)

    def _grid(self) -> np.ndarray:
        return np.logspace(math.log10(self.band[0]), math.log10(self.band[1]), 200)

    def measure(self, evidence: Evidence) -> float:
        return float(np.max(1.0 / evidence.analysis.dynamic_stiffness(self._grid())))

    def proxy(self, loop, evidence: Evidence) -> Proxy:
        return Proxy(inequalities=[_squared(loop.compliance_response(self._grid()[::10])) / self.limit**2 - 1.0])


@dataclass(frozen=True, kw_only=True)
class DampingSpec(Spec):
    """Damping ratio of every oscillatory closed-loop pole below ``frequency_limit`` rad/s ≥ ``limit`` (certified only)."""

    frequency_limit: float = math.inf

    kind: ClassVar[str] = "damping"
    unit: ClassVar[str] = ""
    sense: ClassVar[str] = "min"
    valid_range: ClassVar[tuple[float, float]] = (0.0, 1.0)

    def measure(self, evidence: Evidence) -> float:
        system = evidence.analysis.loop.system
        poles = to_continuous(system, system.poles())
        oscillatory = poles[(poles.imag > 0) & (np.abs(poles) <= self.frequency_limit)]
        return float(np.min(-oscillatory.real / np.abs(oscillatory))) if oscillatory.size else 1.0


@dataclass(frozen=True, kw_only=True)
class VelocityErrorSpec(Spec):
    """Following error ``v/K_v`` at the constant velocity ``velocity`` m/s ≤ ``limit`` m (Rydberg §9.2; 0 for type 2)."""

    velocity: float

    kind: ClassVar[str] = "velocity_error"
    unit: ClassVar[str] = "m"
    sense: ClassVar[str] = "max"

    def __post_init__(self) -> None:
        super().__post_init__()
        if not self.velocity > 0:
            raise ParameterError("velocity", self.velocity, "> 0 m/s", type(self).__name__)

    def measure(self, evidence: Evidence) -> float:
        kv = evidence.analysis.K_v
        return 0.0 if kv == math.inf else (self.velocity / kv if kv > 0 else math.inf)
