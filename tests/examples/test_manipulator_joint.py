"""The n-DOF manipulator chapter (manipulator_bsmc.md): the joint model (valve dynamics with hysteresis and
limits, swept rotary actuator, the §1.6 form), exact Jacobians against finite differences, the example's
rows, and the CasADi-tuned PID on the nonlinear joint.

The chapter prints no numbers (digest §0, §2): the rows are claims checked on the model; the one row that
is not ok is the digest's printed classic third-order form, whose root lacks a factor 1/2.
"""

import math
from pathlib import Path

import numpy as np
import pytest

from workbench.analysis import analyse_plant_loop
from workbench.errors import ParameterError
from workbench.plants.base import OperatingPoint
from workbench.plants.checks import assert_exact_jacobian_matches_finite_differences
from workbench.plants.manipulator_joint import HystereticSecondOrderValve, SweptRotaryActuator, supply_power

EXAMPLE = Path(__file__).parents[2] / "designs" / "examples" / "manipulator_joint.py"
NOT_OK = {"§1.6 classic third-order form as printed, √(P_s − sgn(u)·x₃)"}
VALVE = HystereticSecondOrderValve(natural_frequency=600.0, damping=0.7, hysteresis=3600.0, max_rate=200.0,
                                   max_acceleration=1.8e5, rate_width=4.0)


@pytest.fixture(scope="module")
def controller(example):
    return example.tuned_pid()


# -- the valve dynamics (3.14)-(3.15) ------------------------------------------------------------------------
def test_valve_without_hysteresis_and_limits_is_the_second_order_valve():
    plain = HystereticSecondOrderValve(natural_frequency=600.0, damping=0.7)
    assert plain.derivatives([0.2, 0.1], 0.5) == pytest.approx([60.0, 600.0 * 0.3 - 2 * 0.7 * 600.0 * 0.1])


def test_hysteresis_opposes_the_spool_rate():
    """Well above the sign width the term subtracts f̂ from the spool acceleration (rel 1e-9)."""
    without = HystereticSecondOrderValve(natural_frequency=600.0, damping=0.7)
    rate_state = 0.05  # ẋ̂ = 30 1/s ≫ rate_width = 1e-3 1/s
    hysteretic = HystereticSecondOrderValve(natural_frequency=600.0, damping=0.7, hysteresis=3600.0, rate_width=1e-3)
    difference = (without.derivatives([0.0, rate_state], 0.5)[1] - hysteretic.derivatives([0.0, rate_state], 0.5)[1])
    assert difference * 600.0 == pytest.approx(3600.0, rel=1e-9)


def test_rate_and_acceleration_limits_hold():
    """(3.15): a 10-stroke error cannot drive the rate or acceleration past the limits (LIMIT_WIDTH 1e-3 slack)."""
    rate, scaled_acceleration = VALVE.derivatives([-10.0, 2.0], 10.0)
    assert abs(rate) <= 200.0 * (1 + 1e-3)
    assert abs(scaled_acceleration * 600.0) <= 1.8e5 * (1 + 1e-3)


@pytest.mark.parametrize("field, value", [("hysteresis", -1.0), ("max_rate", 0.0), ("max_acceleration", -5.0),
                                          ("rate_width", 0.0)])
def test_valve_rejects_bad_parameters(field, value):
    with pytest.raises(ParameterError, match=field):
        HystereticSecondOrderValve(natural_frequency=600.0, **{field: value})


# -- the rotary actuator and the supply power ----------------------------------------------------------------
def test_swept_rotary_volumes():
    actuator = SweptRotaryActuator(displacement=2e-5, chamber_volume=5e-5, angle_range=(-1.5, 1.5))
    assert actuator.chamber_volumes(1.0) == pytest.approx((7e-5, 3e-5), rel=1e-12)


def test_swept_rotary_rejects_a_range_that_empties_a_chamber():
    with pytest.raises(ParameterError, match="angle_range"):
        SweptRotaryActuator(displacement=2e-5, chamber_volume=5e-5, angle_range=(-1.0, 2.5))


def test_supply_power_eq_3_13():
    assert supply_power(21e6, 1e-4, 0.9, 0.8) == pytest.approx(21e6 * 1e-4 / 0.72, rel=1e-12)
    with pytest.raises(ParameterError, match="volumetric_efficiency"):
        supply_power(21e6, 1e-4, 0.0)


# -- exact Jacobians --------------------------------------------------------------------------------------------
@pytest.mark.parametrize("joint, position", [("cylinder_joint", 0.03), ("rotary_joint", 0.4)])
def test_exact_jacobian_matches_finite_differences(example, joint, position):
    """rtol 1e-6 on scaled states, at a moving state with the spool in motion (hysteresis and limits active)."""
    servo = getattr(example, joint)()
    state = np.concatenate([[position, 0.3 * servo.state_scale[1], 0.6 * servo.supply_pressure,
                             0.3 * servo.supply_pressure], [0.4, 0.05]])
    assert_exact_jacobian_matches_finite_differences(servo, OperatingPoint(state, np.array([3.0, 200.0])))


# -- the example's rows ------------------------------------------------------------------------------------
def test_rows_hold_except_the_printed_classic_form(rows, failing):
    assert failing == NOT_OK
    assert all(row["note"] for row in rows.values())


def test_printed_classic_form_is_off_by_the_root_of_two(example):
    """The printed √(P_s − P_L) against the model's √((P_s − P_L)/2): the flow term is √2 too large."""
    assert example.classic_form_error(2.0, halved=False) > 0.3
    assert example.classic_form_error(2.0, halved=True) < example.FORM_TOLERANCE


def test_open_loop_step_reaches_the_closed_form_velocity(example):
    """23.43 mm/s for u = 2 V (rel 1e-3 after 50 ms)."""
    times, velocities = example.open_loop_step(example.cylinder_joint())
    assert velocities[-1] == pytest.approx(example.closed_form_velocity(), rel=1e-3)
    assert example.closed_form_velocity() == pytest.approx(0.023434, rel=1e-4)


# -- the PID loop ----------------------------------------------------------------------------------------------
def test_pid_loop_is_stable_with_its_certified_margins(example, controller):
    servo = example.cylinder_joint()
    analysis = analyse_plant_loop(servo.linearize(servo.operating_point(position=example.STROKE / 2)), controller)
    assert analysis.stable
    assert analysis.gain_margin.value_db >= 6.0 - 1e-6
    assert analysis.phase_margin.value_deg >= 45.0 - 1e-6


def test_pid_tracks_the_sine_on_the_nonlinear_joint(example, controller):
    """max|e| for t > 2 s below 0.1 mm (5.0e-5 m measured) on the plant with hysteresis and limits."""
    error = example.tracking_error(example.cylinder_joint(), controller)
    assert math.isfinite(error) and error < 1e-4


# -- report figures ----------------------------------------------------------------------------------------
@pytest.fixture(scope="module")
def figures(example):
    return example.figures()


def test_figures_have_the_required_captions_and_data(figures):
    captions = [caption for caption, _ in figures]
    for required in ("open loop", "PID"):
        assert any(required in caption for caption in captions), required
    for caption, figure in figures:
        assert any(axes.lines or axes.collections for axes in figure.axes), caption
