"""Exact frequency-domain measures of SISO linear systems: margins and bandwidth.

Crossings are bracketed on a dense logarithmic grid (200 points per decade spanning the
system's pole and zero magnitudes) and then refined with Brent's method to machine precision,
so margins are exact to the refinement tolerance rather than grid-limited.
"""

from __future__ import annotations

import functools
import math
from dataclasses import dataclass
from typing import NamedTuple

import control
import numpy as np
from scipy.optimize import brentq, minimize_scalar

POINTS_PER_DECADE = 200


@dataclass(frozen=True)
class PhaseCrossover:
    """A crossing of the negative real axis by L: ∠L(jω180) = −180° (mod 360°).

    Attributes
    ----------
    value_db : float
        −20·log10|L(jω180)|, dB: the gain change that takes this crossing to −1 (positive: an
        increase, |L| < 1; negative: a reduction, |L| > 1).
    frequency : float
        ω180, rad/s (0 or π/Ts at the ends of the frequency axis).
    """

    value_db: float
    frequency: float


@dataclass(frozen=True)
class GainMargin:
    """Gain (amplitude) margins of a loop: how far its gain may be raised, and lowered, before instability.

    The closed loop of ``k·L`` can change stability only where ``k·L(jω)`` passes through −1, that is
    at a phase crossover ω180 with ``k = 1/|L(jω180)|`` (Nyquist criterion; Rydberg eq. 4-25 for the
    upward margin). Crossovers with |L| < 1 bound the increase; those with |L| > 1 — a conditionally
    stable loop, stabilised only above some gain, e.g. around an open-loop unstable plant — bound the
    reduction. For a stable closed loop, ``k·L`` is stable for every
    ``10^(−reduction_db/20) < k < 10^(value_db/20)``. In an unstable closed loop every crossover
    bounds the increase, so ``value_db`` is negative there (:func:`gain_margin`).

    Attributes
    ----------
    value_db : float
        Upward margin Am = min over crossovers with |L| ≤ 1 of −20·log10|L(jω180)|, dB ≥ 0 (``inf`` if
        there is none); of an unstable closed loop, min over every crossover (negative if one has |L| > 1).
    frequency : float
        Its phase-crossover frequency ω180, rad/s (``nan`` if none).
    reduction_db : float
        Gain-reduction margin: min over crossovers with |L| ≥ 1 of 20·log10|L(jω180)|, dB ≥ 0 (``inf``
        if there is none).
    reduction_frequency : float
        Its phase-crossover frequency, rad/s (``nan`` if none).
    """

    value_db: float
    frequency: float
    reduction_db: float = math.inf
    reduction_frequency: float = math.nan

    @property
    def value(self) -> float:
        """The upward margin as a gain factor."""
        return 10 ** (self.value_db / 20)

    @property
    def worst_db(self) -> float:
        """The smaller of the upward and the reduction margin, dB."""
        return min(self.value_db, self.reduction_db)


@dataclass(frozen=True)
class PhaseMargin:
    """Phase margin φm of a loop: ``180° + ∠L(jωc)`` at the gain crossover ωc (rad/s)."""

    value_deg: float
    frequency: float


def sample_time(system: control.StateSpace) -> float:
    """Sample time of a discrete system, 0 for a continuous one."""
    return float(system.dt) if system.dt not in (None, 0, True) else 0.0


class _Realization(NamedTuple):
    """A SISO system's matrices as float arrays (and ``B`` as complex), its sample time and an identity."""

    a: np.ndarray
    b: np.ndarray
    c: np.ndarray
    d: float
    dt: float
    identity: np.ndarray


@functools.lru_cache(maxsize=256)  # keyed by the system object: a certificate evaluates each loop many times
def _realization(system: control.StateSpace) -> _Realization:
    a = np.asarray(system.A, dtype=float)
    return _Realization(a, np.asarray(system.B, dtype=complex), np.asarray(system.C, dtype=float),
                        float(np.asarray(system.D, dtype=float)[0, 0]), sample_time(system), np.eye(a.shape[0]))


def evaluate(system: control.StateSpace, omega: np.ndarray | float) -> np.ndarray:
    """Frequency response of a SISO state-space system at ``s = jω`` or ``z = exp(jω·Ts)`` (exact linear solves)."""
    a, b, c, d, dt, identity = _realization(system)
    omega = np.atleast_1d(np.asarray(omega, dtype=float))
    points = unit_circle(omega, dt) if dt else 1j * omega
    if not a.size:
        return np.full(omega.shape, d, dtype=complex)
    if points.size == 1:  # the refinement's scalar calls: one plain solve
        return np.array([(c @ np.linalg.solve(points[0] * identity - a, b))[0, 0] + d])
    matrices = points[:, None, None] * identity - a  # one batched solve for all frequencies
    solutions = np.linalg.solve(matrices, np.broadcast_to(b, (points.size,) + b.shape))
    return (c @ solutions)[:, 0, 0] + d


