"""The rotary vane actuator paper (rotary_vane_paper.md): published numbers, the MIL-PRF-5606H viscosity
table, the double-vane servo plant (exact Jacobian against finite differences), and the paper's scaled
three-state model against the exact linearization.

Tolerances sit next to each number; the published values are the paper's (digest §2, §3) and, where
marked "digest §3 [C]", the digest's recomputations.
"""

import math
from dataclasses import replace
from pathlib import Path

import control
import numpy as np
import pytest

from workbench.analysis import evaluate
from workbench.errors import OperatingPointError, ParameterError
from workbench.plants import Fluid, MassLoad, StaticValve, SymmetricCylinder, ThreeWayValve, ValveControlledServo
from workbench.plants.checks import assert_exact_jacobian_matches_finite_differences
from workbench.plants.fluid_properties import (
    MIL_PRF_5606H_LIMIT,
    MIL_PRF_5606H_PRODUCT_A,
    MIL_PRF_5606H_PRODUCT_B,
    ViscosityTable,
    fluid_at,
)
from workbench.plants.rotary_vane import (
    DoubleVaneActuator,
    ScaledVaneModel,
    load_pressure_linearization,
    null_point,
    vane_displacement,
)

EXAMPLE = Path(__file__).parents[2] / "designs" / "examples" / "rotary_vane.py"
TABLES = (MIL_PRF_5606H_LIMIT, MIL_PRF_5606H_PRODUCT_A, MIL_PRF_5606H_PRODUCT_B)
DEGREE = math.pi / 180

#: rows where the paper's arithmetic departs from its model; each has a second, reproducing reading
NOT_OK = {
    "§2 fluid volume V_r·θ at the 12° working angle",
    "§3 P_2: outlet pressure of the servo model (eq. 13)",
    "§3 valve flow at P_L = 70 bar, 8 L/min rated at 70 bar (Moog rule)",
    "§2 torque V_r·P at P_1 = 140 bar (SI, kgf·m = 9.80665 N·m)",
}


@pytest.fixture(scope="module")
def channel(example):
    return example.channel()


def _static(servo):
    return replace(servo, valve=replace(servo.valve, dynamics=StaticValve()))


# -- published numbers ------------------------------------------------------------------------------
def test_at_least_eight_published_numbers_are_reproduced(rows):
    reproduced = [q for q, row in rows.items()
                  if row["ok"] and row["unit"] != "claim (1 = holds)" and "digest" not in q]
    assert len(reproduced) >= 8, reproduced


def test_exactly_the_expected_rows_do_not_reproduce(failing):
    """Their notes are checked for every example by tests/test_examples.py."""
    assert failing == NOT_OK


@pytest.mark.parametrize("quantity, published, rel", [
    ("§2 fluid volume V_r·θ at 10°", 0.0257, 2e-3),                               # printed to 3 digits
    ("§2 ineffective stroke S_L = S/2 − 12°", 43.0, 1e-12),
    ("§1.8 torque of a double vane over a single vane", 2.0, 1e-12),
    ("§3 P_1 = (P_s + P_L)/2: inlet pressure holding P_L = 70 bar", 140.0, 1e-6),   # Newton on the nonlinear servo
    ("§3 P_2 read as P_1 − P_L − P_R", 66.5, 1e-6),
    ("§3 valve flow read as 8 L/min rated at 136.5 bar, valve at 70 bar", 5.7289, 1e-4),
    ("§2 torque V_r·P with P_1 = 140 read as kgf/cm²", 3.381, 1e-3),                # 3.3816, printed 3.381
    ("digest §3 [C] T_max = V_r·P_s", 50.7, 1e-3),
    ("digest §3 [C] k_h = E·V_r·(1/θ_1 + 1/θ_2), θ = 110°/86° (S/2 reading)", 3957.0, 1e-3),
    ("digest §3 [C] K_1, θ = 110°/86° (S/2 reading)", 78.0, 1e-3),
    ("digest §3 [C] k_h, θ = 165°/141° (as printed)", 2512.0, 1e-3),
    ("digest §3 [C] K_1, θ = 165°/141° (as printed)", 49.5, 1e-3),
])
def test_published_number(rows, quantity, published, rel):
    assert rows[quantity]["published"] == published
    assert rows[quantity]["computed"] == pytest.approx(published, rel=rel)


