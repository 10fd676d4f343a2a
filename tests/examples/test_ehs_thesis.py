"""The EHS bachelor thesis (ehs_thesis.md): published numbers, the thesis's claims, the LuGre servo plant.

Tolerances sit next to each number; the published values are those of the digest (Table 3.1, 3.2,
eq. 19, the stated range "0 < K < 50") and its recomputed [C] values where it prints them.
"""

import math
from dataclasses import replace
from pathlib import Path

import control
import numpy as np
import pytest

from workbench.analysis import gain_margin, static_gain
from workbench.analysis.references import Step
from workbench.analysis.simulation import simulate
from workbench.errors import ParameterError
from workbench.plants.checks import assert_exact_jacobian_matches_finite_differences
from workbench.plants.ehs_thesis import LuGreServo
from workbench.tuning import rydberg_proportional

EXAMPLE = Path(__file__).parents[2] / "designs" / "examples" / "ehs_thesis.py"

#: rows where the thesis (or the digest's reading) is wrong or has a second reading; each must carry a note
NOT_OK = {
    "R1 eq. (19): s^3 coefficient vs chain (16)·(18), Table 3.1 as printed",
    "R1 eq. (19): s^2 coefficient vs chain (16)·(18), Table 3.1 as printed",
    "R1 eq. (19): s^1 coefficient vs chain (16)·(18), Table 3.1 as printed",
    "R1 eq. (19): s^0 coefficient vs chain (16)·(18), Table 3.1 as printed",
    "R1 eq. (19) complex poles: ω_v (Table 3.1)",
    "R1 eq. (19) real poles: K_s = M_p·p3·p4 (Table 3.1)",
    "R2 Routh–Hurwitz: upper stable gain",
    "R2 Routh–Hurwitz: lower stable gain",
    "R3 claim (abstract): the uncontrolled system is unstable",
    "R3 claim on the Table 3.1 plant: P control leaves a large steady-state error",
    "§1.7 ω_h (X_s = half stroke, as eqs. (9)/(10) read)",
    "§2.2 pre-sliding damping with the model's viscous α₂",
}


@pytest.fixture(scope="module")
def plant(example):
    return example.friction_plant()


# -- published numbers ------------------------------------------------------------------------------
def test_at_least_eight_published_numbers_are_reproduced(rows):
    reproduced = [q for q, row in rows.items() if row["ok"] and row["unit"] != "claim (1 = holds)"]
    assert len(reproduced) >= 8, reproduced


def test_exactly_the_expected_rows_do_not_reproduce(failing):
    """Their notes are checked for every example by tests/test_examples.py."""
    assert failing == NOT_OK


@pytest.mark.parametrize("quantity, published, rel", [
    ("§1.7 K_q = K·√(P_s/2)", 0.0771, 1e-3),                        # digest prints 3 digits
    ("§1.7 K_q/A_p", 117.9, 1e-3),
    ("§1.7 k_h = 4βA_p²/V_t (V_t = A_p·X_s)", 3.66e7, 2e-3),
    ("§1.7 ω_h (X_s = full stroke)", 2017.0, 1e-3),
    ("§1.7 ζ_h from B_s only", 0.055, 5e-3),
    ("§2.2 maximum actuator force A_p·P_s", 13.73e3, 1e-3),
    ("§2.2 breakaway load pressure (steady creep at 0.1 mm/s)", 0.898e6, 1e-3),
    ("§2.2 pre-sliding natural frequency √(σ₀/M_p)", 800.7, 1e-3),
    ("R1 eq. (19) complex poles: ζ_v (Table 3.1)", 0.48, 2e-3),
])
def test_published_number(rows, quantity, published, rel):
    assert rows[quantity]["published"] == published
    assert rows[quantity]["computed"] == pytest.approx(published, rel=rel)


