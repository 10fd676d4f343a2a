"""Conformance of every servo plant: symbolic and numeric faces agree, the exact Jacobian equals
finite differences, small steps of the nonlinear model follow the linear model, and the linear
model equals the textbook closed form (Rydberg §4.2, §7.1, example 4.1.1)."""

import math
from dataclasses import replace
from pathlib import Path

import casadi as ca
import control
import numpy as np
import pytest
from scipy.linalg import expm

from workbench.analysis import evaluate
from workbench.plants import (
    AsymmetricCylinder,
    FirstOrderValve,
    Fluid,
    FourWayValve,
    MassLoad,
    RotaryActuator,
    SecondOrderValve,
    StaticValve,
    SymmetricCylinder,
    ThreeWayValve,
    ValveControlledServo,
)
from workbench.plants.checks import assert_exact_jacobian_matches_finite_differences
from workbench.reproduction import load_example

FLUID = Fluid(bulk_modulus=1.2e9)


def symmetric_first_order():
    return ValveControlledServo(
        valve=FourWayValve(rated_flow=0.0015, rated_current=0.05, centre_leakage=1.2e-11,
                           dynamics=FirstOrderValve(bandwidth=200.0)),
        actuator=SymmetricCylinder(piston_area=0.002, stroke=1.0, line_volume=2e-4, internal_leakage=1e-13),
        load=MassLoad(mass=900.0, viscous_damping=2000.0), fluid=FLUID, supply_pressure=21e6,
        transducer_gain=10.0), dict(position=0.3, load_force=1.0e4)


def asymmetric_second_order_friction_moving():
    return ValveControlledServo(
        valve=FourWayValve(rated_flow=0.002, rated_current=0.04, centre_leakage=5e-12,
                           dynamics=SecondOrderValve(natural_frequency=600.0, damping=0.6)),
        actuator=AsymmetricCylinder(piston_area=0.003, area_ratio=0.6, stroke=0.8, line_volume_a=3e-4,
                                    line_volume_b=2e-4, internal_leakage=2e-13, external_leakage=1e-14),
        load=MassLoad(mass=400.0, viscous_damping=1500.0, coulomb_friction=300.0, stribeck_friction=150.0),
        fluid=FLUID, supply_pressure=20e6), dict(position=0.5, load_force=-5.0e3, velocity=0.05)


def open_centre_motor():
    return ValveControlledServo(
        valve=FourWayValve(rated_flow=8e-4, rated_current=0.02, underlap_ratio=0.03),
        actuator=RotaryActuator(displacement=5e-6, chamber_volume=3e-4, internal_leakage=1e-13),
        load=MassLoad(mass=0.5, viscous_damping=0.05), fluid=FLUID, supply_pressure=15e6,
        transducer_gain=2.0), dict(position=0.2, load_force=20.0)


def three_way_differential():
    return ValveControlledServo(
        valve=ThreeWayValve(rated_flow=5e-4, rated_current=0.03, centre_leakage=4e-12),
        actuator=AsymmetricCylinder(piston_area=1e-3, area_ratio=0.5, stroke=0.2, line_volume_a=5e-5,
                                    line_volume_b=5e-5),
        load=MassLoad(mass=50.0, viscous_damping=500.0), fluid=FLUID, supply_pressure=14e6,
        transducer_gain=50.0), dict(position=0.1, load_force=500.0)


def voltage_input():
    servo, point = symmetric_first_order()
    return replace(servo, amplifier_gain=0.05), point


CASES = {f.__name__: f for f in (symmetric_first_order, asymmetric_second_order_friction_moving,
                                 open_centre_motor, three_way_differential, voltage_input)}


@pytest.fixture(params=list(CASES))
def case(request):
    servo, where = CASES[request.param]()
    return servo, servo.operating_point(**where)


def test_operating_point_is_steady(case):
    servo, point = case
    derivatives = servo.derivatives(point.state, point.input) / servo.state_scale
    assert np.max(np.abs(derivatives[1:])) < 1e-8  # scaled residual, 1/s


def test_symbolic_and_numeric_faces_agree(case):
    servo, point = case
    direct = np.array([float(v) for v in servo.ode(list(point.state), list(point.input))])
    np.testing.assert_allclose(direct, servo.derivatives(point.state, point.input), rtol=1e-12, atol=1e-9)


def test_exact_jacobian_matches_central_differences(case):
    servo, point = case
    assert_exact_jacobian_matches_finite_differences(servo, point, rtol=1e-6)