@pytest.mark.parametrize("quantity, computed, rel", [
    ("§2 fluid volume V_r·θ at the 12° working angle", 0.03087, 1e-3),         # digest §3: 0.0309 in³
    ("§3 P_2: outlet pressure of the servo model (eq. 13)", 70.0, 1e-6),
    ("§3 valve flow at P_L = 70 bar, 8 L/min rated at 70 bar (Moog rule)", 11.17, 1e-3),  # digest §3
    ("§2 torque V_r·P at P_1 = 140 bar (SI, kgf·m = 9.80665 N·m)", 3.448, 1e-3),          # digest §3: +2.0 %
])
def test_the_other_reading_gives_the_digests_value(rows, quantity, computed, rel):
    assert rows[quantity]["computed"] == pytest.approx(computed, rel=rel)


def test_paper_claims_hold(rows):
    claims = {q: row["computed"] for q, row in rows.items() if row["unit"] == "claim (1 = holds)"}
    assert len(claims) == 2 and all(value == 1.0 for value in claims.values())


# -- MIL-PRF-5606H viscosity ------------------------------------------------------------------------
@pytest.mark.parametrize("table", TABLES, ids=lambda t: t.name)
def test_viscosity_passes_through_the_table_points(table):
    for temperature, viscosity in zip(table.temperatures, table.kinematic_viscosities):
        assert table.kinematic_viscosity(temperature) == pytest.approx(viscosity, rel=1e-12)


@pytest.mark.parametrize("table", TABLES, ids=lambda t: t.name)
def test_viscosity_is_monotone_over_the_service_range(table):
    temperatures = np.linspace(*table.service_range, 400)
    viscosities = np.array([table.kinematic_viscosity(t) for t in temperatures])
    assert np.all(np.diff(viscosities) < 0)


def test_printed_table_values():
    """Digest §2 table, mm²/s at −54, −40, 40, 100 °C."""
    expected = {MIL_PRF_5606H_LIMIT: (2500, 600, 13.2, 4.90), MIL_PRF_5606H_PRODUCT_A: (1450, 384, 15.68, 6.13),
                MIL_PRF_5606H_PRODUCT_B: (2300, 491, 14.1, 5.30)}
    for table, values in expected.items():
        assert table.temperatures == (-54.0, -40.0, 40.0, 100.0)
        np.testing.assert_allclose(np.array(table.kinematic_viscosities) * 1e6, values, rtol=1e-12)


def _walther(temperature, table):
    return (math.log10(math.log10(table.kinematic_viscosity(temperature) * 1e6 + 0.7)),
            math.log10(temperature + 273.15))


@pytest.mark.parametrize("temperature, low, high", [(0.0, -40.0, 40.0), (70.0, 40.0, 100.0), (135.0, 40.0, 100.0)])
def test_interpolation_is_a_straight_line_on_the_astm_d341_chart(temperature, low, high):
    """Inside an interval and beyond 100 °C (the 40–100 °C line extended) the point is collinear."""
    (w, x), (w0, x0), (w1, x1) = (_walther(t, MIL_PRF_5606H_LIMIT) for t in (temperature, low, high))
    assert w == pytest.approx(w0 + (w1 - w0) * (x - x0) / (x1 - x0), rel=1e-12)


def test_viscosity_between_and_beyond_the_table():
    """ASTM D341 lines: 52.4 mm²/s at 0 °C (log-linear would give 89) and 3.30 mm²/s at 135 °C."""
    assert MIL_PRF_5606H_LIMIT.kinematic_viscosity(0.0) * 1e6 == pytest.approx(52.38, abs=0.01)
    assert MIL_PRF_5606H_LIMIT.kinematic_viscosity(135.0) * 1e6 == pytest.approx(3.30, abs=0.01)


@pytest.mark.parametrize("temperature", [-54.01, 135.01, math.nan, -300.0])
def test_temperature_outside_the_service_range_is_rejected(temperature):
    with pytest.raises(ParameterError, match="temperature"):
        MIL_PRF_5606H_LIMIT.kinematic_viscosity(temperature)


