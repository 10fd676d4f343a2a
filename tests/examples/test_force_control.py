"""Hydraulic-robot force-control paper (force_control_paper.md): the two-stage flapper-nozzle valve.

The paper prints no results; the reference numbers are the digest's derived §3/§1.8 values, with
tolerances next to them. Closed forms: the null pilot pressures of the orifice bridge, the no-load
metering flow with clearance leakage, the seat spring–damper, the π-ladder line modes, the pendulum
holding balance and Coulomb + viscous friction.
"""

import math
from dataclasses import replace
from pathlib import Path

import control
import numpy as np
import pytest

from workbench.errors import ParameterError
from workbench.plants.base import OperatingPoint
from workbench.plants.checks import assert_exact_jacobian_matches_finite_differences
from workbench.plants.flapper_nozzle import (
    ARMATURE_STIFFNESS_AS_PRINTED,
    ARMATURE_STIFFNESS_CORRECTED,
    FlapperNozzleValve,
)
from workbench.plants.flapper_nozzle_servo import FlapperNozzleForceServo, Pendulum, table_1_line

EXAMPLE = Path(__file__).parents[2] / "designs" / "examples" / "force_control.py"
#: Table 1 as printed contradicts Fig. 3 (a settling step): each such row must carry a note
NOT_OK = {"Fig. 3 (a settling 30 mA step) with Table 1 as printed, K_θ = 9.45e-4 N·m/rad"}
READINGS = (ARMATURE_STIFFNESS_CORRECTED, ARMATURE_STIFFNESS_AS_PRINTED)


@pytest.fixture(scope="module")
def valve():
    return FlapperNozzleValve.table_1()


# -- published (derived) numbers ------------------------------------------------------------------
def test_rows_are_ok_except_the_printed_armature_stiffness(rows, failing):
    assert len(rows) >= 15
    assert failing == NOT_OK
    assert all(rows[name]["note"] for name in NOT_OK)


def test_step_response_digest_numbers(rows):
    # digest §3, K_θ = 9.45: t_63 = 4.46 ms, t_10–90 = 8.96 ms, t_95 = 12.7 ms (3 %), x_v = 0.8214 mm (0.2 %)
    for name, reference, tolerance in (("§3 30 mA step t_63, K_θ = 9.45", 4.46e-3, 0.03),
                                       ("§3 30 mA step t_10–90, K_θ = 9.45", 8.96e-3, 0.03),
                                       ("§3 30 mA step t_95, K_θ = 9.45", 12.7e-3, 0.03),
                                       ("§3 steady spool opening at 30 mA, K_θ = 9.45 N·m/rad", 0.8214e-3, 0.002)):
        assert rows[name]["computed"] == pytest.approx(reference, rel=tolerance)


# -- exact Jacobians --------------------------------------------------------------------------------
@pytest.mark.parametrize("stiffness", READINGS)
@pytest.mark.parametrize("current", [0.0, 0.03, -0.02])
def test_exact_jacobian_at_steady_states(example, stiffness, current):
    valve = FlapperNozzleValve.table_1(stiffness)
    assert_exact_jacobian_matches_finite_differences(valve, valve.operating_point(current, 3e6))


@pytest.mark.parametrize("side", [1.0, -1.0])
def test_exact_jacobian_in_seat_contact(valve, side):
    # flapper 0.5 µm into the seat, moving, spool off centre, ports loaded unequally
    theta = side * (valve.null_gap + 0.5e-6) / valve.flapper_length
    point = OperatingPoint(np.array([theta, side * 0.3, 17e6, 18.5e6, 2.1e6, -side * 0.4e-3, 0.05]),
                           np.array([side * 0.03, 12e6, 7e6]))
    assert_exact_jacobian_matches_finite_differences(valve, point)


# -- closed forms -------------------------------------------------------------------------------------
def test_null_pilot_pressures_match_the_orifice_bridge(example, valve):
    # Q_o = Q_n on each side and Q_ret = 2·Q_n: P_r = k·P_1/(1 + k), k = (2n/r)², P_1 = a²P_s/(a² + n²/(1 + k))
    a = math.pi * valve.inlet_diameter ** 2 / 4
    n = math.pi * valve.nozzle_diameter * valve.null_gap
    r = math.pi * valve.return_diameter ** 2 / 4
    k = (2 * n / r) ** 2
    p1 = a * a * valve.supply_pressure / (a * a + n * n / (1 + k))
    state = valve.operating_point(0.0).state
    assert state[2] == pytest.approx(p1, rel=1e-5)
    assert state[3] == pytest.approx(p1, rel=1e-5)
    assert state[4] == pytest.approx(k * p1 / (1 + k), rel=1e-5)


