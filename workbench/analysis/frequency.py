"""Exact frequency-domain measures of SISO linear systems: margins and bandwidth.

Crossings are bracketed on a dense logarithmic grid (200 points per decade spanning the
system's pole and zero magnitudes) and then refined with Brent's method to machine precision,
so margins are exact to the refinement tolerance rather than grid-limited.
"""

from __future__ import annotations

import functools
import math
from dataclasses import dataclass

import control
import numpy as np
from scipy.optimize import brentq, minimize_scalar

POINTS_PER_DECADE = 200


@dataclass(frozen=True)
class GainMargin:
    """Gain (amplitude) margin Am of a loop.

    Attributes
    ----------
    value_db : float
        Am = −20·log10|L(jω180)| in dB (``inf`` if the phase never reaches −180°).
    frequency : float
        Phase-crossover frequency ω180 in rad/s (``nan`` if none).
    """

    value_db: float
    frequency: float

    @property
    def value(self) -> float:
        """The margin as a gain factor."""
        return 10 ** (self.value_db / 20)


@dataclass(frozen=True)
class PhaseMargin:
    """Phase margin φm of a loop: ``180° + ∠L(jωc)`` at the gain crossover ωc (rad/s)."""

    value_deg: float
    frequency: float


def sample_time(system: control.StateSpace) -> float:
    """Sample time of a discrete system, 0 for a continuous one."""
    return float(system.dt) if system.dt not in (None, 0, True) else 0.0


def evaluate(system: control.StateSpace, omega: np.ndarray | float) -> np.ndarray:
    """Frequency response of a SISO state-space system at ``s = jω`` or ``z = exp(jω·Ts)`` (exact linear solves)."""
    a, b, c, d = (np.asarray(m, dtype=float) for m in (system.A, system.B, system.C, system.D))
    omega = np.atleast_1d(np.asarray(omega, dtype=float))
    dt = sample_time(system)
    points = np.exp(1j * omega * dt) if dt else 1j * omega
    if not a.size:
        return np.full(omega.shape, d[0, 0], dtype=complex)
    matrices = points[:, None, None] * np.eye(a.shape[0]) - a  # one batched solve for all frequencies
    solutions = np.linalg.solve(matrices, np.broadcast_to(b.astype(complex), (points.size,) + b.shape))
    return (c @ solutions)[:, 0, 0] + d[0, 0]


def to_continuous(system: control.StateSpace, roots: np.ndarray) -> np.ndarray:
    """Roots of ``system`` as s-plane values: a discrete system's mapped by ``s = ln(z)/Ts`` (z = 0 dropped)."""
    dt = sample_time(system)
    if not dt:
        return roots
    roots = roots[np.abs(roots) > 0]
    return np.log(roots.astype(complex)) / dt


def continuous_poles_and_zeros(system: control.StateSpace) -> np.ndarray:
    """Poles and zeros as s-plane values (a discrete system's mapped by ``s = ln(z)/Ts``)."""
    return to_continuous(system, np.concatenate([system.poles(), system.zeros()]))


#: a "crossing" of the negative real axis this far inside the origin is the locus passing through a zero, dB
ORIGIN_CROSSING_DB = 200.0


def frequency_grid(system: control.StateSpace, low: float | None = None, high: float | None = None) -> np.ndarray:
    """Log grid covering every pole and zero of ``system`` by three decades either side (up to Nyquist if sampled)."""
    magnitudes = np.abs(continuous_poles_and_zeros(system))
    magnitudes = magnitudes[np.isfinite(magnitudes) & (magnitudes > 1e-9)]
    if magnitudes.size == 0:
        magnitudes = np.array([1.0])
    dt = sample_time(system)
    low = low or magnitudes.min() * 1e-3
    high = high or (magnitudes.max() * 1e3 if not dt else math.pi / dt * (1 - 1e-9))
    count = int(math.ceil(math.log10(high / low) * POINTS_PER_DECADE)) + 1
    return np.logspace(math.log10(low), math.log10(high), count)


def refined_roots(function, grid: np.ndarray, values: np.ndarray) -> list[float]:
    """Roots of a real function of ω bracketed by sign changes of ``values`` on ``grid`` (Brent's method),
    plus grid points where the value is exactly zero (a crossing that lands on the grid)."""
    roots = [float(w) for w, v in zip(grid, values) if v == 0]
    for k in np.nonzero(np.sign(values[:-1]) * np.sign(values[1:]) < 0)[0]:
        roots.append(brentq(function, grid[k], grid[k + 1], xtol=1e-14 * grid[k], rtol=1e-13))
    return sorted(roots)