@pytest.mark.parametrize("temperatures, viscosities, service", [
    ((40.0, 20.0), (13e-6, 30e-6), (40.0, 50.0)),            # temperatures not increasing
    ((20.0, 40.0), (13e-6, 30e-6), (20.0, 50.0)),            # viscosity rising with temperature
    ((20.0, 40.0), (3e-6, 1e-6), (20.0, 50.0)),              # below the D341 range (2 mm²/s)
    ((20.0, 40.0), (30e-6, 13e-6), (0.0, 50.0)),             # service range below the table
    ((20.0, 40.0), (30e-6, 13e-6), (20.0, 30.0)),            # service range ends inside the table
    ((20.0,), (30e-6,), (20.0, 30.0)),                       # one point
])
def test_bad_tables_are_rejected(temperatures, viscosities, service):
    with pytest.raises(ParameterError):
        ViscosityTable("bad", temperatures, viscosities, service)


def test_fluid_at_a_temperature():
    fluid = fluid_at(100.0, bulk_modulus=1.38e9, density=850.0, table=MIL_PRF_5606H_PRODUCT_B)
    assert fluid.dynamic_viscosity == pytest.approx(850.0 * 5.30e-6, rel=1e-12)
    assert (fluid.bulk_modulus, fluid.density) == (1.38e9, 850.0)
    assert fluid_at(40.0, bulk_modulus=1e9).density == 870.0                     # Fluid's default
    with pytest.raises(ParameterError, match="density"):
        fluid_at(40.0, bulk_modulus=1e9, density=-1.0)


# -- the double-vane actuator and channel ------------------------------------------------------------------
def test_chamber_angles_in_both_readings(channel):
    """Digest §3: θ = 110°/86° (S/2 reading), 165°/141° (as printed) at θ_a = 12°."""
    actuator = channel.actuator
    assert np.degrees(actuator.chamber_angles(12 * DEGREE)) == pytest.approx([110.0, 86.0], rel=1e-12)
    printed = replace(actuator, printed_volumes=True)
    assert np.degrees(printed.chamber_angles(12 * DEGREE)) == pytest.approx([165.0, 141.0], rel=1e-12)
    assert actuator.chamber_volumes(0.1)[0] == pytest.approx(actuator.displacement * actuator.chamber_angles(0.1)[0])
    assert actuator.position_range == pytest.approx((-55 * DEGREE, 55 * DEGREE))


@pytest.mark.parametrize("fields", [
    dict(displacement=2e-6, effective_stroke=151 * DEGREE),    # beyond the 150° of a double vane
    dict(displacement=0.0, effective_stroke=1.0),
    dict(displacement=2e-6, effective_stroke=1.0, ineffective_stroke_a=-0.1),
    dict(displacement=2e-6, effective_stroke=1.0, internal_leakage=-1e-14),
])
def test_bad_actuators_are_rejected(fields):
    with pytest.raises(ParameterError):
        DoubleVaneActuator(**fields)


def test_working_angle_must_lie_inside_the_stroke():
    with pytest.raises(ParameterError, match="working_angle"):
        DoubleVaneActuator.from_working_angle(displacement=2e-6, effective_stroke=1.0, working_angle=0.6)


def test_shaft_angle_beyond_the_stroke_is_no_operating_point(channel):
    with pytest.raises(OperatingPointError):
        null_point(channel.servo(40.0), 56 * DEGREE)


@pytest.mark.parametrize("arguments", [(0.02, 0.06, 0.04), (0.06, 0.02, 0.0), (0.06, 0.02, 0.04, 0)])
def test_bad_vane_geometry_is_rejected(arguments):
    with pytest.raises(ParameterError):
        vane_displacement(*arguments)


def test_vane_displacement_is_the_torque_per_pressure():
    """T = ΔP·N·L·(D − d)/2·(D + d)/4 (vane area times mean radius)."""
    assert vane_displacement(0.06, 0.02, 0.04, 2) == pytest.approx(2 * 0.04 * 0.02 * 0.02, rel=1e-12)


@pytest.mark.parametrize("temperature", [-54.0, 0.0, 135.0])
def test_laminar_leakage_scales_with_the_inverse_viscosity(channel, temperature):
    servo = channel.servo(temperature)
    mu = servo.fluid.dynamic_viscosity
    reference = channel.servo(channel.reference_temperature)
    assert servo.actuator.internal_leakage * mu == pytest.approx(
        reference.actuator.internal_leakage * reference.fluid.dynamic_viscosity, rel=1e-12)


def test_channel_validates_its_parts(channel):
    with pytest.raises(ParameterError, match="reference_temperature|temperature"):
        replace(channel, reference_temperature=150.0)
    with pytest.raises(ParameterError, match="pot_gain"):
        replace(channel, pot_gain=0.0)
    with pytest.raises(TypeError):
        replace(channel, actuator=SymmetricCylinder(piston_area=1e-3, stroke=0.1))
    with pytest.raises(ParameterError, match="temperature"):
        channel.servo(140.0)


