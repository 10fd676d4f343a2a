"""Describing functions of servo nonlinearities and limit-cycle prediction (Rydberg ch. 8).

A describing function (DF) replaces a nonlinear element driven by ``a·sin θ`` with the complex
gain of its first harmonic, ``N(a) = (b1 + j·a1)/a`` with
``b1 = (1/π)∫ y(θ)·sin θ dθ`` and ``a1 = (1/π)∫ y(θ)·cos θ dθ`` over one period (digest §1.2 [R]).
With the linear part ``L(s)`` of the loop (the nonlinearity's gain replaced by 1, negative
feedback) a limit cycle is predicted where the characteristic equation (8-2)

    1 + N(a)·L(jω) = 0,   i.e.   L(jω) = −1/N(a)   (8-3)

has a solution: ``ω`` is the oscillation frequency, ``a`` the amplitude of the sine at the
nonlinearity's input.

Every DF class has ``gain(amplitude) -> complex``, vectorised over numpy arrays of amplitudes;
the amplitude is in the unit of the nonlinearity's input signal (A for a valve current, m/s
for a velocity). :func:`numerical_describing_function` computes the DF of any static or
hysteretic map by Fourier analysis and checks the closed forms. :func:`predict_limit_cycles`
returns every intersection of L(jω) with −1/N(a) and its stability, :func:`predict_limit_cycle`
the stable one.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass
from typing import Protocol

import control
import numpy as np
from scipy.optimize import root

from workbench.analysis.frequency import evaluate, frequency_grid, real_axis_crossings, refined_roots, sample_time
from workbench.errors import ParameterError
from workbench.plants.validation import require_non_negative, require_positive

#: Relative amplitude step either side of a limit cycle used to judge its stability.
STABILITY_STEP = 1e-3
#: Amplitude grid density of the intersection scan, points per decade.
AMPLITUDES_PER_DECADE = 100


def _amplitudes(owner: str, amplitude) -> np.ndarray:
    """``amplitude`` as a float array, every element finite and > 0, else ParameterError."""
    values = np.asarray(amplitude, dtype=float)
    if not np.all(np.isfinite(values) & (values > 0)):
        raise ParameterError("amplitude", amplitude, "finite and > 0 (unit of the input signal)", owner)
    return values


def _complex(values: np.ndarray) -> np.ndarray | complex:
    """A complex array, or a Python complex for 0-d input."""
    values = np.asarray(values, dtype=complex)
    return complex(values) if values.ndim == 0 else values


def _saturation_gain(ratio: np.ndarray) -> np.ndarray:
    """``(2/π)·(asin r + r·√(1 − r²))`` with ``r = min(S/a, 1)``: eq. (8-4), equal to 1 for ``r = 1``."""
    r = np.minimum(ratio, 1.0)
    return 2.0 / np.pi * (np.arcsin(r) + r * np.sqrt(1.0 - r * r))


class DescribingFunction(Protocol):
    """Anything with a first-harmonic gain ``gain(amplitude) -> complex``, vectorised over arrays."""

    def gain(self, amplitude) -> complex | np.ndarray: ...


@dataclass(frozen=True)
class Saturation:
    """Symmetric saturation ``y = clip(x, −S, S)`` with unit slope (Rydberg ch. 8, Fig. 8-3; digest §1.3).

    Attributes
    ----------
    limit : float
        Saturation level S, in the unit of the signal (> 0).

    Examples
    --------
    The slide's point S/M = 0.4 (digest §1.3, recomputed 0.4954):

    >>> round(Saturation(limit=0.4).gain(1.0).real, 4)
    0.4954
    """

    limit: float

    def __post_init__(self) -> None:
        require_positive(type(self).__name__, "limit", self.limit, "(unit of the signal)")

    def gain(self, amplitude):
        """First-harmonic gain for the input ``a·sin θ``, eq. (8-4).

        ``N = (2/π)·[asin(S/a) + (S/a)·√(1 − (S/a)²)]`` for ``a ≥ S``, ``N = 1`` for ``a ≤ S``.

        Parameters
        ----------
        amplitude : float or array_like
            Input amplitude a, in the unit of :attr:`limit` (> 0).

        Returns
        -------
        complex or numpy.ndarray
            N(a), real-valued (zero imaginary part), dimensionless.
        """
        a = _amplitudes(type(self).__name__, amplitude)
        return _complex(_saturation_gain(self.limit / a))


@dataclass(frozen=True)
class DeadBand:
    """Symmetric dead band ``y = sign(x)·max(|x| − D, 0)`` with unit slope outside (Fig. 8-7; digest §1.4).

    Attributes
    ----------
    half_width : float
        Half-width D of the band (``D+ = −D− = D``), in the unit of the signal (> 0).

    Examples
    --------
    D/M = 0.5 gives 0.391 (digest §1.4 [R]):

    >>> round(DeadBand(half_width=0.5).gain(1.0).real, 3)
    0.391
    """

    half_width: float

    def __post_init__(self) -> None:
        require_positive(type(self).__name__, "half_width", self.half_width, "(unit of the signal)")

    def gain(self, amplitude):
        """First-harmonic gain for the input ``a·sin θ`` (digest §1.4 [R]).

        ``N = 1 − (2/π)·[asin(D/a) + (D/a)·√(1 − (D/a)²)]`` for ``a ≥ D`` (one minus the
        saturation DF with ``S = D``), ``N = 0`` for ``a ≤ D``.

        Parameters
        ----------
        amplitude : float or array_like
            Input amplitude a, in the unit of :attr:`half_width` (> 0).

        Returns
        -------
        complex or numpy.ndarray
            N(a), real-valued, dimensionless.
        """
        a = _amplitudes(type(self).__name__, amplitude)
        return _complex(1.0 - _saturation_gain(self.half_width / a))


@dataclass(frozen=True)
class Threshold:
    """Valve threshold (hysteresis) modelled as backlash: a play operator of total width Δi_TH (Fig. 8-8; digest §1.5).

    The output follows the input with unit slope, lagging by ``b = Δi_TH/2`` on the way up and on
    the way down (:func:`play_operator`); a reversal smaller than Δi_TH leaves the output unchanged.

    Attributes
    ----------
    width : float
        Total hysteresis width Δi_TH = 2·b, in the unit of the signal (A for a valve current; > 0).

    Examples
    --------
    b/M = 0.1 gives |N| = 0.955 at −6.89° (digest §1.5 [R]):

    >>> n = Threshold(width=0.2).gain(1.0)
    >>> round(abs(n), 3), round(math.degrees(np.angle(n)), 2)
    (0.955, -6.89)
    """

    width: float

    def __post_init__(self) -> None:
        require_positive(type(self).__name__, "width", self.width, "(unit of the signal)")

    def gain(self, amplitude):
        """First-harmonic gain for the input ``a·sin θ`` (digest §1.5 [R], backlash DF).

        With ``r = b/a`` and ``b = width/2``, for ``a ≥ b``::

            Re N = (1/π)·[π/2 + asin(1 − 2r) + 2·(1 − 2r)·√(r·(1 − r))]
            Im N = −(4/π)·r·(1 − r)

        and ``N = 0`` for ``a ≤ b`` (the output does not move). ``Im N < 0``: a phase lag.

        Parameters
        ----------
        amplitude : float or array_like
            Input amplitude a, in the unit of :attr:`width` (> 0).

        Returns
        -------
        complex or numpy.ndarray
            N(a), dimensionless.
        """
        a = _amplitudes(type(self).__name__, amplitude)
        r = np.minimum(self.width / 2 / a, 1.0)
        real = (np.pi / 2 + np.arcsin(1.0 - 2.0 * r) + 2.0 * (1.0 - 2.0 * r) * np.sqrt(r * (1.0 - r))) / np.pi
        return _complex(real - 4.0j / np.pi * r * (1.0 - r))


@dataclass(frozen=True)
class CoulombFriction:
    """Coulomb plus viscous friction ``F = F_C·sign(v) + B·v`` as a function of velocity (digest §1.6).

    Attributes
    ----------
    force : float
        Coulomb friction force F_C, N (> 0).
    viscous : float
        Viscous coefficient B, N·s/m (≥ 0).

    Examples
    --------
    >>> round(CoulombFriction(force=100.0, viscous=500.0).gain(0.1).real, 1)
    1773.2
    """

    force: float
    viscous: float = 0.0

    def __post_init__(self) -> None:
        owner = type(self).__name__
        require_positive(owner, "force", self.force, "N")
        require_non_negative(owner, "viscous", self.viscous, "N*s/m")

    def gain(self, amplitude):
        """Equivalent viscous coefficient for the velocity ``V·sin θ`` (digest §1.6 [R]).

        ``N(V) = B + 4·F_C/(π·V)``.

        Parameters
        ----------
        amplitude : float or array_like
            Velocity amplitude V, m/s (> 0).

        Returns
        -------
        complex or numpy.ndarray
            N(V), real-valued, N·s/m.
        """
        v = _amplitudes(type(self).__name__, amplitude)
        return _complex(self.viscous + 4.0 * self.force / (np.pi * v))


def play_operator(signal: np.ndarray, half_width: float) -> np.ndarray:
    """Backlash (play) operator with unit slope: ``y_k = min(max(y_{k−1}, x_k − b), x_k + b)``.

    Parameters
    ----------
    signal : array_like
        Input samples x_k in time order, in the unit of the signal.
    half_width : float
        Half the play b (> 0); the hysteresis loop is 2·b wide.

    Returns
    -------
    numpy.ndarray
        Output samples; the operator starts at the point of the band nearest zero.
    """
    require_positive("play_operator", "half_width", half_width, "(unit of the signal)")
    x = np.asarray(signal, dtype=float)
    y = np.empty_like(x)
    state = min(max(0.0, x[0] - half_width), x[0] + half_width)
    for k, value in enumerate(x):
        state = min(max(state, value - half_width), value + half_width)
        y[k] = state
    return y


def numerical_describing_function(f: Callable[[np.ndarray], np.ndarray], amplitude: float,
                                  samples: int = 16384) -> complex:
    """First-harmonic gain ``(b1 + j·a1)/a`` of a map ``f`` by Fourier analysis (digest §1.2 [R]).

    ``f`` is called once with two periods of ``a·sin θ``, ``samples`` uniform samples per
    period in time order, and must return the output samples; the first period lets a
    hysteretic map (:func:`play_operator`) reach its periodic state, ``b1`` and ``a1`` are
    means over the second (midpoint rule: error O(1/samples²) for a continuous output and for
    jumps at the zero crossings of the input, as in Coulomb friction).

    Parameters
    ----------
    f : callable
        Vectorised map from input samples to output samples (``np.clip``, a play operator, ...).
    amplitude : float
        Input amplitude a, in the unit of the input signal (> 0).
    samples : int
        Samples per period.

    Returns
    -------
    complex
        N(a), in output unit per input unit.

    Examples
    --------
    >>> n = numerical_describing_function(lambda x: np.clip(x, -0.4, 0.4), 1.0)
    >>> round(n.real, 4), abs(round(n.imag, 6))
    (0.4954, 0.0)
    """
    a = float(_amplitudes("numerical_describing_function", amplitude))
    theta = 2.0 * np.pi * (np.arange(2 * samples) + 0.5) / samples  # midpoints: no sample on a sign jump at 0, π
    y = np.asarray(f(a * np.sin(theta)), dtype=float)[samples:]
    theta = theta[samples:]
    return complex(2.0 * np.mean(y * np.sin(theta)), 2.0 * np.mean(y * np.cos(theta))) / a


@dataclass(frozen=True)
class LimitCycle:
    """A limit cycle predicted by harmonic balance, ``1 + N(a)·L(jω) = 0``.

    Attributes
    ----------
    amplitude : float
        Amplitude a of the sine at the nonlinearity's input, in the unit of that signal.
    frequency : float
        Oscillation frequency ω, rad/s.
    stable : bool
        True if the oscillation is self-sustained (see :func:`predict_limit_cycles`).
    """

    amplitude: float
    frequency: float
    stable: bool


def _unstable_roots(loop: control.StateSpace, gain: complex) -> int:
    """Number of roots of ``1 + gain·L = 0`` in the open right half-plane (outside the unit circle if sampled)."""
    a, b, c, d = (np.asarray(m, dtype=float) for m in (loop.A, loop.B, loop.C, loop.D))
    poles = np.linalg.eigvals(a - gain / (1.0 + gain * d[0, 0]) * (b @ c))
    if sample_time(loop):
        return int(np.sum(np.abs(poles) > 1.0 + 1e-9))
    scale = max(1.0, float(np.max(np.abs(poles)))) if poles.size else 1.0
    return int(np.sum(poles.real > 1e-9 * scale))


def _is_stable(loop: control.StateSpace, describing_function: DescribingFunction, amplitude: float) -> bool:
    """Loeb's criterion: fewer unstable quasi-linear roots just above the amplitude than just below."""
    above = _unstable_roots(loop, complex(describing_function.gain(amplitude * (1 + STABILITY_STEP))))
    below = _unstable_roots(loop, complex(describing_function.gain(amplitude * (1 - STABILITY_STEP))))
    return above < below