def test_small_step_of_nonlinear_model_follows_linear_model(case):
    """A 0.1 % current step: nonlinear deviation from the unperturbed run vs the linear response, within 1 %.

    The error is second order in the step (measured: 0.2-0.6 % at 0.1 %, 1-2 % at 0.5 % of rated current).
    """
    servo, point = case
    step = np.zeros(len(point.input))
    step[0] = 0.001 * servo.input_scale[0]
    times = np.linspace(0.0, 0.05, 101)
    nominal = _simulate(servo, point.state, point.input, times)
    stepped = _simulate(servo, point.state, point.input + step, times)
    linear = servo.linearize(point)
    a, b, c = linear.A, linear.B, linear.C
    augmented = np.zeros((a.shape[0] + 1, a.shape[0] + 1))
    augmented[:-1, :-1], augmented[:-1, -1] = a, b @ step
    expected = np.array([c @ expm(augmented * t)[:-1, -1] for t in times])
    measured = stepped - nominal
    for k, name in enumerate(servo.output_names):
        size = np.abs(expected[:, k]).max()
        if size > 0:
            assert np.abs(measured[:, k] - expected[:, k]).max() <= 0.01 * size, name


def _simulate(servo, state, input, times):
    x, u = ca.MX.sym("x", len(state)), ca.MX.sym("u", len(input))
    integrator = ca.integrator("f", "cvodes", {"x": x, "p": u, "ode": servo.function(x, u)[0]}, 0.0, times[1:],
                               {"abstol": 1e-12, "reltol": 1e-12})
    states = np.hstack([np.reshape(state, (-1, 1)), np.asarray(integrator(x0=state, p=input)["xf"])])
    return np.array([servo.outputs(states[:, k], input) for k in range(times.size)])


# -- textbook closed forms ------------------------------------------------------------------------

def test_symmetric_cylinder_matches_merritt_transfer_functions(section_7_1_servo):
    """Rydberg §4.2 (rydberg_ch4-5.md §1.3): Xp = [Kqi/Ap·I − Kce/Ap²(1 + Vt s/(4βe Kce))·F_L] / (s·(...))."""
    servo = replace(section_7_1_servo, load=MassLoad(mass=1500.0, viscous_damping=3000.0))
    point = servo.operating_point(position=0.2)
    linear = servo.linearize(point)
    ap, kqi, kce, vt, beta, mass, damping = 2.5e-3, 0.02, 1.0e-11, 1.0e-3, 1.0e9, 1500.0, 3000.0
    s = control.tf("s")
    denominator = vt * mass / (4 * beta * ap**2) * s**3 + (kce * mass / ap**2 + damping * vt / (4 * beta * ap**2)) * s**2 \
        + (1 + damping * kce / ap**2) * s
    by_current = (kqi / ap) / denominator
    by_force = -(kce / ap**2) * (1 + vt / (4 * beta * kce) * s) / denominator
    omega = np.logspace(0, 3.5, 60)
    for column, closed_form in ((0, by_current), (1, by_force)):
        derived = evaluate(control.ss(linear.A, linear.B[:, [column]], linear.C[[0], :], 0.0), omega)
        np.testing.assert_allclose(derived, closed_form(1j * omega), rtol=1e-6)  # Kqi smoothing ~2e-7


def test_section_7_1_resonance_and_damping(section_7_1_servo):
    """rydberg_ch6-7.md §3.1 E1: ωh = 129.0994 (book 129), δh = 0.154919 (book 0.155)."""
    servo = section_7_1_servo
    characteristics = servo.characteristics(servo.operating_point(position=0.2))
    assert characteristics.omega_h == pytest.approx(129.0994, rel=1e-6)
    assert characteristics.delta_h == pytest.approx(0.154919, rel=1e-5)
    assert characteristics.omega_h == pytest.approx(129.0, abs=0.5)  # book rounding
    assert characteristics.K_qi == pytest.approx(0.02, rel=1e-6)
    assert characteristics.K_ce == pytest.approx(1.0e-11, rel=1e-9)


def test_damping_correction_for_viscous_friction(section_7_1_servo):
    """Rydberg §4.2: ωh′ = ωh·√(1 + Bp·Kce/Ap²), δh′ = δh/√(1 + Bp·Kce/Ap²) with δh including the Bp term."""
    damping = 5.0e4
    servo = replace(section_7_1_servo, load=MassLoad(mass=1500.0, viscous_damping=damping))
    characteristics = servo.characteristics(servo.operating_point(position=0.2))
    ap, kce, vt, beta, mass = 2.5e-3, 1.0e-11, 1.0e-3, 1.0e9, 1500.0
    correction = math.sqrt(1 + damping * kce / ap**2)
    omega_h = math.sqrt(4 * beta * ap**2 / (mass * vt))
    delta_h = kce / ap * math.sqrt(beta * mass / vt) + damping / (4 * ap) * math.sqrt(vt / (beta * mass))
    assert characteristics.omega_h == pytest.approx(omega_h * correction, rel=1e-6)
    assert characteristics.delta_h == pytest.approx(delta_h / correction, rel=1e-6)


