"""PumpControlledDrive (Rydberg §5.3–5.5) and the ch. 5 example: exact Jacobians, the book's closed forms
against the exact linearization, the εm scheduling claim of §5.4 (rydberg_ch4-5.md §2.1–2.6)."""

import math
from dataclasses import replace
from pathlib import Path

import casadi as ca
import numpy as np
import pytest

from workbench.errors import OperatingPointError, ParameterError
from workbench.plants import AsymmetricCylinder, Fluid, MassLoad, RotaryActuator, SymmetricCylinder
from workbench.plants.checks import assert_exact_jacobian_matches_finite_differences
from workbench.plants.pump_drives import PumpControlledDrive

EXAMPLE = Path(__file__).parents[2] / "designs" / "examples" / "rydberg_ch5.py"
FLUID = Fluid(bulk_modulus=1e9)
PUMP = dict(pump_displacement=1e-5, pump_speed=157.08, controller_gain=100.0, controller_bandwidth=20.0,
            pump_leakage=2.5e-12)
D, J, B, V0 = 1e-5, 0.02, 0.1, 1e-3


def motor(setting=1.0, **options):
    return PumpControlledDrive(
        actuator=RotaryActuator(displacement=D, chamber_volume=V0, internal_leakage=2.5e-12, external_leakage=1e-13),
        load=MassLoad(mass=J, viscous_damping=B, **options.pop("friction", {})), fluid=FLUID,
        motor_setting=setting, **PUMP, **options)


def cylinder():
    return PumpControlledDrive(
        actuator=SymmetricCylinder(piston_area=2e-3, stroke=0.5, line_volume=5e-4, internal_leakage=2.5e-12),
        load=MassLoad(mass=500.0, viscous_damping=2e3), fluid=FLUID, **PUMP)


# -- conformance: exact Jacobian against central differences ---------------------------------------------

VARIANTS = {
    "motor, loaded, at rest": (motor, dict(position=0.0, load_force=50.0)),
    "motor, load reversed, moving backwards": (motor, dict(position=2.0, load_force=-80.0, velocity=-30.0)),
    "motor, no load (shuttle mid-way)": (motor, dict(position=0.0)),
    "variable motor, Coulomb friction": (
        lambda: motor(0.4, friction=dict(coulomb_friction=2.0)), dict(position=1.0, load_force=20.0, velocity=50.0)),
    "cylinder off-centre, moving": (cylinder, dict(position=0.1, load_force=-1e4, velocity=0.02)),
}


@pytest.mark.parametrize("name", VARIANTS)
def test_exact_jacobian_matches_finite_differences(name):
    build, point = VARIANTS[name]
    drive = build()
    assert_exact_jacobian_matches_finite_differences(drive, drive.operating_point(**point), rtol=1e-6)


def test_operating_point_is_steady_and_holds_the_low_line_at_replenishing_pressure():
    """§5.3 assumption: one line at pr (within the boost-path drop q/Gr), the other carries pL."""
    drive = motor()
    for load, velocity in ((50.0, 0.0), (-50.0, 20.0)):
        point = drive.operating_point(0.0, load_force=load, velocity=velocity)
        assert np.max(np.abs(drive.derivatives(point.state, point.input)[1:] / drive.state_scale[1:])) < 1e-6   # the Newton criterion of Plant.steady_state
        _, _, p_a, p_b, _ = point.state
        low, high = sorted((p_a, p_b))
        assert low == pytest.approx(drive.replenishing_pressure, rel=1e-3)
        assert (p_a - p_b) * D == pytest.approx(load + B * velocity, rel=1e-9)   # torque balance (5-11)


def test_the_drive_is_symmetric_under_load_reversal():
    """Both directions: the lines swap roles (§5.3), ωh and δh are unchanged."""
    drive = motor()
    forward = drive.resonance(drive.operating_point(0.0, load_force=50.0))
    backward = drive.resonance(drive.operating_point(0.0, load_force=-50.0))
    assert backward == pytest.approx(forward, rel=1e-9)


def test_a_load_reversal_swaps_the_lines_smoothly_in_simulation():
    """Load torque +50 → −50 N·m at constant current: the lines swap roles (§5.3) and the drive settles
    at the reversed steady state (CVODES, scaled states)."""
    drive = motor()
    start = drive.operating_point(0.0, load_force=50.0)
    current = start.input[0]
    target = drive.steady_state({"position": 0.0, "current": current, "load_force": -50.0},
                                {"velocity": 0.0, "pressure_a": 2e6, "pressure_b": 7e6,
                                 "displacement_setting": start.state[4]}, residuals=drive.state_names[1:])
    scale = drive.state_scale
    x = ca.SX.sym("x", 5)
    ode = drive.function(x * scale, ca.DM([current, -50.0]))[0] / scale
    flow = ca.integrator("reversal", "cvodes", {"x": x, "ode": ode}, 0.0, 3.0, {"abstol": 1e-10, "reltol": 1e-8})
    final = np.asarray(flow(x0=start.state / scale)["xf"]).ravel() * scale
    np.testing.assert_allclose(final[1:] / scale[1:], target.state[1:] / scale[1:], atol=1e-6)
    assert final[2] == pytest.approx(drive.replenishing_pressure, rel=1e-3)        # A is now the low line
    assert D * (final[3] - final[2]) == pytest.approx(50.0 - B * final[1], rel=1e-6)  # B carries the load