def _real_intersections(loop: control.StateSpace, describing_function: DescribingFunction,
                        amplitudes: np.ndarray) -> list[tuple[float, float]]:
    """(a, ω) with ``N(a)·L(jω) = −1`` for a real N: L real at ω, ``N(a) = −1/L(jω)`` solved by brentq."""
    gains = describing_function.gain(amplitudes).real
    found = []
    for omega in real_axis_crossings(loop):
        value = evaluate(loop, omega)[0].real
        roots = refined_roots(lambda a, value=value: float(describing_function.gain(a).real) * value + 1.0, amplitudes,
                              gains * value + 1.0)
        found.extend((a, omega) for a in roots)
    return found


def _complex_intersections(loop: control.StateSpace, describing_function: DescribingFunction,
                           amplitudes: np.ndarray) -> list[tuple[float, float]]:
    """(a, ω) with ``N(a)·L(jω) = −1`` for a complex N, solved in (log a, log ω) from a grid scan.

    The residual is ``[ln|N·L|, ∠(−N·L)]`` (zero at a solution, smooth near it); every local
    minimum of its norm on the (amplitude × frequency) grid below 1 starts a solve by Powell's
    hybrid method (MINPACK ``hybrd``, as ``fsolve``); converged, distinct solutions are kept.
    """
    omegas = frequency_grid(loop)
    product = np.outer(describing_function.gain(amplitudes), evaluate(loop, omegas))
    with np.errstate(divide="ignore"):
        norm = np.hypot(np.log(np.abs(product)), np.angle(-product))
    norm[~np.isfinite(norm)] = np.inf
    padded = np.pad(norm, 1, constant_values=np.inf)
    neighbours = [padded[1 + i:padded.shape[0] - 1 + i, 1 + j:padded.shape[1] - 1 + j]
                  for i in (-1, 0, 1) for j in (-1, 0, 1) if (i, j) != (0, 0)]
    minima = np.all([norm <= n for n in neighbours], axis=0) & (norm < 1.0)

    box = np.log([[amplitudes[0], omegas[0]], [amplitudes[-1], omegas[-1]]])

    def residual(z: np.ndarray) -> list[float]:
        a, omega = np.exp(np.clip(z, box[0], box[1]))  # the solver may step outside the scanned box
        value = complex(describing_function.gain(a)) * evaluate(loop, omega)[0]
        return [math.log(max(abs(value), 1e-300)), float(np.angle(-value))]

    found: list[tuple[float, float]] = []
    for i, j in zip(*np.nonzero(minima)):
        solution = root(residual, [math.log(amplitudes[i]), math.log(omegas[j])], method="hybr",
                        options={"xtol": 1e-13})
        z = np.clip(solution.x, box[0], box[1])
        if not (solution.success and np.max(np.abs(residual(z))) < 1e-9):
            continue
        a, omega = (float(v) for v in np.exp(z))
        if all(not (math.isclose(a, a0, rel_tol=1e-6) and math.isclose(omega, w0, rel_tol=1e-6))
               for a0, w0 in found):
            found.append((a, omega))
    return found