def unit_circle(omega: np.ndarray, dt: float) -> np.ndarray:
    """``z = exp(jω·Ts)``, exactly −1 at the Nyquist frequency ω = π/Ts (where L is real for a real system)."""
    angle = omega * dt
    points = np.exp(1j * angle)
    points[np.abs(angle - math.pi) <= 4 * np.finfo(float).eps * math.pi] = -1.0
    return points


def nyquist_frequency(system: control.StateSpace) -> float:
    """π/Ts of a sampled system, rad/s (``inf`` for a continuous one)."""
    dt = sample_time(system)
    return math.pi / dt if dt else math.inf


def to_continuous(system: control.StateSpace, roots: np.ndarray) -> np.ndarray:
    """Roots of ``system`` as s-plane values: a discrete system's mapped by ``s = ln(z)/Ts`` (z = 0 dropped)."""
    dt = sample_time(system)
    if not dt:
        return roots
    roots = roots[np.abs(roots) > 0]
    return np.log(roots.astype(complex)) / dt


@functools.lru_cache(maxsize=256)
def continuous_poles_and_zeros(system: control.StateSpace) -> np.ndarray:
    """Poles and zeros as s-plane values (a discrete system's mapped by ``s = ln(z)/Ts``; read-only, shared)."""
    roots = to_continuous(system, np.concatenate([system.poles(), system.zeros()]))
    roots.flags.writeable = False
    return roots


#: a "crossing" of the negative real axis this far inside the origin is the locus passing through a zero, dB
ORIGIN_CROSSING_DB = 200.0


def frequency_grid(system: control.StateSpace, low: float | None = None, high: float | None = None) -> np.ndarray:
    """Log grid covering every pole and zero of ``system`` by three decades either side; a sampled system's
    ends exactly at the Nyquist frequency π/Ts (the end of its frequency axis)."""
    magnitudes = np.abs(continuous_poles_and_zeros(system))
    magnitudes = magnitudes[np.isfinite(magnitudes) & (magnitudes > 1e-9)]
    if magnitudes.size == 0:
        magnitudes = np.array([1.0])
    dt = sample_time(system)
    low = low or magnitudes.min() * 1e-3
    high = high or (magnitudes.max() * 1e3 if not dt else math.pi / dt)
    count = math.ceil(math.log10(high / low) * POINTS_PER_DECADE) + 1
    grid = np.logspace(math.log10(low), math.log10(high), count)
    if dt:
        grid[-1] = high  # exactly: logspace rounds it
    return grid


def refined_roots(function, grid: np.ndarray, values: np.ndarray) -> list[float]:
    """Roots of a real function of ω bracketed by sign changes of ``values`` on ``grid`` (Brent's method),
    plus grid points where the value is exactly zero (a crossing that lands on the grid)."""
    grid, values = np.asarray(grid), np.asarray(values)
    roots = [float(w) for w in grid[values == 0]]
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
    """Every frequency ω > 0 where Im L(jω) = 0 (either side of the origin), rad/s.

    The sign changes of Im L on :func:`frequency_grid`, refined, and for a sampled loop the Nyquist
    frequency π/Ts itself: there ``z = −1`` and L is real whatever the sign of Im L below it, so no
    sign change need show it.
    """
    grid, response = sampled_response(loop)
    nyquist = nyquist_frequency(loop)
    inside = grid < nyquist
    roots = refined_roots(lambda w: evaluate(loop, w)[0].imag, grid[inside], response.imag[inside])
    if math.isfinite(nyquist) and np.isfinite(response[-1]):
        roots.append(nyquist)
    return roots


def _static_value(loop: control.StateSpace) -> complex | None:
    """``L(0)`` (``s = 0``, or ``z = 1`` if sampled), real for a real system; ``None`` when L has a pole at
    the origin: the solve fails, or its value disagrees by more than 10 % with L at the grid's lowest
    frequency (three decades below every non-zero pole and zero, where a finite L(0) is matched to about
    0.1 % per pole)."""
    try:
        value = evaluate(loop, 0.0)[0]
    except np.linalg.LinAlgError:
        return None
    probe = evaluate(loop, frequency_grid(loop)[0])[0]
    if not np.isfinite(value) or abs(probe - value) > 0.1 * abs(value):
        return None
    return complex(value.real, 0.0)


@functools.lru_cache(maxsize=64)
def phase_crossovers(loop: control.StateSpace) -> tuple[PhaseCrossover, ...]:
    """Every phase crossover (∠L = −180° mod 360°): a crossing of the real axis with Re L < 0.

    The ends of the frequency axis count where L is finite and real there: ω = 0 (a type-0 loop with a
    negative DC gain, as an open-loop unstable plant stabilised by feedback has) and, for a sampled
    loop, ω = π/Ts. A sign change of Im L where the locus passes through the origin (an imaginary-axis
    zero of L, as acceleration feedback places, |L| below ``10^(−ORIGIN_CROSSING_DB/20)``) is no
    crossover: no finite gain takes it to −1, so it sets no margin.
    """
    values = [(w, evaluate(loop, w)[0]) for w in real_axis_crossings(loop)]
    static = _static_value(loop)
    if static is not None:
        values.insert(0, (0.0, static))
    return tuple(PhaseCrossover(-20 * math.log10(abs(value)), w) for w, value in values
                 if value.real < 0 and -20 * math.log10(abs(value)) < ORIGIN_CROSSING_DB)