# -- closed forms of §5.3–5.5 against the linearization ----------------------------------------------------

@pytest.mark.parametrize("setting", [1.0, 0.5, 0.25])
def test_corrected_resonance_and_damping_match_the_closed_forms(setting):
    """ωh′ = ωh·√(1 + B·Ct/D²), δh′ = δh/√(1 + B·Ct/D²), ωh, δh of §5.3/5.4; rtol 1e-3 (replenishing path)."""
    drive = motor(setting)
    omega, delta = drive.resonance(drive.operating_point(0.0, load_force=50.0))
    d, c = setting * D, drive.total_leakage
    correction = math.sqrt(1 + B * c / d**2)
    omega_h = math.sqrt(FLUID.bulk_modulus * d**2 / (J * V0))
    delta_h = c / (2 * d) * math.sqrt(FLUID.bulk_modulus * J / V0) + B / (2 * d) * math.sqrt(V0 / (FLUID.bulk_modulus * J))
    assert omega == pytest.approx(omega_h * correction, rel=1e-3)
    assert delta == pytest.approx(delta_h / correction, rel=1e-3)
    assert 2 * delta * omega == pytest.approx(c * FLUID.bulk_modulus / V0 + B / J, rel=1e-3)


def test_cylinder_resonance_uses_the_position_dependent_volume():
    """§5.5: ωh′ = √(βe·(Ap² + Bp·Ct)/(Mt·V0)), V0 = line + chamber volume of the loaded side; rtol 1e-5."""
    drive = cylinder()
    for position, load in ((0.1, 1e4), (0.1, -1e4)):
        omega, _ = drive.resonance(drive.operating_point(position, load_force=load))
        volume = drive.actuator.chamber_volumes(position)[0 if load > 0 else 1]
        spring = FLUID.bulk_modulus * (4e-6 + 2e3 * drive.total_leakage) / volume
        assert omega == pytest.approx(math.sqrt(spring / 500.0), rel=1e-5)


def velocity_per_ampere(drive, point):
    """ΔΩ/Δi between two steady states of the nonlinear model 1e-4 A apart (position free)."""
    moved = drive.steady_state({"position": 0.0, "current": point.input[0] + 1e-4, "load_force": point.input[1]},
                               {"velocity": 1.0, "pressure_a": point.state[2], "pressure_b": point.state[3],
                                "displacement_setting": point.state[4]}, residuals=drive.state_names[1:])
    return (moved.state[1] - point.state[1]) / 1e-4


def test_velocity_gain_is_the_book_kv_with_the_friction_correction():
    """(5-13)/(5-14): θ̇/i at s = 0 is Kps·Dp·ωp/(εm·Dm·(1 + B·Ct/(εm·Dm)²)); rtol 1e-6."""
    for setting in (1.0, 0.5):
        drive = motor(setting)
        d = setting * D
        expected = drive.pump_flow_gain / (d * (1 + B * drive.total_leakage / d**2))
        assert velocity_per_ampere(drive, drive.operating_point(0.0, load_force=50.0)) == pytest.approx(
            expected, rel=1e-6)


# -- §5.4: scheduling Ksa by εm keeps Am (4-25) constant -----------------------------------------------------

def test_scheduling_ksa_by_the_motor_setting_keeps_the_gain_margin_constant():
    """2δhωh is independent of εm and Kv ∝ 1/εm, so Am = 2δhωh/(Ksa·…/εm) is constant with Ksa ∝ εm.

    Tolerance 2·B·Ct/(εm·Dm)² at the smallest εm (the term the book neglects).
    """
    margins = []
    for setting in (1.0, 0.7, 0.4):
        drive = motor(setting)
        point = drive.operating_point(0.0, load_force=50.0)
        omega, delta = drive.resonance(point)
        margins.append(2 * delta * omega / (setting * velocity_per_ampere(drive, point)))   # Ksa ∝ εm
    tolerance = 2 * B * motor().total_leakage / (0.4 * D) ** 2
    assert np.array(margins) / margins[0] == pytest.approx(1.0, rel=tolerance)


def test_example_rows_hold_and_the_slow_controller_caveat_is_flagged(rows, failing):
    """Every row of designs/examples/rydberg_ch5.py is ok except the exact-margin row with the slow ωps."""
    assert failing == {"5.4: exact Am ratio with Ksa·εm scheduling, ωps = 20 rad/s"}
    assert all("closed form" in row["note"] for row in rows.values())


# -- validation --------------------------------------------------------------------------------------------

@pytest.mark.parametrize("options", [dict(motor_setting=0.0), dict(motor_setting=1.5), dict(pump_speed=-1.0),
                                     dict(relief_pressure=1e6), dict(switch_width=0.0), dict(shuttle_opening=-1.0)])
def test_invalid_parameters_raise(options):
    with pytest.raises(ParameterError):
        replace(motor(), **options)


def test_a_cylinder_has_no_variable_setting_and_must_be_symmetric():
    with pytest.raises(ParameterError):
        replace(cylinder(), motor_setting=0.5)
    with pytest.raises(TypeError):
        replace(cylinder(), actuator=AsymmetricCylinder(piston_area=2e-3, area_ratio=0.5, stroke=0.5))


def test_a_load_beyond_the_relief_setting_is_rejected():
    drive = motor()
    with pytest.raises(OperatingPointError):
        drive.operating_point(0.0, load_force=(drive.relief_pressure - drive.replenishing_pressure) * D * 1.01)
