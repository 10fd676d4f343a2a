"""Proportional position loop: exact margins, bandwidth, stiffness (Rydberg §4.2.1, §7.1, Appendix 1)."""

import math
from dataclasses import replace

import control
import numpy as np
import pytest

from workbench.analysis import analyse_position_loop, error_budget, gain_margin, phase_margin
from workbench.plants import FirstOrderValve, SecondOrderValve

SECTION_7_1_GAIN = 0.1  # Ksa, A/V (rydberg_ch6-7.md §3.1 E1)


@pytest.fixture
def section_7_1(section_7_1_servo):
    servo = section_7_1_servo
    return servo, analyse_position_loop(servo, SECTION_7_1_GAIN, servo.operating_point(position=0.2))


def test_section_7_1_loop_gain(section_7_1):
    """E2: Kv = Ksa·Kqi·Kf/Ap = 20 1/s (smoothing of √Δp costs ~2e-7 in Kqi)."""
    _, analysis = section_7_1
    assert analysis.K_v == pytest.approx(20.0, rel=1e-6)


def test_section_7_1_gain_margin_matches_closed_form(section_7_1):
    """E2/E6: Am = −20·log10(Kv/(2δhωh)) = 6.021 dB with an ideal valve, at the phase crossover ωh (eq. 4-25)."""
    servo, analysis = section_7_1
    characteristics = servo.characteristics(servo.operating_point(position=0.2))
    closed_form = -20 * math.log10(analysis.K_v / (2 * characteristics.delta_h * characteristics.omega_h))
    assert analysis.gain_margin.value_db == pytest.approx(closed_form, abs=1e-6)
    assert analysis.gain_margin.value_db == pytest.approx(6.02, abs=0.01)
    assert analysis.gain_margin.frequency == pytest.approx(characteristics.omega_h, rel=1e-9)


@pytest.mark.parametrize("dynamics", [None, FirstOrderValve(bandwidth=200.0),
                                      SecondOrderValve(natural_frequency=400.0, damping=0.5)])
def test_margins_agree_with_python_control(section_7_1_servo, dynamics):
    servo = section_7_1_servo
    if dynamics is not None:
        servo = replace(servo, valve=replace(servo.valve, dynamics=dynamics))
    analysis = analyse_position_loop(servo, SECTION_7_1_GAIN, servo.operating_point(position=0.2))
    gm, pm, _, w180, wc, _ = control.stability_margins(analysis.loop.open_loop)
    assert analysis.gain_margin.value_db == pytest.approx(20 * math.log10(gm), abs=1e-6)
    assert analysis.gain_margin.frequency == pytest.approx(w180, rel=1e-6)
    assert analysis.phase_margin.value_deg == pytest.approx(pm, abs=1e-6)
    assert analysis.phase_margin.frequency == pytest.approx(wc, rel=1e-6)


def test_first_order_valve_loop_equals_textbook_open_loop(section_7_1_servo):
    """Eq. (4-24): Au = Kv/((1 + s/ωv)·s·(s²/ωh² + 2δh·s/ωh + 1)) with the §7.1 valve ωv = 200 rad/s.

    The valve lag moves the phase crossover below ωh, off the resonance peak, so here the margin
    grows (measured 7.03 dB against 6.02 dB with an ideal valve).
    """
    slow = replace(section_7_1_servo, valve=replace(section_7_1_servo.valve, dynamics=FirstOrderValve(200.0)))
    analysis = analyse_position_loop(slow, SECTION_7_1_GAIN, slow.operating_point(position=0.2))
    omega_h, delta_h = 129.0994, 0.154919
    s = control.tf("s")
    textbook = 20.0 / ((1 + s / 200.0) * s * (s**2 / omega_h**2 + 2 * delta_h * s / omega_h + 1))
    gm, _, _, w180, _, _ = control.stability_margins(textbook)
    assert analysis.gain_margin.value_db == pytest.approx(20 * math.log10(gm), abs=1e-3)
    assert analysis.gain_margin.frequency == pytest.approx(w180, rel=1e-5)
    assert analysis.gain_margin.frequency < omega_h