def test_eq_19_is_the_chain_with_unit_valve_frequency_and_200_N_per_m(example):
    """(19) = (s² + 0.96s + 1)(9s² + 2000s + 200) to the printed digits (0.1 %), not Table 3.1's chain."""
    np.testing.assert_allclose(example.component_chain(1.0, 200.0), example.DENOMINATOR, rtol=1e-3)
    reading = example.chain_reading_of_19()
    assert reading["omega_v"] == pytest.approx(1.0, abs=1e-3)
    assert reading["K_s"] == pytest.approx(200.0, rel=1e-3)
    assert example.component_chain()[1] / example.DENOMINATOR[1] > 3  # as printed: 6614 against 2010


# -- R2: Routh–Hurwitz ----------------------------------------------------------------------------------
def test_routh_limits_equal_the_exact_gain_margin(example):
    low, high, omega = example.routh_gain_limits()
    margin = gain_margin(example.thesis_plant())
    assert low == -200.0
    assert high == pytest.approx(margin.value, rel=1e-9)                 # 2113.2
    assert omega == pytest.approx(margin.frequency, rel=1e-9)            # 1.0445 rad/s, P_u = 6.015 s
    assert high == pytest.approx(2113.21, abs=0.01)


@pytest.mark.parametrize("gain, stable", [(-199.0, True), (-201.0, False), (50.0, True), (2113.0, True),
                                          (2114.0, False)])
def test_routh_range_matches_closed_loop_poles(example, gain, stable):
    assert bool(np.all(example.proportional_loop(gain).poles().real < 0)) is stable


# -- R3: the K = 10 loop (Fig. 3.8) ------------------------------------------------------------------------
def test_k10_loop_is_stable_with_95_percent_steady_state_error(example):
    loop = example.proportional_loop(10.0)
    assert np.all(loop.poles().real < 0)
    assert static_gain(loop) == pytest.approx(10 / 210, rel=1e-12)
    info = control.step_info(loop)
    assert info["Overshoot"] == pytest.approx(0.0, abs=1e-6)
    assert info["RiseTime"] == pytest.approx(20.4, rel=0.01)             # slow pole near −0.105 1/s


def test_thesis_claim_verdicts(rows):
    verdicts = {q: row["computed"] for q, row in rows.items() if row["unit"] == "claim (1 = holds)"}
    assert verdicts == {
        "R2 claim: every K in (0, 50) is stable": 1.0,
        "R3 claim (Fig. 3.8): K = 10 gives a large steady-state error": 1.0,
        "R3 claim (abstract): the uncontrolled system is unstable": 0.0,
        "R3 claim on the Table 3.1 plant: P control leaves a large steady-state error": 0.0,
        "§1.1 claim (15): the coil/amplifier is a constant gain": 1.0,
    }


# -- R5: PID on (19) ----------------------------------------------------------------------------------------
def test_ziegler_nichols_pid_from_the_ultimate_gain(example):
    """Kp = 0.6·K_u, T_i = P_u/2, T_d = P_u/8 with K_u = 2113.2, P_u = 6.015 s; certified margins."""
    _, ultimate, omega = example.routh_gain_limits()
    period = 2 * math.pi / omega
    pid = example.ziegler_nichols_pid().pid
    assert pid.kp == pytest.approx(0.6 * ultimate, rel=1e-9)
    assert pid.ki == pytest.approx(pid.kp / (period / 2), rel=1e-9)
    assert pid.kd == pytest.approx(pid.kp * period / 8, rel=1e-9)
    analysis = example.pid_designs()["ziegler_nichols"]
    assert analysis.stable
    assert analysis.gain_margin.value_db == pytest.approx(10.39, abs=0.01)
    assert analysis.phase_margin.value_deg == pytest.approx(43.5, abs=0.1)


def test_tuned_pid_meets_its_certified_margins_without_steady_state_error(example):
    analysis = example.pid_designs()["casadi_tuner"]
    assert analysis.stable
    assert analysis.gain_margin.value_db >= 6.0 - 1e-3
    assert analysis.phase_margin.value_deg >= 45.0 - 1e-3
    assert static_gain(analysis.loop.channel("position", "reference")) == pytest.approx(1.0, rel=1e-9)


# -- the LuGre servo plant ----------------------------------------------------------------------------------
@pytest.fixture(scope="module", params=[0.0, 1e-4, 0.3, -0.05], ids=lambda v: f"v={v:g}")
def point(plant, request):
    return plant.operating_point(position=0.03, velocity=request.param)