def test_no_load_metering_flow_with_clearance_leakage(valve):
    # at P_A = P_B = P_s/2: Q_A = −Q_B = C_d·w·(√(c² + x_v²) − c)·√(P_s/ρ)
    ps, spool = valve.supply_pressure, 0.5e-3
    flow_a, flow_b = valve.port_flows(spool, ps / 2, ps / 2)
    expected = (valve.discharge_coefficient * valve.port_width * (math.hypot(valve.clearance, spool) - valve.clearance)
                * math.sqrt(ps / valve.density))
    assert float(flow_a) == pytest.approx(expected, rel=1e-6)
    assert float(flow_b) == pytest.approx(-expected, rel=1e-6)


def test_seat_is_a_one_sided_spring_damper(valve):
    limit = valve.null_gap
    assert float(valve.seat_force(0.0, 1.0)) == pytest.approx(0.0, abs=1e-4)
    # 1 µm into either seat: K_seat·1e-6 = 5 N, plus R_seat·ẋ_f opposing the motion on both sides
    assert float(valve.seat_force(limit + 1e-6, 0.0)) == pytest.approx(5.0, rel=1e-3)
    assert float(valve.seat_force(-limit - 1e-6, 0.0)) == pytest.approx(-5.0, rel=1e-3)
    assert float(valve.seat_force(-limit - 1e-6, 1e-3)) == pytest.approx(-5.0 + 5.0, abs=1e-2)


def test_steady_spool_opening_approaches_the_feedback_balance(example):
    # the stiffer the armature the more torque it takes, so x_v < K_t·i/(K_f·L_fb); within 2.5 % (digest §3)
    for stiffness in READINGS:
        valve = FlapperNozzleValve.table_1(stiffness)
        point = valve.operating_point(0.03)
        spool = valve.outputs(point.state, point.input)[0]
        assert 0.975 < spool / (valve.ideal_spool_gain * 0.03) < 1.0


# -- the 30 mA step on the nonlinear model ---------------------------------------------------------------
def test_step_settles_to_the_steady_state_with_the_corrected_stiffness(example, valve):
    time, outputs = example.step_response(valve, duration=0.05, samples=501)
    point = valve.operating_point(0.03)
    assert outputs[0, -1] == pytest.approx(valve.outputs(point.state, point.input)[0], rel=1e-3)
    assert np.max(np.abs(outputs[3])) < valve.null_gap  # the flapper never reaches the seat


def test_step_with_the_printed_stiffness_hits_the_seat(example):
    valve = FlapperNozzleValve.table_1(ARMATURE_STIFFNESS_AS_PRINTED)
    _, outputs = example.step_response(valve, duration=0.03, samples=3001)
    assert np.max(np.abs(outputs[3])) > valve.null_gap


# -- parameters ----------------------------------------------------------------------------------------
@pytest.mark.parametrize("name, value", [("inertia", 0.0), ("null_gap", -1e-6), ("armature_stiffness", -1.0),
                                         ("supply_pressure", math.nan), ("seat_damping", -1.0)])
def test_invalid_parameters_raise(valve, name, value):
    with pytest.raises(ParameterError):
        replace(valve, **{name: value})


# -- transmission line (digest §1.5) -----------------------------------------------------------------------
def line(segments):
    """Table 1's line (A_pl 3.1669e-5 m², L_pl 0.5 m, ρ 867 kg/m³, β 1.2e9 Pa) in ``segments`` π segments."""
    return table_1_line(FlapperNozzleValve.table_1(), segments)


@pytest.mark.parametrize("segments", [1, 3])
def test_line_exact_jacobian(segments):
    model = line(segments)
    state = np.concatenate([np.linspace(1e-4, -2e-4, segments), np.linspace(10e6, 12e6, segments + 1)])
    assert_exact_jacobian_matches_finite_differences(model, OperatingPoint(state, np.array([1e-4, -5e-5])))


@pytest.mark.parametrize("segments", [1, 4, 10])
def test_line_modes_match_the_ladder_closed_form(segments):
    # closed-closed π ladder: ω_k = (2n/√(IC))·sin(kπ/(2n)), plus the rigid (zero) mode
    model = line(segments)
    a = model.jacobians(OperatingPoint(np.zeros(2 * segments + 1), np.zeros(2)))[0]
    modes = np.sort(np.linalg.eigvals(a).imag)
    np.testing.assert_allclose(modes[modes > 1.0], model.mode_frequencies(), rtol=1e-9)


def test_line_tends_to_the_distributed_half_wave():
    # c/(2L) = 2 × quarter wave (588.2 Hz) = 1176.5 Hz; 40 segments within 0.03 %
    first = line(40).mode_frequencies()[0] / (2 * math.pi)
    assert first == pytest.approx(2 * line(40).quarter_wave_frequency, rel=3e-4)


@pytest.mark.parametrize("name, value", [("segments", 0), ("segments", 2.0), ("area", 0.0), ("bulk_modulus", -1.0)])
def test_line_invalid_parameters_raise(name, value):
    with pytest.raises(ParameterError):
        replace(line(2), **{name: value})


