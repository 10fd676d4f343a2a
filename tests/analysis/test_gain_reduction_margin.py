"""Gain margins both ways: the upward margin and the gain-reduction margin of conditionally stable loops.

Each loop is checked against python-control's ``stability_margins`` (every crossover, ``returnall``)
and against the closed-loop poles: ``k·L`` with ``k`` at either margin has a pole on the imaginary
axis, is stable just inside the interval and unstable just outside it.
"""

import math

import control
import numpy as np
import pytest

from workbench.analysis.frequency import GainMargin, gain_margin, phase_crossovers

S = control.tf("s")

#: type 0 around an open-loop unstable pole: L(0) = −4, stable for 0.25 < k < 1.62 (crossovers at ω = 0 and 15.7 rad/s)
NEGATIVE_DC = control.ss(4 * (S + 1) / ((S - 1) * (S / 10 + 1) ** 3))
#: type 1 around an open-loop unstable pole: phase crossovers at 0.67 rad/s (|L| > 1) and 14.9 rad/s (|L| < 1)
CONDITIONAL = control.ss(1.8 * (S + 1) ** 2 / (S * (S - 1) * (S / 10 + 1) ** 3))

#: relative step outside / inside the stable gain interval for the pole checks
NUDGE = 1e-3


def largest_real_part(loop, gain: float) -> float:
    return float(np.max(control.feedback(gain * loop, 1).poles().real))


def python_control_factors(loop) -> np.ndarray:
    """1/|L(jω180)| at every phase crossover python-control finds."""
    gm, *_ = control.stability_margins(loop, returnall=True)
    return np.asarray(gm, dtype=float)


@pytest.mark.parametrize("loop", [NEGATIVE_DC, CONDITIONAL], ids=["negative_dc", "interior"])
def test_margins_equal_python_control(loop):
    """Upward: the smallest factor above 1; reduction: the largest below 1 (1e-6 dB)."""
    factors = python_control_factors(loop)
    margin = gain_margin(loop)
    assert margin.value_db == pytest.approx(20 * math.log10(factors[factors > 1].min()), abs=1e-6)
    assert margin.reduction_db == pytest.approx(-20 * math.log10(factors[factors < 1].max()), abs=1e-6)


@pytest.mark.parametrize("loop", [NEGATIVE_DC, CONDITIONAL], ids=["negative_dc", "interior"])
def test_margins_bound_the_stable_gain_interval(loop):
    """Stable at k = 1; a pole on the imaginary axis at both ends; unstable just outside, stable just inside."""
    margin = gain_margin(loop)
    low, high = 10 ** (-margin.reduction_db / 20), 10 ** (margin.value_db / 20)
    assert largest_real_part(loop, 1.0) < 0
    for edge in (low, high):
        assert largest_real_part(loop, edge) == pytest.approx(0.0, abs=1e-6)
    assert largest_real_part(loop, low * (1 + NUDGE)) < 0 < largest_real_part(loop, low * (1 - NUDGE))
    assert largest_real_part(loop, high * (1 - NUDGE)) < 0 < largest_real_part(loop, high * (1 + NUDGE))


def test_negative_dc_gain_is_a_crossover_at_zero_frequency():
    """L(0) = −4 is on the negative real axis without any sign change of Im L: 20·log10(4) = 12.04 dB at ω = 0."""
    margin = gain_margin(NEGATIVE_DC)
    assert margin.reduction_frequency == 0.0
    assert margin.reduction_db == pytest.approx(20 * math.log10(4.0), abs=1e-12)
    assert margin.frequency == pytest.approx(15.7435, rel=1e-5)  # python-control: 15.74353027


def test_interior_reduction_crossover_frequency():
    """The low crossover (|L| > 1) and the high one (|L| < 1) at python-control's frequencies (1e-8 relative)."""
    _, _, _, frequencies, _, _ = control.stability_margins(CONDITIONAL, returnall=True)
    margin = gain_margin(CONDITIONAL)
    assert margin.reduction_frequency == pytest.approx(min(frequencies), rel=1e-8)
    assert margin.frequency == pytest.approx(max(frequencies), rel=1e-8)


def test_worst_is_the_smaller_margin():
    margin = gain_margin(CONDITIONAL)
    assert margin.worst_db == min(margin.value_db, margin.reduction_db)
    assert GainMargin(6.0, 90.0).worst_db == 6.0  # no reduction crossover: inf, the upward margin is the worst


def test_phase_crossovers_carry_the_signed_gain_change():
    """−20·log10|L| per crossover: negative where the gain must fall to reach −1."""
    signs = [np.sign(c.value_db) for c in phase_crossovers(CONDITIONAL)]
    assert signs == [-1.0, 1.0]


def test_ordinary_loop_has_no_reduction_margin():
    """A stable type-1 loop, 100/(s(s + 1)(s + 10)): upward margin 20·log10(110/100) dB (Routh), no reduction."""
    margin = gain_margin(control.ss(100 / (S * (S + 1) * (S + 10))))
    assert margin.value_db == pytest.approx(20 * math.log10(1.1), abs=1e-9)
    assert math.isinf(margin.reduction_db) and math.isnan(margin.reduction_frequency)


def test_crossover_on_the_stability_boundary_has_both_margins_zero():
    """8/(s + 1)³ crosses −180° at ω = √3 with |L| = 1 exactly: critically stable, neither way has any margin."""
    margin = gain_margin(control.ss(8 / (S + 1) ** 3))
    assert margin.value_db == 0.0 and margin.reduction_db == 0.0
    assert margin.frequency == pytest.approx(math.sqrt(3), rel=1e-12)


def test_no_phase_crossover_gives_infinite_margins():
    margin = gain_margin(control.ss(10 / (S * (S + 1))))
    assert math.isinf(margin.value_db) and math.isinf(margin.reduction_db) and math.isinf(margin.worst_db)