# -- the nonlinear plant: equilibria and the exact Jacobian ----------------------------------------------
@pytest.mark.parametrize("angle", [0.0, 12 * DEGREE, -30 * DEGREE])
def test_null_point_is_an_equilibrium(channel, angle):
    servo = channel.servo(40.0)
    point = null_point(servo, angle)
    assert np.all(servo.derivatives(point.state, point.input) == 0.0)


def test_loaded_steady_state_has_the_matched_pressures(channel):
    """P_1,2 = (P_s ± P_L)/2 (eqs. 12–13) whatever the leakage, since both edges pass the same flow."""
    for temperature in (0.0, 135.0):
        servo = channel.servo(temperature)
        point = servo.operating_point(position=0.05, load_force=servo.actuator.displacement * 7e6)
        assert point.value(servo, "pressure_a") == pytest.approx(14e6, rel=1e-9)
        assert point.value(servo, "pressure_b") == pytest.approx(7e6, rel=1e-9)


def _points(servo):
    return {"null": null_point(servo, 12 * DEGREE),
            "moving": servo.operating_point(position=0.1, load_force=10.0, velocity=1.0)}


@pytest.mark.parametrize("temperature", [-54.0, 135.0])
@pytest.mark.parametrize("where", ["null", "moving"])
def test_exact_jacobian_matches_central_differences(channel, temperature, where):
    plant = channel.servo(temperature)
    assert_exact_jacobian_matches_finite_differences(plant, _points(plant)[where], rtol=1e-6)


# -- the paper's three-state model against the exact linearization -----------------------------------------
@pytest.mark.parametrize("temperature", [-54.0, 135.0])
@pytest.mark.parametrize("angle", [0.0, 12 * DEGREE])
def test_scaled_model_equals_the_exact_linearization(channel, temperature, angle):
    """A and B of §1.6 from the Jacobian in (θ_a, θ̇_a, P_L/P_s) and i/i_N; valve smoothing error ~2e-7."""
    servo = _static(channel.servo(temperature))
    exact = load_pressure_linearization(servo, null_point(servo, angle))
    model = ScaledVaneModel.of(servo, angle)
    scaling = np.diag([1.0, 1.0, 1.0 / servo.supply_pressure])
    a = scaling @ exact.A @ np.linalg.inv(scaling)
    b = scaling @ exact.B @ np.diag([servo.valve.rated_current, 1.0])
    closed = model.statespace()
    np.testing.assert_allclose(a, closed.A, rtol=1e-6, atol=1e-12)
    np.testing.assert_allclose(b, closed.B, rtol=1e-6, atol=1e-12)


@pytest.mark.parametrize("temperature", [-54.0, 135.0])
def test_si_plant_matches_the_reduced_linearization(channel, temperature):
    servo = _static(channel.servo(temperature))
    point = null_point(servo, 12 * DEGREE)
    exact, model = load_pressure_linearization(servo, point), ScaledVaneModel.of(servo, 12 * DEGREE).plant()
    omega = np.logspace(0, 4, 50)
    for output in ("position", "load_pressure"):
        for input in ("current", "load_force"):
            i, o = list(exact.input_labels).index(input), list(exact.output_labels).index(output)
            j, p = list(model.input_labels).index(input), list(model.output_labels).index(output)
            derived = evaluate(control.ss(exact.A, exact.B[:, [i]], exact.C[[o], :], 0.0), omega)
            closed = evaluate(control.ss(model.A, model.B[:, [j]], model.C[[p], :], 0.0), omega)
            np.testing.assert_allclose(derived, closed, rtol=1e-6)


def test_transfer_function_is_the_state_space_model(channel):
    model = ScaledVaneModel.of(channel.servo(40.0), 5 * DEGREE)
    omega = np.logspace(0, 4, 40)
    states = model.statespace()
    by_current = evaluate(control.ss(states.A, states.B[:, [0]], states.C[[0], :], 0.0), omega)
    np.testing.assert_allclose(by_current, model.transfer_function()(1j * omega), rtol=1e-9)


