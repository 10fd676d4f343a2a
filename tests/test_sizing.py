"""Rydberg Appendix 1: the sizing chain, then the certified analysis of the sized plant.

Reference numbers: rydberg_ch8-9_appendix.md §3 (book values, "within 1 % or the book's rounding").
"""

from dataclasses import replace

import pytest

from workbench.analysis import analyse_position_loop, error_budget
from workbench.errors import ParameterError
from workbench.sizing import PositionServoRequirements, size_position_servo

REQUIREMENTS = PositionServoRequirements(
    max_load_force=28e3, moving_mass=900.0, max_velocity=0.75, supply_pressure=21e6, bulk_modulus=1.0e9,
    stroke=1.0, bandwidth=12.0, amplitude_margin_db=6.0, rated_current=0.050, transducer_gain=10.0,
    stiffness_load_force=10e3, allowed_position_error=2.0e-3, threshold_error=0.5e-3,
)
BOOK_ROUNDING = 0.01  # relative; the book prints two or three significant figures


@pytest.fixture(scope="module")
def sizing():
    return size_position_servo(REQUIREMENTS)


@pytest.fixture(scope="module")
def improved():
    return size_position_servo(replace(REQUIREMENTS, centre_leakage=0.6e-11))


@pytest.mark.parametrize("symbol, book", [
    ("A_p", 0.002), ("q_N", 0.0015), ("K_qiN", 0.03), ("K_qi0", 0.052), ("K_c0", 1.2e-11), ("q_c", 0.00025),
    ("omega_h,min", 94.3), ("delta_h,min", 0.127), ("K_sa", 0.046), ("S_c", 4.0e6), ("S_c,req", 5.0e6),
])
def test_book_design_values(sizing, symbol, book):
    assert sizing[symbol] == pytest.approx(book, rel=BOOK_ROUNDING)


def test_rated_flow_is_90_litres_per_minute(sizing):
    assert sizing["q_N"] * 60e3 == pytest.approx(90.0, rel=1e-12)


def test_leakage_is_exact_for_the_margin(sizing):
    """The book takes Kv = δh·ωh (Am ≈ 6 dB) and gets 1.2e-11; exactly 6.0 dB needs 1.197e-11 (factor 1.0024)."""
    assert sizing["K_c0"] == pytest.approx(1.2e-11 / (2 * 10 ** -0.3), rel=1e-9)
    assert sizing["A_m"] == pytest.approx(6.0, abs=1e-9)
    assert sizing["omega_h,min"] * sizing["delta_h,min"] == pytest.approx(12.0 * 10 ** 0.3 / 2, rel=1e-9)


def test_every_step_names_its_formula_and_source(sizing):
    for step in sizing.steps:
        assert step.formula and step.reference, step.symbol


def test_stiffness_requirement_is_reported_failed(sizing):
    """Slide c2: 4e6 N/m < 5e6 N/m required; the design must be improved."""
    assert sizing["S_c"] < sizing["S_c,req"]
    assert "below the requirement" in next(s.note for s in sizing.steps if s.symbol == "S_c")


@pytest.mark.parametrize("symbol, book", [("S_c", 8.0e6), ("DeltaX_p,FL", 0.00125), ("Delta_i_TH", 0.00023),
                                          ("DeltaX_p,tot", 0.00175)])
def test_low_leakage_valve_values(improved, symbol, book):
    """Slides c3, c4 with Kc0 = 0.6e-11."""
    assert improved[symbol] == pytest.approx(book, rel=BOOK_ROUNDING)


def test_threshold_is_half_a_percent_of_rated_current(improved):
    """Slide c4: 0.00023 A = 0.0046·iN, "0.5 % of iN"."""
    assert improved["Delta_i_TH/i_N"] == pytest.approx(0.0046, rel=BOOK_ROUNDING)


def test_low_leakage_valve_loses_the_margin(improved):
    """Halving Kc0 halves δh: with Ksa unchanged Am drops to 0 dB (the book adds pressure feedback, slide c3)."""
    assert improved["A_m"] == pytest.approx(0.0, abs=0.05)
    assert "feedback" in next(s.note for s in improved.steps if s.symbol == "A_m")


# -- certified: the same numbers measured on the exact linearization of the sized nonlinear plant ------------

@pytest.fixture(scope="module")
def certified(sizing):
    servo = sizing.servo()
    point = servo.operating_point(position=0.5)
    return servo, point, analyse_position_loop(servo, sizing.amplifier_gain, point)


def test_sized_plant_resonance(certified):
    servo, point, _ = certified
    characteristics = servo.characteristics(point)
    assert characteristics.omega_h == pytest.approx(94.3, rel=BOOK_ROUNDING)
    assert characteristics.delta_h == pytest.approx(0.127, rel=BOOK_ROUNDING)
    assert characteristics.K_qi == pytest.approx(0.052, rel=BOOK_ROUNDING)


def test_mid_stroke_is_the_worst_case(certified):
    servo, _, _ = certified
    resonance = servo.minimum_resonance()
    assert resonance.position == pytest.approx(0.5, abs=1e-6)
    assert resonance.omega_h == pytest.approx(94.28, abs=0.01)


def test_certified_gain_margin_is_six_decibels(certified):
    _, _, analysis = certified
    assert analysis.gain_margin.value_db == pytest.approx(6.0, abs=0.1)
    assert analysis.K_v == pytest.approx(12.0, rel=1e-5)


def test_certified_static_stiffness(certified):
    _, _, analysis = certified
    assert analysis.static_stiffness == pytest.approx(4.0e6, rel=BOOK_ROUNDING)


def test_certified_stiffness_with_low_leakage_valve(improved):
    servo = improved.servo()
    analysis = analyse_position_loop(servo, improved.amplifier_gain, servo.operating_point(position=0.5))
    assert analysis.static_stiffness == pytest.approx(8.0e6, rel=BOOK_ROUNDING)
    budget = error_budget(analysis, load_force=10e3, threshold_current=improved["Delta_i_TH"],
                          amplifier_gain=improved.amplifier_gain, transducer_gain=10.0, allowed_error=2e-3)
    assert budget.total_error == pytest.approx(1.75e-3, rel=BOOK_ROUNDING)
    assert budget.passed


def test_impossible_requirements_are_rejected():
    with pytest.raises(ParameterError, match="moving_mass"):
        replace(REQUIREMENTS, moving_mass=0.0)
    with pytest.raises(ParameterError, match="rated_valve_drop"):
        replace(REQUIREMENTS, rated_valve_drop=30e6)