def test_phase_margin_is_close_to_90_degrees(section_7_1):
    """§4.2.1: with Am = 6 dB the phase margin is close to 90°, not critical; ωc ≈ Kv."""
    _, analysis = section_7_1
    assert 80.0 < analysis.phase_margin.value_deg < 90.0
    assert analysis.phase_margin.frequency == pytest.approx(20.0, rel=0.1)


def test_bandwidth_is_about_the_loop_gain_and_matches_python_control(section_7_1):
    """§4.2.1: ωb ≈ ωc ≈ Kv (an approximation: 10 % here); exact −3 dB value cross-checked with python-control."""
    _, analysis = section_7_1
    reference = control.bandwidth(analysis.loop.channel("position", "reference"))
    assert analysis.bandwidth == pytest.approx(reference, rel=1e-6)
    assert analysis.bandwidth == pytest.approx(analysis.K_v, rel=0.1)


def test_static_stiffness_matches_closed_form(section_7_1):
    """§7.1.2: Sc(0) = Kv·Ap²/Kce = 20·(2.5e-3)²/1e-11 = 1.25e7 N/m."""
    _, analysis = section_7_1
    assert analysis.static_stiffness == pytest.approx(20.0 * 2.5e-3**2 / 1.0e-11, rel=1e-6)


@pytest.mark.parametrize("omega, ratio", [(1.0, 1.001), (10.0, 1.073), (20.0, 1.219), (50.0, 1.398),
                                          (100.0, 0.746), (200.0, 2.845), (1000.0, 118.0)])
def test_dynamic_stiffness_table(section_7_1, omega, ratio):
    """rydberg_ch6-7.md §3.1: |Sc/Ks| of the exact form, ideal valve, three significant figures (tol 0.1 %)."""
    _, analysis = section_7_1
    assert analysis.dynamic_stiffness(omega)[0] / analysis.static_stiffness == pytest.approx(ratio, rel=1e-3)


def test_dynamic_stiffness_minimum(section_7_1):
    """rydberg_ch6-7.md §3.1: min |Sc/Ks| = 0.288 at 126.7 rad/s (the factored "≈" form would give 0.591)."""
    _, analysis = section_7_1
    omega = np.linspace(100.0, 150.0, 5001)
    ratio = analysis.dynamic_stiffness(omega) / analysis.static_stiffness
    assert ratio.min() == pytest.approx(0.288, abs=5e-4)
    assert omega[ratio.argmin()] == pytest.approx(126.7, abs=0.05)


def test_margins_of_a_loop_without_crossings():
    """A first-order loop never reaches −180°: infinite gain margin; phase margin from its crossover."""
    loop = control.ss(control.tf([10.0], [1.0, 1.0]))
    assert math.isinf(gain_margin(loop).value_db)
    assert phase_margin(loop).frequency == pytest.approx(math.sqrt(99.0), rel=1e-9)


def test_error_budget_of_section_7_1(section_7_1, section_7_1_servo):
    """§7.1.2: threshold error ΔXp = ε·iN/(Ksa·Kf); load error ΔF/Sc."""
    _, analysis = section_7_1
    budget = error_budget(analysis, load_force=1.0e4, threshold_current=0.01 * 0.05, amplifier_gain=SECTION_7_1_GAIN,
                          transducer_gain=section_7_1_servo.transducer_gain, allowed_error=1.2e-3)
    assert budget.threshold_error == pytest.approx(0.01 * 0.05 / (0.1 * 25.0), rel=1e-12)
    assert budget.load_force_error == pytest.approx(1.0e4 / analysis.static_stiffness, rel=1e-12)
    assert budget.passed


def test_a_crossing_that_lands_on_the_grid_is_found():
    """refined_roots: a zero exactly at a grid point is a root (a phase crossover at a grid frequency)."""
    from workbench.analysis.frequency import refined_roots
    grid = np.array([1.0, 2.0, 3.0, 4.0])
    values = grid - 3.0
    assert refined_roots(lambda w: w - 3.0, grid, values) == [3.0]
