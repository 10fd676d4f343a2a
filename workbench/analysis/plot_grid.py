"""Frequency grids for plotted responses: a range from the system's own dynamics, refined where the curve turns.

The certificate's grid (:func:`workbench.analysis.frequency.frequency_grid`, three decades beyond every
pole and zero, evenly spaced in log ω) finds crossings; a figure needs something else. Its range is
the system's poles and zeros one decade either side, at least two and at most four decades either
side of the loop's crossover frequencies (so that a parasitic pole at 10¹⁸ rad/s does not stretch
the axis), and ends at π/Ts for a sampled system. Its points follow the curve: an interval is halved (in log ω)
while the response turns by more than :data:`MAX_PHASE_STEP` degrees across it, changes its
magnitude by more than :data:`MAX_MAGNITUDE_STEP` dB, or moves by more than :data:`MAX_CHORD` of its
own size (and of its distance from −1) in the Nyquist plane, so a lightly damped resonance is drawn
as a smooth circle and not as a polygon.
"""

from __future__ import annotations

import math

import control
import numpy as np

from workbench.analysis.frequency import continuous_poles_and_zeros, evaluate, nyquist_frequency

#: decades shown beyond the slowest and the fastest pole or zero
MARGIN_DECADES = 1.0
#: decades shown at most, and at least, either side of the crossover frequencies
SPAN_DECADES = 4.0
COVER_DECADES = 2.0
#: points per decade before refinement
BASE_POINTS = 40
#: refinement limits between neighbouring points: phase (deg), magnitude (dB), Nyquist chord (fraction)
MAX_PHASE_STEP = 2.0
MAX_MAGNITUDE_STEP = 0.5
MAX_CHORD = 0.03
#: halvings of the grid at most, and points at most
MAX_ROUNDS = 12
MAX_POINTS = 4000


def plot_range(system: control.StateSpace, anchors=()) -> tuple[float, float]:
    """The ω range (rad/s) a figure of ``system`` shows: its poles and zeros ± :data:`MARGIN_DECADES`, at least
    :data:`COVER_DECADES` and at most :data:`SPAN_DECADES` either side of the finite, positive ``anchors``
    (crossover frequencies), and up to π/Ts exactly for a sampled system.

    Examples
    --------
    >>> low, high = plot_range(control.tf([100.0], [1.0, 2.0, 100.0]))
    >>> round(low, 6), round(high, 6)
    (1.0, 100.0)
    >>> plot_range(control.ss(control.tf([1.0], [1e-18, 1.0])), anchors=[1.0])
    (0.01, 10000.0)
    """
    magnitudes = np.abs(continuous_poles_and_zeros(system))
    magnitudes = magnitudes[np.isfinite(magnitudes) & (magnitudes > 1e-9)]
    anchors = [a for a in anchors if a is not None and math.isfinite(a) and a > 0]
    centre = magnitudes if magnitudes.size else np.array(anchors or [1.0])
    low, high = centre.min() / 10**MARGIN_DECADES, centre.max() * 10**MARGIN_DECADES
    if anchors:
        low = min(max(low, min(anchors) / 10**SPAN_DECADES), min(anchors) / 10**COVER_DECADES)
        high = max(min(high, max(anchors) * 10**SPAN_DECADES), max(anchors) * 10**COVER_DECADES)
    nyquist = nyquist_frequency(system)
    if math.isfinite(nyquist):
        high = nyquist
        low = min(low, nyquist / 10)
    if not low < high:
        low, high = high / 100, high
    return float(low), float(high)


def _coarse(interval_responses: np.ndarray) -> np.ndarray:
    """Which intervals between neighbouring responses ``L[k], L[k+1]`` exceed a refinement limit."""
    first, second = interval_responses[:-1], interval_responses[1:]
    with np.errstate(divide="ignore", invalid="ignore"):
        phase = np.degrees(np.abs(np.angle(second / first)))
        magnitude = 20 * np.abs(np.log10(np.abs(second) / np.abs(first)))
        chord = np.abs(second - first)
        relative = chord / np.minimum(np.abs(first), np.abs(second))
        critical = chord / np.minimum(np.abs(1 + first), np.abs(1 + second))
    return ~((phase <= MAX_PHASE_STEP) & (magnitude <= MAX_MAGNITUDE_STEP)
             & ((relative <= MAX_CHORD) | (critical <= MAX_CHORD)))


def adaptive_response(system: control.StateSpace, anchors=()) -> tuple[np.ndarray, np.ndarray]:
    """``(ω, G(jω))`` of a SISO system on a grid over :func:`plot_range` refined where the curve turns.

    Parameters
    ----------
    system : control.StateSpace
        Continuous or sampled.
    anchors : sequence of float
        Crossover frequencies the range is centred on (rad/s); non-finite ones are ignored.

    Examples
    --------
    A resonance with 1 % damping gets its points where the phase turns:

    >>> omega, response = adaptive_response(control.ss(control.tf([100.0], [1.0, 0.2, 100.0])))
    >>> bool(np.degrees(np.abs(np.angle(response[1:] / response[:-1]))).max() <= MAX_PHASE_STEP)
    True
    """
    low, high = plot_range(system, anchors)
    count = max(2, math.ceil(math.log10(high / low) * BASE_POINTS) + 1)
    omega = np.logspace(math.log10(low), math.log10(high), count)
    omega[-1] = high
    response = evaluate(system, omega)
    for _ in range(MAX_ROUNDS):
        coarse = np.nonzero(_coarse(response) & np.isfinite(response[:-1]) & np.isfinite(response[1:]))[0]
        if not coarse.size or omega.size + coarse.size > MAX_POINTS:
            break
        middles = np.sqrt(omega[coarse] * omega[coarse + 1])
        omega = np.insert(omega, coarse + 1, middles)
        response = np.insert(response, coarse + 1, evaluate(system, middles))
    return omega, response