def predict_limit_cycles(loop: control.StateSpace, describing_function: DescribingFunction,
                         amplitude_range: tuple[float, float]) -> tuple[LimitCycle, ...]:
    """Every limit cycle of the loop ``1 + N(a)·L(s)`` with amplitude in ``amplitude_range``.

    Real N (zero imaginary part over the amplitude grid): at every frequency where L(jω) is
    real, ``N(a)·L(jω) = −1`` is solved for a by Brent's method, bracketed on a log grid of
    amplitudes. Complex N: the two real equations ``Re, Im of 1 + N(a)·L(jω) = 0`` are solved
    in (log a, log ω), started from every local minimum of the residual on an amplitude ×
    frequency grid.

    Stability (Loeb's criterion, the digest's §1.2 [R] rule): the limit cycle is stable if the
    quasi-linear loop ``1 + N(a·(1 + ε))·L(s)`` has fewer right-half-plane roots than
    ``1 + N(a·(1 − ε))·L(s)`` (ε = :data:`STABILITY_STEP`). By the argument principle this is
    the Nyquist statement: moving along −1/N(a) with increasing amplitude, the point leaves the
    region encircled by L(jω), so a larger oscillation decays and a smaller one grows. For the
    servo of digest §1.3.1 (−1/N on the negative real axis, the segment between L(jωh) and 0
    encircled) it means that ``N(a)·|L(jωh)|`` falls through 1 as a grows.

    Parameters
    ----------
    loop : control.StateSpace
        SISO linear part L(s), the loop broken at the nonlinearity with its gain replaced by 1
        (negative feedback; output in the unit of the nonlinearity's input per unit of its output).
        A sampled loop is evaluated at ``z = exp(jω·Ts)`` and judged against the unit circle.
    describing_function : DescribingFunction
        The nonlinearity, e.g. :class:`Saturation` or :class:`Threshold`.
    amplitude_range : (float, float)
        Search interval 0 < low < high of the amplitude at the nonlinearity's input.

    Returns
    -------
    tuple of LimitCycle
        Sorted by amplitude; empty if −1/N(a) and L(jω) do not intersect.
    """
    if loop.ninputs != 1 or loop.noutputs != 1:
        raise ParameterError("loop", f"{loop.noutputs}x{loop.ninputs} system", "a SISO control.StateSpace")
    low, high = amplitude_range
    require_positive("predict_limit_cycles", "amplitude_range[0]", low, "(unit of the signal)")
    require_positive("predict_limit_cycles", "amplitude_range[1]", high, "(unit of the signal)")
    if high <= low:
        raise ParameterError("amplitude_range", amplitude_range, "(low, high) with 0 < low < high")
    count = int(math.ceil(math.log10(high / low) * AMPLITUDES_PER_DECADE)) + 1
    amplitudes = np.logspace(math.log10(low), math.log10(high), max(count, 3))
    gains = describing_function.gain(amplitudes)
    real = np.all(np.abs(gains.imag) <= 1e-12 * np.abs(gains))
    solve = _real_intersections if real else _complex_intersections
    cycles = [LimitCycle(a, omega, _is_stable(loop, describing_function, a))
              for a, omega in solve(loop, describing_function, amplitudes)]
    return tuple(sorted(cycles, key=lambda cycle: cycle.amplitude))