# -- force servo: valve + lines + cylinder + pendulum, PI force control (digest §1.5–§1.7) -----------------
@pytest.fixture(scope="module")
def servo():
    return FlapperNozzleForceServo(line=line(2))


@pytest.fixture(scope="module")
def holding(example, servo):
    return example.holding_point(servo, 200.0)


def test_holding_point_balances_gravity(servo, holding):
    # rod force 200 N = (m_L·g·l_c/r)·sin φ at rest, φ = (x_p − stroke/2)/r
    force, position, _ = servo.outputs(holding.state, holding.input)
    assert force == pytest.approx(200.0, rel=1e-9)
    angle = math.asin(200.0 / servo.load.gravity_force)
    assert position == pytest.approx(servo.cylinder.stroke / 2 + servo.load.lever * angle, rel=1e-9)
    assert abs(holding.input[0]) < 1e-4  # a few µA hold the load against the null leakage


def test_force_servo_exact_jacobian(servo, holding):
    assert_exact_jacobian_matches_finite_differences(servo, holding)
    moving = holding.state.copy()
    moving[5], moving[-1] = -0.2e-3, 0.05  # spool open, piston moving
    assert_exact_jacobian_matches_finite_differences(servo, OperatingPoint(moving, np.array([0.01])))


def test_friction_is_coulomb_plus_viscous_with_equal_static_and_coulomb_levels(servo):
    # F_s = F_c = 100 N (Table 1): F_fr(v) = 100·sign v + 1000·v away from rest
    assert float(servo.friction(0.1)) == pytest.approx(100.0 + 100.0, rel=1e-9)
    assert float(servo.friction(-0.01)) == pytest.approx(-100.0 - 10.0, rel=1e-9)
    assert float(servo.friction(0.0)) == 0.0


def test_pi_force_loop_is_stable_and_tracks(example, servo, holding):
    plant = example.force_plant(servo, holding)
    gains = example.pi_gains(plant)
    closed = control.feedback(control.ss(control.tf([gains[0], gains[1]], [1, 0])) * plant, 1)
    assert max(np.linalg.eigvals(closed.A).real) < 0
    _, outputs = example.pi_force_response(servo, holding, gains, 300.0, duration=0.2, samples=201)
    assert outputs[0, -1] == pytest.approx(300.0, rel=0.01)


def test_critical_gain_is_where_the_loop_turns_unstable(example, servo, holding):
    plant = example.force_plant(servo, holding)
    gain, frequency = example.critical_gain(plant)
    for factor, stable in ((0.99, True), (1.01, False)):
        poles = np.linalg.eigvals(control.feedback(factor * gain * plant, 1).A)
        assert (max(poles.real) < 0) == stable
    assert frequency > 0


@pytest.mark.parametrize("owner, name, value", [(Pendulum, "mass", 0.0), (Pendulum, "lever", -0.1),
                                                (FlapperNozzleForceServo, "piston_area", 0.0),
                                                (FlapperNozzleForceServo, "coulomb_friction", -1.0)])
def test_force_servo_invalid_parameters_raise(owner, name, value):
    with pytest.raises(ParameterError):
        owner(**{name: value})


# -- flow-inversion force law (digest §1.7 [R]) ---------------------------------------------------------------
@pytest.mark.parametrize("velocity, load_pressure", [(0.5, 5e6), (-0.3, 2e6)])
def test_flow_inversion_opens_the_spool_for_the_displacement_flow(example, valve, velocity, load_pressure):
    """With e_F = Ḟ_ref = 0 the law asks for Q_L = A·ẋ_p; the model's metering then delivers it within 1 %:
    the law leaves out the clearance leak of the closed land, ≈ c/x_v·√(P_A/(P_s − P_A)) = 0.6 % here."""
    law = example.FlowInversionForceLaw(valve=valve, piston_area=1.7671e-4, volume=3.5e-5, force_error_rate=100.0,
                                        integral_gain=0.0)
    current = law.current(0.0, 0.0, 0.0, load_pressure * law.piston_area, velocity)
    ps = valve.supply_pressure
    flow_a, _ = valve.port_flows(valve.ideal_spool_gain * current, (ps + load_pressure) / 2, (ps - load_pressure) / 2)
    assert float(flow_a) == pytest.approx(law.piston_area * velocity, rel=1e-2)


def test_flow_inversion_has_the_pi_proportional_gain_at_the_hold(example):
    test = example.force_test()
    held = test.servo.outputs(test.start.state, test.start.input)[0]
    law = test.inversion
    slope = (law.current(1e-3, 0.0, 0.0, held, 0.0) - law.current(-1e-3, 0.0, 0.0, held, 0.0)) / 2e-3
    assert float(slope) == pytest.approx(test.gains[0], rel=1e-6)