def test_valve_dynamics_appear_as_first_order_lag(section_7_1_servo):
    """Rydberg eq. (4-23): with Gv = 1/(1 + s/ωv) the current-to-position response is the static one times Gv."""
    dynamic = replace(section_7_1_servo, valve=replace(section_7_1_servo.valve, dynamics=FirstOrderValve(200.0)))
    omega = np.logspace(0, 3, 30)
    responses = []
    for servo in (section_7_1_servo, dynamic):
        linear = servo.linearize(servo.operating_point(position=0.2))
        responses.append(evaluate(control.ss(linear.A, linear.B[:, [0]], linear.C[[0], :], 0.0), omega))
    np.testing.assert_allclose(responses[1], responses[0] / (1 + 1j * omega / 200.0), rtol=1e-9)


# -- example 4.1.1: resonance over the stroke of an asymmetric cylinder ---------------------------------

#: rydberg_ch4-5.md §3.1: A1 = 0.02 m², A2 = 0.75·A1, xp,max = 1 m, VL = k·A1·xp,max, βe = 1000 MPa (Mt cancels);
#: built by the example script, so the test and the reproduction share one definition
example_4_1_1 = load_example(Path(__file__).parents[2] / "designs" / "examples" / "rydberg_4_1_1.py").servo


# [D] values of rydberg_ch4-5.md §3.1, four decimals: tolerance 1e-4 absolute on the ratio
RATIO_TABLE = {
    0.05: [2.5767, 1.5449, 1.2491, 1.1090, 1.0361, 1.0038, 1.0044, 1.0409, 1.1310, 1.3344, 1.9782],
    0.10: [1.9433, 1.4241, 1.2105, 1.0974, 1.0347, 1.0049, 1.0020, 1.0275, 1.0911, 1.2218, 1.5213],
}


@pytest.mark.parametrize("k, position, spring", [(0.05, 0.5484, 6.2365e7), (0.10, 0.5609, 5.6466e7)])
def test_example_4_1_1_minimum_resonance(k, position, spring):
    resonance = example_4_1_1(k).minimum_resonance()
    assert resonance.position == pytest.approx(position, abs=1e-4)
    assert resonance.K_h == pytest.approx(spring, rel=1e-4)
    alpha = 0.75
    assert resonance.position == pytest.approx((k * (1 - alpha**1.5) + alpha) / (alpha + alpha**1.5), abs=1e-8)


@pytest.mark.parametrize("k", [0.05, 0.10])
def test_example_4_1_1_resonance_ratio_over_stroke(k):
    servo = example_4_1_1(k)
    minimum = servo.minimum_resonance().omega_h
    ratios = [math.sqrt(servo.hydraulic_spring(x) / servo.load.mass) / minimum for x in np.linspace(0, 1, 11)]
    np.testing.assert_allclose(ratios, RATIO_TABLE[k], atol=1e-4)


def test_example_4_1_1_smaller_line_volume_is_stiffer_near_the_ends():
    """Fig. 4-4: the k = 0.05 curve ("the highest") lies above the k = 0.10 curve; both peak at xp = 0.

    Not everywhere: near the minimum the normalised curves cross (the digest's own table gives
    1.0038 < 1.0049 at xp = 0.5), so "above" is checked where either ratio exceeds 1.03 (the curves cross for 0.43 < xp < 0.55 m).
    """
    curves = {}
    for k in (0.05, 0.10):
        servo = example_4_1_1(k)
        minimum = servo.minimum_resonance().omega_h
        curves[k] = np.array([math.sqrt(servo.hydraulic_spring(x) / servo.load.mass) / minimum
                              for x in np.linspace(0, 1, 101)])
    away_from_minimum = np.maximum(curves[0.05], curves[0.10]) > 1.03
    assert np.all(curves[0.05][away_from_minimum] > curves[0.10][away_from_minimum])
    assert np.any(curves[0.05] < curves[0.10])  # the crossing near the minimum
    assert np.argmax(curves[0.05]) == 0 and np.argmax(curves[0.10]) == 0


def test_modal_resonance_of_asymmetric_cylinder_is_near_spring_value():
    """The exact pole pair (from the linearization) is close to √(K_h/Mt) for low leakage (§4.1)."""
    servo = example_4_1_1(0.05)
    characteristics = servo.characteristics(servo.operating_point(position=0.3))
    assert characteristics.omega_h == pytest.approx(characteristics.omega_h_spring, rel=1e-3)
    assert 0 < characteristics.delta_h < 0.05


def test_three_way_servo_has_one_pressure_state():
    servo, where = three_way_differential()
    assert servo.state_names == ("position", "velocity", "pressure_a")
    point = servo.operating_point(**where)
    # area ratio 0.5 (Ah = 2·Ar): the null control pressure is about ps/2 (eq. 3-27), shifted by the load
    assert point.state[2] == pytest.approx((500.0 + 0.5e-3 * 14e6) / 1e-3, rel=1e-9)


def test_static_valve_removes_spool_states():
    servo, _ = asymmetric_second_order_friction_moving()
    assert "spool_rate" in servo.state_names
    static = replace(servo, valve=replace(servo.valve, dynamics=StaticValve()))
    assert static.state_names == ("position", "velocity", "pressure_a", "pressure_b")