def predict_limit_cycle(loop: control.StateSpace, describing_function: DescribingFunction,
                        amplitude_range: tuple[float, float]) -> LimitCycle | None:
    """The stable limit cycle of smallest amplitude, or None (see :func:`predict_limit_cycles`).

    Examples
    --------
    The position servo of Figs. 8-4 to 8-6 (digest §1.3.1), ``Kv/(s·(s²/ωh² + 2δh·s/ωh + 1))``
    with its velocity command saturated at 0.1 m/s: at ``Kv = 4·δh·ωh`` (6 dB above the stability
    limit) it oscillates at ωh where ``N(a) = 2·δh·ωh/Kv = 0.5``.

    >>> omega_h, delta_h = 94.3, 0.127
    >>> s = control.tf("s")
    >>> loop = control.ss(4 * delta_h * omega_h / (s * (s**2 / omega_h**2 + 2 * delta_h * s / omega_h + 1)))
    >>> cycle = predict_limit_cycle(loop, Saturation(limit=0.1), amplitude_range=(1e-3, 10.0))
    >>> round(cycle.frequency, 1), round(cycle.amplitude, 4), cycle.stable
    (94.3, 0.2475, True)
    """
    stable = [cycle for cycle in predict_limit_cycles(loop, describing_function, amplitude_range) if cycle.stable]
    return stable[0] if stable else None