@functools.lru_cache(maxsize=64)
def gain_crossovers(loop: control.StateSpace) -> tuple[PhaseMargin, ...]:
    """The phase margin at every gain crossover |L| = 1."""
    grid, response = sampled_response(loop)
    margins = []
    for w in refined_roots(lambda w: math.log(abs(evaluate(loop, w)[0])), grid, np.log(np.abs(response))):
        angle = math.degrees(np.angle(evaluate(loop, w)[0]))  # in (−180°, 180°]
        margins.append(PhaseMargin(180.0 - abs(angle), w))
    return tuple(margins)


#: a phase crossover this close to |L| = 1 is on the stability boundary: both margins are 0 there, dB
BOUNDARY_DB = 1e-9


@functools.lru_cache(maxsize=64)
def closes_stably(loop: control.StateSpace) -> bool:
    """True if the unity negative feedback of ``loop`` is stable (poles in the open left half-plane, inside the
    unit circle if sampled)."""
    a, b, c, d = (np.asarray(m, dtype=float) for m in (loop.A, loop.B, loop.C, loop.D))
    if not a.size:
        return True
    poles = np.linalg.eigvals(a - b @ c / (1.0 + d[0, 0]))
    return bool(np.all(np.abs(poles) < 1.0)) if sample_time(loop) else bool(np.all(poles.real < 0))


def lowers_gain(loop: control.StateSpace, crossover: PhaseCrossover) -> bool:
    """True if ``crossover`` bounds a gain reduction: |L| > 1 there and the loop closes stably. In an unstable
    closed loop every crossover counts upward, so its margin is negative where |L| > 1 (the classic reading)."""
    return crossover.value_db < 0 and closes_stably(loop)


def gain_margin(loop: control.StateSpace) -> GainMargin:
    """Upward and gain-reduction margin over every phase crossover of the loop (see :class:`GainMargin`).

    For a stable closed loop both are ≥ 0 dB; for an unstable one every crossover bounds the increase and the
    upward margin is negative where a crossover has |L| > 1, so no margin of an unstable loop reads as met.
    """
    crossovers = phase_crossovers(loop)
    stable = closes_stably(loop)
    upward = [c for c in crossovers if not stable or c.value_db > -BOUNDARY_DB]
    downward = [c for c in crossovers if stable and c.value_db < BOUNDARY_DB]
    up = min(upward, key=lambda c: c.value_db, default=None)
    down = max(downward, key=lambda c: c.value_db, default=None)
    return GainMargin((max(up.value_db, 0.0) if stable else up.value_db) if up else math.inf,
                      up.frequency if up else math.nan,
                      max(-down.value_db, 0.0) if down else math.inf, down.frequency if down else math.nan)


def phase_margin(loop: control.StateSpace) -> PhaseMargin:
    """Smallest phase margin over all gain crossovers |L| = 1 of the loop."""
    margins = gain_crossovers(loop)
    return min(margins, key=lambda m: m.value_deg) if margins else PhaseMargin(math.inf, math.nan)


def peak(system: control.StateSpace, function=abs) -> tuple[float, float]:
    """(max over ω of ``function(G(jω))``, ω) over the whole axis (up to π/Ts if sampled, where the grid ends
    exactly): dense grid, then a bounded refinement."""
    grid, response = sampled_response(system)
    values = np.array([function(v) for v in response])
    k = int(np.argmax(values))
    if 0 < k < grid.size - 1:
        result = minimize_scalar(lambda w: -function(evaluate(system, w)[0]), bounds=(grid[k - 1], grid[k + 1]),
                                 method="bounded", options={"xatol": 1e-10 * grid[k]})
        return float(-result.fun), float(result.x)
    return float(values[k]), float(grid[k])


def bandwidth(closed_loop: control.StateSpace, drop_db: float = 3.0) -> float:
    """Lowest frequency (rad/s) where |T(jω)| falls ``drop_db`` below its DC value |T(0)|.

    A continuous system that never falls that far has ``inf``. A sampled one whose |T| stays above the
    level up to the Nyquist frequency has the bandwidth π/Ts: at least that, and the frequency axis of a
    sampled system ends there (above it the response repeats), so no higher value is measurable.
    """
    grid = frequency_grid(closed_loop)
    reference = abs(evaluate(closed_loop, grid[0] * 1e-3)[0])
    level = reference * 10 ** (-drop_db / 20)
    values = np.abs(evaluate(closed_loop, grid)) - level
    below = np.nonzero(values < 0)[0]
    if below.size == 0:
        return nyquist_frequency(closed_loop)
    k = below[0]
    if k == 0:
        return grid[0]
    return brentq(lambda w: abs(evaluate(closed_loop, w)[0]) - level, grid[k - 1], grid[k], xtol=1e-14 * grid[k])