def test_operating_point_is_steady(plant, point):
    derivatives = plant.derivatives(point.state, point.input) / plant.state_scale
    assert np.max(np.abs(derivatives[1:])) < 1e-8  # scaled residual, 1/s


def test_exact_jacobian_matches_central_differences(plant, point):
    assert_exact_jacobian_matches_finite_differences(plant, point, rtol=1e-6)


@pytest.mark.parametrize("velocity", [-0.2, 0.01, 0.032, 0.5])
def test_steady_friction_is_the_stribeck_curve(plant, velocity):
    """F_ss = (α₀ + α₁·exp(−(v/v_s)²))·sign v + α₂·v (digest §1.5), within the regularisation w²/(2v²)."""
    f = plant.friction
    point = plant.operating_point(position=0.05, velocity=velocity)
    force = plant.outputs(point.state, point.input)[plant.output_names.index("friction_force")]
    closed_form = ((f.coulomb_friction + f.stribeck_friction * math.exp(-(velocity / f.stribeck_velocity) ** 2))
                   * math.copysign(1.0, velocity) + f.viscous_friction * velocity)
    assert force == pytest.approx(closed_form, rel=f.velocity_width ** 2 / velocity ** 2)


def test_spring_force_is_carried_by_the_load_pressure(plant):
    """At rest 20 mm off centre the load pressure holds K_s·Δx = 0.2 N."""
    point = plant.operating_point(position=0.07)
    load_pressure = plant.outputs(point.state, point.input)[plant.output_names.index("load_pressure")]
    assert load_pressure * plant.servo.actuator.piston_area == pytest.approx(10.0 * 0.02, rel=1e-6)


def test_friction_at_rest_is_the_presliding_spring(plant):
    """Linearized at rest: ∂F/∂z = σ₀·(1 − σ₁·w/g(0)), ∂F/∂v = σ₁ + α₂, ∂ż/∂v = 1."""
    f = plant.friction
    point = plant.operating_point(position=0.05)
    a, _, c, _ = plant.jacobians(point)
    force = c[plant.output_names.index("friction_force")]
    z, v = plant.state_names.index("bristle_deflection"), plant.state_names.index("velocity")
    assert force[z] == pytest.approx(f.bristle_stiffness * (1 - f.bristle_damping * f.velocity_width
                                                            / f.breakaway_force), rel=1e-12)
    assert force[v] == pytest.approx(f.bristle_damping + f.viscous_friction, rel=1e-12)
    assert a[z, v] == pytest.approx(1.0, rel=1e-12)


def test_nonlinear_step_with_friction_reaches_the_target(example, plant):
    """A 1 mm step under the Rydberg P gain (CVODES BDF copes with the stiff bristles)."""
    controller = rydberg_proportional(example.physical_servo()).controller
    response = simulate(plant, controller, Step(1e-3, initial=0.05), 0.1)
    metrics = response.step_metrics(0.05, 0.051)
    assert abs(metrics.steady_state_error) < 1e-5
    assert metrics.overshoot < 0.01
    assert np.abs(response.output("friction_force")).max() < 2e3


@pytest.mark.parametrize("build, name", [
    (lambda friction, servo: replace(friction, bristle_stiffness=0.0), "bristle_stiffness"),
    (lambda friction, servo: replace(friction, coulomb_friction=-1.0), "coulomb_friction"),
    (lambda friction, servo: replace(friction, velocity_width=0.0), "velocity_width"),
    (lambda friction, servo: LuGreServo(servo=servo, friction=friction, spring_stiffness=-1.0), "spring_stiffness"),
])
def test_bad_parameters_raise(plant, build, name):
    with pytest.raises(ParameterError, match=name):
        build(plant.friction, plant.servo)


def test_wrong_component_types_raise(plant):
    with pytest.raises(TypeError, match="friction"):
        LuGreServo(servo=plant.servo, friction=plant.servo.load)
    with pytest.raises(TypeError, match="servo"):
        LuGreServo(servo=plant.servo.valve, friction=plant.friction)
