"""The n-DOF manipulator chapter (manipulator_bsmc.md): the joint model (valve dynamics with hysteresis and
limits, swept rotary actuator, the §1.6 form), exact Jacobians against finite differences, the example's
rows, the CasADi-tuned PID and the rollout-tuned BSMC on the nonlinear joint.

The chapter prints no numbers (digest §0, §2): the rows are claims checked on the model, and the digest's
own §3 BSMC runs. Not ok: the digest's printed classic third-order form, whose root lacks a factor 1/2,
and the two η = 10⁸ runs of digest §3 (+19 %, +21 %; the digest's reconstruction is not fully specified).
"""

import math
from pathlib import Path

import numpy as np
import pytest

from workbench.analysis import analyse_plant_loop
from workbench.analysis.tracking import tracking_metrics
from workbench.errors import ParameterError
from workbench.plants.base import OperatingPoint
from workbench.plants.checks import assert_exact_jacobian_matches_finite_differences
from workbench.plants.manipulator_joint import HystereticSecondOrderValve, SweptRotaryActuator, supply_power

EXAMPLE = Path(__file__).parents[2] / "designs" / "examples" / "manipulator_joint.py"
NOT_OK = {
    "§1.6 classic third-order form as printed, √(P_s − sgn(u)·x₃)",
    "digest §3 max|e| for t > 2 s, β_true = 1.3β, C_tl,true = 5×10⁻¹², η = 10⁸",
    "digest §3 max|e| for t > 2 s, β_true = 1.3β, C_tl,true = 5×10⁻¹², η = 10⁸, φ = 10⁴",
}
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
def test_rows_hold_except_the_printed_classic_form_and_two_digest_runs(rows, failing):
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


# -- BSMC on the joint (issue 7) -----------------------------------------------------------------------------
def test_digest_runs_within_their_tolerances(rows):
    """Digest §3's max|e| for t > 2 s: four of five within 5 % (measured 2.54e-5, 1.39e-2, 7.81e-5 m), the two
    η = 10⁸ runs within 25 % (1.43e-3 vs 1.2e-3, 1.57e-4 vs 1.3e-4 m)."""
    digest = {quantity: row for quantity, row in rows.items() if quantity.startswith("digest §3 max|e|")}
    assert len(digest) == 5
    assert all(row["rel_error"] <= 0.25 for row in digest.values())


def test_rollout_tuner_improves_the_hand_gains_and_certifies(example):
    """From k₁ = k₂ = 300, k₃ = 1000 the certified RMS error over 1 s falls 11.2 → 0.86 µm (factor 13, asserted ≥ 8);
    the rollout's ISE agrees with the certified one within 1 % (measured 1e-6); the gains end at their bounds."""
    result = example.bsmc_tuning()
    assert result.success and result.certified.locally_stable
    assert result.improvement >= 8.0
    assert result.rollout_ise == pytest.approx(result.certified.ise, rel=0.01)
    assert set(result.at_bounds) == {"bsmc.k1", "bsmc.k2", "bsmc.k3"}


@pytest.mark.parametrize("name, ratio", [("sine", 20.0), ("trapezoid", 20.0)])
def test_bsmc_beats_the_tuned_pid(example, name, ratio):
    """RMS error ratio PID / BSMC: measured 40 (sine: 34.8 µm vs 0.86 µm) and 43 (trapezoid: 99.7 vs 2.31 µm)."""
    pid, bsmc = (tracking_metrics(response(name)) for response in (example.pid_response, example.bsmc_response))
    assert pid.rms_error / bsmc.rms_error >= ratio


@pytest.mark.parametrize("bulk_modulus, leakage", [(1.3, 1.3), (1.3, 0.7), (0.7, 1.3), (0.7, 0.7)])
def test_bsmc_keeps_tracking_with_30_percent_model_errors(example, bulk_modulus, leakage):
    """Sine, plant βe and leakage ±30 % (controller model nominal): RMS 0.86–0.87 µm, max ≤ 1.70 µm measured;
    limits 1.5 µm RMS and 3 µm max."""
    metrics = tracking_metrics(example.bsmc_response("sine", bulk_modulus, leakage))
    assert metrics.rms_error < 1.5e-6 and metrics.max_error < 3e-6