@functools.lru_cache(maxsize=64)  # keyed by the system object: margins and proxies ask for the same loop
def sampled_response(loop: control.StateSpace) -> tuple[np.ndarray, np.ndarray]:
    """(ω, L(jω)) on :func:`frequency_grid`, evaluated once per system."""
    grid = frequency_grid(loop)
    response = evaluate(loop, grid)
    grid.flags.writeable = response.flags.writeable = False  # shared by every caller of the cache
    return grid, response


def real_axis_crossings(loop: control.StateSpace) -> list[float]:
    """Every frequency where Im L(jω) = 0 (either side of the origin), rad/s."""
    grid, response = sampled_response(loop)
    return refined_roots(lambda w: evaluate(loop, w)[0].imag, grid, response.imag)


@functools.lru_cache(maxsize=64)
def phase_crossovers(loop: control.StateSpace) -> tuple[GainMargin, ...]:
    """The margin at every phase crossover (∠L = −180° mod 360°).

    A sign change of Im L where the locus passes through the origin (an imaginary-axis zero of L, as
    acceleration feedback places, |L| below ``10^(−ORIGIN_CROSSING_DB/20)``) is no crossover: no finite
    gain takes it to −1, so it sets no margin.
    """
    margins = []
    for w in real_axis_crossings(loop):
        value = evaluate(loop, w)[0]
        if value.real < 0 and -20 * math.log10(abs(value)) < ORIGIN_CROSSING_DB:
            margins.append(GainMargin(-20 * math.log10(abs(value)), w))
    return tuple(margins)


@functools.lru_cache(maxsize=64)
def gain_crossovers(loop: control.StateSpace) -> tuple[PhaseMargin, ...]:
    """The phase margin at every gain crossover |L| = 1."""
    grid, response = sampled_response(loop)
    margins = []
    for w in refined_roots(lambda w: math.log(abs(evaluate(loop, w)[0])), grid, np.log(np.abs(response))):
        angle = math.degrees(np.angle(evaluate(loop, w)[0]))  # in (−180°, 180°]
        margins.append(PhaseMargin(180.0 - abs(angle), w))
    return tuple(margins)


def gain_margin(loop: control.StateSpace) -> GainMargin:
    """Smallest gain margin over all phase crossovers (∠L = −180° mod 360°) of the loop."""
    margins = phase_crossovers(loop)
    return min(margins, key=lambda m: m.value_db) if margins else GainMargin(math.inf, math.nan)


def phase_margin(loop: control.StateSpace) -> PhaseMargin:
    """Smallest phase margin over all gain crossovers |L| = 1 of the loop."""
    margins = gain_crossovers(loop)
    return min(margins, key=lambda m: m.value_deg) if margins else PhaseMargin(math.inf, math.nan)


def peak(system: control.StateSpace, function=abs) -> tuple[float, float]:
    """(max over ω of ``function(G(jω))``, ω) over the whole axis: dense grid, then a bounded refinement."""
    grid, response = sampled_response(system)
    values = np.array([function(v) for v in response])
    k = int(np.argmax(values))
    if 0 < k < grid.size - 1:
        result = minimize_scalar(lambda w: -function(evaluate(system, w)[0]), bounds=(grid[k - 1], grid[k + 1]),
                                 method="bounded", options={"xatol": 1e-10 * grid[k]})
        return float(-result.fun), float(result.x)
    return float(values[k]), float(grid[k])


def bandwidth(closed_loop: control.StateSpace, drop_db: float = 3.0) -> float:
    """Lowest frequency (rad/s) where |T(jω)| falls ``drop_db`` below its DC value |T(0)|."""
    grid = frequency_grid(closed_loop)
    reference = abs(evaluate(closed_loop, grid[0] * 1e-3)[0])
    level = reference * 10 ** (-drop_db / 20)
    values = np.abs(evaluate(closed_loop, grid)) - level
    below = np.nonzero(values < 0)[0]
    if below.size == 0:
        return math.inf
    k = below[0]
    if k == 0:
        return grid[0]
    return brentq(lambda w: abs(evaluate(closed_loop, w)[0]) - level, grid[k - 1], grid[k], xtol=1e-14 * grid[k])