@pytest.mark.parametrize("temperature", [-54.0, 40.0, 135.0])
def test_resonance_matches_the_servos_characteristics(channel, temperature):
    """ω_h, δ_h of the closed form equal ValveControlledServo.characteristics (exact linearization)."""
    servo = _static(channel.servo(temperature))
    point = null_point(servo, 12 * DEGREE)
    model, characteristics = ScaledVaneModel.of(servo, 12 * DEGREE), servo.characteristics(point)
    assert characteristics.omega_h == pytest.approx(model.omega_h, rel=1e-6)
    assert characteristics.delta_h == pytest.approx(model.delta_h, rel=1e-6)
    assert characteristics.K_h == pytest.approx(model.hydraulic_stiffness, rel=1e-12)


def test_coefficient_identities(channel):
    """K_2 = K_1·Q_n·f_v/V_r with Q_n = c_v·i_N·√P_s (8), K_3 = (K_2/f_v)·LP_v with LP_v = R_v·P_s/Q_n (15)."""
    servo = channel.servo(100.0)
    model = ScaledVaneModel.of(servo)
    flow_scale = servo.valve.edge_coefficient * math.sqrt(servo.supply_pressure)
    assert model.K_2 == pytest.approx(model.K_1 * flow_scale / math.sqrt(2) / servo.actuator.displacement, rel=1e-12)
    assert model.leakage_ratio == pytest.approx(
        servo.actuator.internal_leakage * servo.supply_pressure / flow_scale, rel=1e-12)
    assert model.K_3 == pytest.approx(model.K_2 / model.valve_factor * model.leakage_ratio, rel=1e-12)


def test_leakage_damping_grows_with_temperature(channel):
    damping = [ScaledVaneModel.of(channel.servo(t)).delta_h for t in (-54.0, -40.0, 0.0, 40.0, 100.0, 135.0)]
    assert np.all(np.diff(damping) > 0)


@pytest.mark.parametrize("change", [
    lambda s: replace(s, valve=replace(s.valve, centre_leakage=1e-13)),
    lambda s: replace(s, actuator=replace(s.actuator, external_leakage=1e-15)),
    lambda s: replace(s, load=MassLoad(mass=0.02, coulomb_friction=1.0)),
])
def test_scaled_model_refuses_what_the_paper_leaves_out(channel, change):
    with pytest.raises(ParameterError):
        ScaledVaneModel.of(change(channel.servo(40.0)))


def test_reduction_refuses_a_point_where_the_mean_pressure_couples(channel):
    servo = channel.servo(40.0)
    with pytest.raises(ValueError, match="mean chamber pressure"):
        load_pressure_linearization(servo, servo.operating_point(position=0.1, load_force=10.0, velocity=1.0))


def test_reduction_needs_a_four_way_valve():
    servo = ValveControlledServo(valve=ThreeWayValve(rated_flow=1e-4, rated_current=0.01),
                                 actuator=DoubleVaneActuator(displacement=2e-6, effective_stroke=1.0),
                                 load=MassLoad(mass=0.02), fluid=Fluid(bulk_modulus=1e9), supply_pressure=2e7)
    with pytest.raises(TypeError, match="four-way"):
        null_point(servo)


# -- the PID loop from −54 °C to +135 °C ------------------------------------------------------------------------
@pytest.fixture(scope="module")
def sweep(example):
    return example.temperature_sweep()


def test_tuned_pid_keeps_its_margins_over_the_service_range(sweep):
    for case in sweep:
        assert case.stable, case.temperature
        assert case.gain_margin_db >= 6.0 - 1e-3, case.temperature
        assert case.phase_margin_deg >= 45.0 - 1e-3, case.temperature


def test_cold_oil_is_the_worst_case_for_the_gain_margin(sweep):
    margins = [case.gain_margin_db for case in sweep]
    assert np.all(np.diff(margins) > 0)
    assert margins[-1] - margins[0] > 20.0  # dB: the leakage damping grows 750-fold from −54 to 135 °C


def test_step_settles_inside_the_run_and_hot_oil_softens_the_loop(sweep, example):
    """Inside the ±2 % band before the end (the PI's slow zero is still closing the last 1 %)."""
    size = example.COMMAND_PEAK_TO_PEAK / 2 / example.POT_GAIN
    for case in sweep:
        assert case.step.settling_time < example.STEP_DURATION, case.temperature
        assert abs(case.step.steady_state_error) < 0.02 * size, case.temperature
        assert 0.2 < case.step.overshoot < 0.5, case.temperature  # φ_m = 45°: about 35 %
    stiffness = [case.proportional_stiffness for case in sweep]
    assert np.all(np.diff(stiffness) < 0)
