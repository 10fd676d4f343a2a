"""CompliantServo (Rydberg §4.5, §6.2 a–c): conformance of every variant, the book's closed forms
against the exact linearization, and the Xp- versus XL-feedback structure of §4.5.1
(rydberg_ch4-5.md §1.7, §3.2; rydberg_ch6-7.md §2.2.4–2.2.7)."""

import math
from dataclasses import replace

import numpy as np
import pytest

from workbench.analysis import analyse_loop, connect, evaluate
from workbench.analysis.references import Step
from workbench.analysis.simulation import simulate
from workbench.controllers import PID, ServoController
from workbench.errors import ParameterError
from workbench.plants import (
    AsymmetricCylinder,
    FirstOrderValve,
    Fluid,
    FourWayValve,
    MassLoad,
    RotaryActuator,
    SecondOrderValve,
    SymmetricCylinder,
    ThreeWayValve,
)
from workbench.plants.checks import assert_exact_jacobian_matches_finite_differences
from workbench.plants.compliant_servo import (
    CompliantServo,
    FlexibleCoupling,
    FlexibleMounting,
    SeriesSprings,
    load_feedback,
    oscillatory,
)
from workbench.plants.servo import ValveControlledServo

FLUID = Fluid(bulk_modulus=1.2e9)
SUPPLY = 21e6


# -- variants with valve dynamics, friction, load force and off-centre positions (conformance) ------------

def series_springs():
    return CompliantServo(
        valve=FourWayValve(rated_flow=0.0015, rated_current=0.05, centre_leakage=1.2e-11,
                           dynamics=FirstOrderValve(bandwidth=200.0)),
        actuator=SymmetricCylinder(piston_area=0.002, stroke=0.5, line_volume=2e-4, internal_leakage=1e-13),
        load=SeriesSprings(load=MassLoad(mass=900.0, viscous_damping=3e3, coulomb_friction=200.0),
                           mounting_stiffness=8e7, rod_stiffness=1.5e8),
        fluid=FLUID, supply_pressure=SUPPLY, transducer_gain=10.0), dict(position=0.15, load_force=5e3)


def series_springs_three_way():
    return CompliantServo(
        valve=ThreeWayValve(rated_flow=5e-4, rated_current=0.03, centre_leakage=4e-12),
        actuator=AsymmetricCylinder(piston_area=1e-3, area_ratio=0.5, stroke=0.2, line_volume_a=5e-5,
                                    line_volume_b=5e-5),
        load=SeriesSprings(load=MassLoad(mass=50.0, viscous_damping=500.0), mounting_stiffness=2e7,
                           rod_stiffness=3e7),
        fluid=FLUID, supply_pressure=14e6), dict(position=0.1, load_force=500.0)


def flexible_coupling():
    return CompliantServo(
        valve=FourWayValve(rated_flow=0.002, rated_current=0.04, centre_leakage=5e-12,
                           dynamics=SecondOrderValve(natural_frequency=600.0, damping=0.6)),
        actuator=AsymmetricCylinder(piston_area=0.003, area_ratio=0.6, stroke=0.8, line_volume_a=3e-4,
                                    line_volume_b=2e-4, internal_leakage=2e-13, external_leakage=1e-14),
        load=FlexibleCoupling(drive=MassLoad(mass=300.0, viscous_damping=1500.0, coulomb_friction=300.0),
                              load=MassLoad(mass=600.0, viscous_damping=500.0), stiffness=3e7, damping=4e3),
        fluid=FLUID, supply_pressure=20e6), dict(position=0.5, load_force=-5e3)


def flexible_mounting():
    return CompliantServo(
        valve=FourWayValve(rated_flow=0.0015, rated_current=0.05, centre_leakage=1e-11,
                           dynamics=FirstOrderValve(bandwidth=300.0)),
        actuator=SymmetricCylinder(piston_area=0.002, stroke=0.5, line_volume=1e-4),
        load=FlexibleMounting(body_mass=200.0, stiffness=5e7, damping=3e3,
                              load=MassLoad(mass=800.0, viscous_damping=2e3, coulomb_friction=100.0)),
        fluid=FLUID, supply_pressure=SUPPLY, transducer_gain=10.0), dict(position=0.3, load_force=8e3)


def motor_shaft():
    return CompliantServo(
        valve=FourWayValve(rated_flow=8e-4, rated_current=0.02, underlap_ratio=0.03),
        actuator=RotaryActuator(displacement=5e-6, chamber_volume=3e-4, internal_leakage=1e-13),
        load=FlexibleCoupling(drive=MassLoad(mass=0.2, viscous_damping=0.05), load=MassLoad(mass=0.5),
                              stiffness=800.0, damping=0.3),
        fluid=FLUID, supply_pressure=15e6, transducer_gain=2.0), dict(position=0.2, load_force=20.0)


CASES = {f.__name__: f for f in (series_springs, series_springs_three_way, flexible_coupling, flexible_mounting,
                                 motor_shaft)}


@pytest.fixture(params=list(CASES))
def case(request):
    servo, where = CASES[request.param]()
    return servo, servo.operating_point(**where)


def test_operating_point_is_at_rest(case):
    servo, point = case
    assert np.max(np.abs(servo.derivatives(point.state, point.input) / servo.state_scale)) < 1e-8  # scaled, 1/s
    assert servo.outputs(point.state, point.input)[1] == pytest.approx(0.0, abs=1e-12)  # piston velocity


def test_symbolic_and_numeric_faces_agree(case):
    servo, point = case
    for face, compiled in ((servo.ode, servo.derivatives), (servo.output, servo.outputs)):
        direct = np.array([float(v) for v in face(list(point.state), list(point.input))])
        np.testing.assert_allclose(direct, compiled(point.state, point.input), rtol=1e-12, atol=1e-9)


def test_exact_jacobian_matches_central_differences(case):
    """rtol 1e-6 on states and inputs scaled by ``state_scale`` / ``input_scale``."""
    servo, point = case
    assert_exact_jacobian_matches_finite_differences(servo, point, rtol=1e-6)


def test_springs_take_their_static_deflection(case):
    """At rest the hydraulic force carries the load force through every spring: xp − xL = F_L/K (§4.5, 6-10),
    the body sits at −F_L/K1 (Fig 6-13)."""
    servo, point = case
    outputs = dict(zip(servo.output_names, servo.outputs(point.state, point.input)))
    force, load = point.input[1], servo.load
    stiffness = {SeriesSprings: lambda: load.series_stiffness, FlexibleCoupling: lambda: load.stiffness,
                 FlexibleMounting: lambda: math.inf}[type(load)]()
    body = 0.0 if not isinstance(load, FlexibleMounting) else -force / load.stiffness
    assert outputs["load_position"] - body == pytest.approx(outputs["position"] - force / stiffness, rel=1e-12)


# -- closed forms at mid-stroke: symmetric actuator, static valve, no piston friction -------------------------

E1 = dict(area=2.5e-3, mass=1500.0, volume=1.0e-3, bulk=1.0e9, leakage=1.0e-11, flow_gain=0.02)


def e1_valve(**options):
    """The §7.1 base valve (rydberg_ch6-7.md §3.1 E1): Kqi0 = 0.02 m³/(A·s), Kce = Kc0 = 1e-11."""
    rated_flow = E1["flow_gain"] * 0.05 / math.sqrt(SUPPLY / 70e5)
    return FourWayValve(rated_flow=rated_flow, rated_current=0.05, centre_leakage=E1["leakage"], **options)


def section_4_5(load_damping=0.0, **valve_options):
    """The E1 servo with rear mounting and rod springs K1 = KL = 1e8 N/m (ASSUMED; 4.5.1 gives no numbers)."""
    servo = CompliantServo(
        valve=e1_valve(**valve_options), actuator=SymmetricCylinder(piston_area=E1["area"], stroke=0.4),
        load=SeriesSprings(load=MassLoad(mass=E1["mass"], viscous_damping=load_damping), mounting_stiffness=1e8,
                           rod_stiffness=1e8),
        fluid=Fluid(bulk_modulus=E1["bulk"]), supply_pressure=SUPPLY, transducer_gain=25.0)
    return servo, servo.operating_point(position=0.2)


def two_mass(kind, leakage=1e-11):
    actuator = SymmetricCylinder(piston_area=2e-3, stroke=0.5)
    if kind == "coupling":  # §6.2 a
        load = FlexibleCoupling(drive=MassLoad(mass=500.0), load=MassLoad(mass=700.0), stiffness=2e7, damping=3e3)
    elif kind == "mounting":  # §6.2 b
        load = FlexibleMounting(body_mass=200.0, stiffness=5e7, damping=3e3, load=MassLoad(mass=800.0))
    else:  # §6.2 c: motor, Kh = 2βe·Dm²/V = 2400 N·m/rad
        actuator = RotaryActuator(displacement=1e-5, chamber_volume=1e-4)
        load = FlexibleCoupling(drive=MassLoad(mass=0.1), load=MassLoad(mass=0.15), stiffness=2000.0, damping=0.5)
        leakage = leakage / 10  # keeps δh ≈ 0.12: an oscillatory hydraulic mode
    servo = CompliantServo(valve=FourWayValve(rated_flow=0.0015, rated_current=0.05, centre_leakage=leakage),
                           actuator=actuator, load=load, fluid=FLUID, supply_pressure=SUPPLY)
    return servo, servo.operating_point(position=0.25 if kind != "motor" else 0.0)


def closed_form_case(kind):
    return section_4_5() if kind == "series" else two_mass(kind)


def response(servo, point, output, input, omega):
    linear = servo.linearize(point)
    i, o = linear.input_labels.index(input), linear.output_labels.index(output)
    return evaluate(linear[o, i], omega)


OMEGA = np.logspace(0, 3.5, 50)
KINDS = ["coupling", "mounting", "motor"]


@pytest.mark.parametrize("kind", ["series", *KINDS])
def test_poles_are_the_roots_of_the_characteristic_equation(kind):
    """rydberg_ch6-7.md §2.2.4 [D]: the poles solve
    (s²/ωh² + 2δh s/ωh)(s²/ω1² + 2δ1 s/ω1 + 1) + (s²/ωa² + 2δa s/ωa + 1) = 0 with the closed forms
    (6-13), (6-15), (6-19), (6-20), (6-22*); for §4.5 (no ω1) it is s²/ωh′² + 2δh′ s/ωh′ + 1 of Fig 4-16.
    rtol 1e-6 (valve smoothing ~1e-9)."""
    servo, point = closed_form_case(kind)
    closed = oscillatory(np.roots(servo.resonances(point).characteristic_polynomial()))
    modes = servo.modes(point)
    assert len(modes) == len(closed) == (1 if kind == "series" else 2)
    for mode, expected in zip(modes, closed):
        assert (mode.omega, mode.delta) == pytest.approx((expected.omega, expected.delta), rel=1e-6)


@pytest.mark.parametrize("kind", KINDS)
def test_anti_resonances_are_the_structural_modes(kind):
    """(6-13)/(6-19)/(6-22*): Xp/i has the zero pair (ωa, δa); pL/i has (ω1, δ1), the pole of Gm = QL/PL.
    rtol 1e-6."""
    servo, point = two_mass(kind)
    closed = servo.resonances(point)
    (node,), (fundamental,) = servo.anti_resonances(point), servo.anti_resonances(point, "load_pressure")
    assert (node.omega, node.delta) == pytest.approx((closed.omega_a, closed.delta_a), rel=1e-6)
    assert (fundamental.omega, fundamental.delta) == pytest.approx((closed.omega_1, closed.delta_1), rel=1e-6)
    assert node.omega < fundamental.omega and node.delta < fundamental.delta  # "always" (N17)
    first = servo.load.body_mass if kind == "mounting" else servo.load.drive.mass
    assert (fundamental.omega / node.omega) ** 2 == pytest.approx(1 + servo.load.load.mass / first, rel=1e-9)  # (6-16)


@pytest.mark.parametrize("kind", KINDS)
def test_piston_velocity_follows_GHL(kind):
    """(6-14), (6-20), (6-22*): s·Xp/i = (Kqi/Ap)·GLX/(s²/ωh² + 2δh s/ωh + GLX), Xp relative to the body;
    rtol 1e-6."""
    servo, point = two_mass(kind)
    closed = servo.resonances(point)
    k_qi, _ = servo.load_coefficients(point)
    s = 1j * OMEGA
    glx = (s**2 / closed.omega_a**2 + 2 * closed.delta_a * s / closed.omega_a + 1) / (
        s**2 / closed.omega_1**2 + 2 * closed.delta_1 * s / closed.omega_1 + 1)
    expected = k_qi / servo.actuator.displacements[0] * glx / (
        s**2 / closed.omega_h**2 + 2 * closed.delta_h * s / closed.omega_h + glx)
    np.testing.assert_allclose(response(servo, point, "velocity", "current", OMEGA), expected, rtol=1e-6)


def test_motor_torque_disturbance_passes_GLT():
    """§6.2 c, Fig 6-18 [R]: θ1/TL = −GLT·(Kce + CL s)/((J1+J2)s²(Kce + CL s) + Dm²·s·GLθ),
    GLT = (1 + 2δ1 s/ω1)/(s²/ω1² + 2δ1 s/ω1 + 1), CL = Dm²/Kh; rtol 1e-6."""
    servo, point = two_mass("motor")
    closed = servo.resonances(point)
    _, k_ce = servo.load_coefficients(point)
    displacement = servo.actuator.displacement
    capacitance = displacement**2 / servo.hydraulic_spring(0.0)
    s = 1j * OMEGA
    structure = s**2 / closed.omega_1**2 + 2 * closed.delta_1 * s / closed.omega_1 + 1
    glt = (1 + 2 * closed.delta_1 * s / closed.omega_1) / structure
    gl_theta = (s**2 / closed.omega_a**2 + 2 * closed.delta_a * s / closed.omega_a + 1) / structure
    expected = -glt * (k_ce + capacitance * s) / (
        servo.load.mass * s**2 * (k_ce + capacitance * s) + displacement**2 * s * gl_theta)
    np.testing.assert_allclose(response(servo, point, "position", "load_force", OMEGA), expected, rtol=1e-6)


@pytest.mark.parametrize("kind", KINDS)
def test_rigid_equivalent_has_the_one_mass_resonance(kind):
    """(6-15)/(6-20): the low-frequency mass gives ωh = √(Kh/M), δh = Kce·√(Kh·M)/(2A²); rtol 1e-6."""
    servo, point = two_mass(kind)
    closed = servo.resonances(point)
    rigid = servo.rigid.characteristics(servo.rigid_point(point))
    assert (rigid.omega_h, rigid.delta_h) == pytest.approx((closed.omega_h, closed.delta_h), rel=1e-6)


def test_stiff_hydraulics_mode_tends_to_6_17():
    """(6-17): with Kh ≫ KL the high mode tends to ω'h = √(Kh/M1); the exact (undamped) mode is
    ≈ √((Kh + KL)/M1) (digest §6 item 12), so the error falls like KL/(2Kh): 0.5 % at Kh = 100·KL
    (light damping, δh ≈ 0.01)."""
    servo, _ = two_mass("coupling", leakage=1e-12)
    soft = replace(servo, load=replace(servo.load, stiffness=servo.hydraulic_spring(0.25) / 100, damping=0.0))
    point = soft.operating_point(position=0.25)
    closed, high = soft.resonances(point), soft.modes(point)[-1]
    assert high.omega == pytest.approx(closed.omega_h_prime, rel=6e-3)
    kh, kl, m1 = soft.hydraulic_spring(0.25), soft.load.stiffness, soft.load.drive.mass
    assert high.omega == pytest.approx(math.sqrt((kh + kl) / m1), rel=2e-4)


def test_section_4_5_matches_fig_4_16():
    """§1.7: Xp/i = Kqi/(Ap s)·G_hxp, XL/i = Kqi/(Ap s)·G_hxp·G_hxL with Ke, ωh′, δh′ (Fig 4-16) and ωL;
    rtol 1e-6."""
    servo, point = section_4_5()
    closed = servo.resonances(point)
    area, mass = E1["area"], E1["mass"]
    hydraulic = 4 * E1["bulk"] * area**2 / E1["volume"]
    effective = 1 / (1 / hydraulic + 2 / 1e8)
    assert closed.omega_h_prime == pytest.approx(math.sqrt(effective / mass), rel=1e-9)
    delta_prime = E1["leakage"] * math.sqrt(effective * mass) / (2 * area**2)
    assert closed.delta_h_prime == pytest.approx(delta_prime, rel=1e-9)
    assert closed.omega_a == pytest.approx(math.sqrt(0.5e8 / mass), rel=1e-12)
    s = 1j * OMEGA
    g_hxl = 1 / (s**2 / closed.omega_a**2 + 1)
    g_hxp = 1 / g_hxl / (s**2 / closed.omega_h_prime**2 + 2 * closed.delta_h_prime * s / closed.omega_h_prime + 1)
    integrator = E1["flow_gain"] / (area * s)
    np.testing.assert_allclose(response(servo, point, "position", "current", OMEGA), integrator * g_hxp, rtol=1e-6)
    np.testing.assert_allclose(response(servo, point, "load_position", "current", OMEGA),
                               integrator * g_hxp * g_hxl, rtol=1e-6)


def test_section_4_5_with_load_friction_matches_fig_4_15():
    """Fig 4-15 reduced with load friction B [R]: Xp/i = Kqi·Ap·N(s)/(s·[Ap²·N(s) + (Kce + CL s)(Mt s + B)]),
    N = Mt s²/Km + B s/Km + 1 = s²/ωL² + 2δL s/ωL + 1. B also damps the hydraulic mode, so δL does not drop
    out of XL/i exactly as §4.5.1 says (it does in the book's reduced form, Fig 4-16, which assumes B = 0)."""
    damping = 2e4
    servo, point = section_4_5(load_damping=damping)
    closed = servo.resonances(point)
    area, mass = E1["area"], E1["mass"]
    capacitance = E1["volume"] / (4 * E1["bulk"])
    s = 1j * OMEGA
    node = s**2 / closed.omega_a**2 + 2 * closed.delta_a * s / closed.omega_a + 1
    assert 2 * closed.delta_a / closed.omega_a == pytest.approx(damping / servo.load.series_stiffness, rel=1e-12)
    expected = E1["flow_gain"] * area * node / (s * (area**2 * node + (E1["leakage"] + capacitance * s)
                                                      * (mass * s + damping)))
    np.testing.assert_allclose(response(servo, point, "position", "current", OMEGA), expected, rtol=1e-6)
    np.testing.assert_allclose(response(servo, point, "load_position", "current", OMEGA), expected / node,
                               rtol=1e-6)


def test_omega_L_is_above_the_resonance():
    """§4.5.1 [T]: "ωL always is greater than ωh in the given system" (Ke is below the mechanical series
    stiffness)."""
    servo, point = section_4_5()
    (mode,), (node,) = servo.modes(point), servo.anti_resonances(point)
    assert node.omega > mode.omega and node.omega > servo.resonances(point).omega_h_prime


# -- §1.7 / 4.5.1: feedback of Xp or of XL ---------------------------------------------------------------------

def proportional(k_v):
    """P controller with loop gain K_v = kp·Kqi/Ap (1/s) on the E1 servo."""
    return ServoController(pid=PID(kp=k_v * E1["area"] / E1["flow_gain"]))


@pytest.fixture(scope="module")
def feedback_loops():
    """Kv = 20 1/s as in §7.1, E1 valve τv = 5 ms, load damping δL = 0.1: (Xp feedback, XL feedback)."""
    servo, _ = section_4_5()
    damping = 0.2 * math.sqrt(servo.load.series_stiffness * E1["mass"])
    servo, point = section_4_5(load_damping=damping, dynamics=FirstOrderValve(bandwidth=200.0))
    plant = servo.linearize(point)
    return servo, point, connect(plant, proportional(20.0)), connect(load_feedback(plant), proportional(20.0))


def test_piston_feedback_loop_has_the_anti_resonance_at_omega_L(feedback_loops):
    """§1.7: with Xp fed back, A_u = Kv·Gv·G_hxp/s: the ωL numerator (with δL) is an anti-resonance; rtol 1e-6."""
    servo, point, piston, _ = feedback_loops
    closed = servo.resonances(point)
    (zero,) = oscillatory(piston.open_loop.zeros())
    assert (zero.omega, zero.delta) == pytest.approx((closed.omega_a, closed.delta_a), rel=1e-6)
    assert closed.delta_a == pytest.approx(0.1, rel=1e-12)


def test_load_feedback_loop_has_no_anti_resonance(feedback_loops):
    """§1.7: with XL fed back, A_u = Kv·Gv/(s·(s²/ωh′² + 2δh′ s/ωh′ + 1)): ωL drops out, no oscillatory
    zero."""
    _, _, _, load = feedback_loops
    assert oscillatory(load.open_loop.zeros()) == ()


def test_load_feedback_loop_is_the_rigid_fig_4_16_loop():
    """Without load friction the XL loop is exactly Kv·Gv/(s·(s²/ωh′² + 2δh′ s/ωh′ + 1)), Kv = kp·Kqi/Ap;
    rtol 1e-6."""
    servo, point = section_4_5(dynamics=FirstOrderValve(bandwidth=200.0))
    closed = servo.resonances(point)
    loop = connect(load_feedback(servo.linearize(point)), proportional(20.0)).open_loop
    s = 1j * OMEGA
    hydraulic = s**2 / closed.omega_h_prime**2 + 2 * closed.delta_h_prime * s / closed.omega_h_prime + 1
    np.testing.assert_allclose(evaluate(loop, OMEGA), 20.0 / (s * (1 + s / 200.0) * hydraulic), rtol=1e-6)


def test_piston_feedback_oscillates_less(feedback_loops):
    """§4.5.1 [T] (Figs 4-18 to 4-21), without load friction: with Xp fed back XL oscillates more than Xp;
    Xp feedback gives a smaller oscillation than XL feedback (ωL near ωh acts as an anti-resonance)."""
    servo, point = section_4_5(dynamics=FirstOrderValve(bandwidth=200.0))
    plant = servo.linearize(point)
    piston, load = (connect(p, proportional(20.0)) for p in (plant, load_feedback(plant)))
    omega = np.logspace(0, 3, 2000)

    def peak(loop, output):
        return np.abs(evaluate(loop.channel(output, "reference"), omega)).max()

    assert peak(piston, "position") < peak(piston, "load_position")
    assert peak(piston, "load_position") < peak(load, "position")  # load's "position" is XL


# -- the rest of the workbench accepts the plant -----------------------------------------------------------

def test_analyse_loop_accepts_a_compliant_servo():
    """closed_loop / analyse_loop: Kv = kp·Kqi/Ap; the reported ωh is ωh′ of Fig 4-16 for series springs."""
    servo, point = section_4_5()
    analysis = analyse_loop(servo, proportional(20.0), point)
    assert analysis.K_v == pytest.approx(20.0, rel=1e-6)
    assert analysis.stable
    assert analysis.omega_h == pytest.approx(servo.resonances(point).omega_h_prime, rel=1e-6)


def test_analyse_loop_reports_the_least_damped_mode_of_a_two_mass_load():
    """analyse_loop's ωh, δh is the least-damped oscillatory pair (closed_loop.stabilised_mode): for a lightly
    damped structure that is a structural mode, not the hydraulic one."""
    servo, point = two_mass("coupling")
    analysis = analyse_loop(servo, ServoController(pid=PID(kp=0.5)), point)
    least_damped = min(servo.modes(point), key=lambda mode: mode.delta)
    assert (analysis.omega_h, analysis.delta_h) == pytest.approx((least_damped.omega, least_damped.delta), rel=1e-6)


def test_simulate_accepts_a_compliant_servo():
    """A 1 mm step on the §6.2 a servo settles at the command; the load follows through the coupling."""
    servo, _ = two_mass("coupling")
    result = simulate(servo, ServoController(pid=PID(kp=0.5)), Step(amplitude=1e-3, time=0.01, initial=0.25), 1.0)
    assert result.output("position")[-1] == pytest.approx(0.251, abs=1e-6)
    assert result.output("load_position")[-1] == pytest.approx(0.251, abs=1e-6)


def test_rigid_equivalent_is_a_valve_controlled_servo():
    servo, point = two_mass("coupling")
    assert isinstance(servo.rigid, ValveControlledServo)
    assert servo.rigid.load.mass == servo.load.mass == 1200.0
    np.testing.assert_allclose(servo.rigid_point(point).state[2:], point.state[4:])


# -- parameter validation ------------------------------------------------------------------------------------

@pytest.mark.parametrize("build", [
    lambda: SeriesSprings(load=MassLoad(mass=1.0), mounting_stiffness=0.0, rod_stiffness=1.0),
    lambda: SeriesSprings(load=MassLoad(mass=1.0), mounting_stiffness=1.0, rod_stiffness=math.inf),
    lambda: FlexibleCoupling(drive=MassLoad(mass=1.0), load=MassLoad(mass=1.0), stiffness=-1.0),
    lambda: FlexibleCoupling(drive=MassLoad(mass=1.0), load=MassLoad(mass=1.0), stiffness=1.0, damping=-1.0),
    lambda: FlexibleMounting(body_mass=0.0, stiffness=1.0, load=MassLoad(mass=1.0)),
    lambda: FlexibleMounting(body_mass=1.0, stiffness=1.0, damping=float("nan"), load=MassLoad(mass=1.0)),
])
def test_bad_compliance_raises_parameter_error(build):
    with pytest.raises(ParameterError):
        build()


def test_servo_parameters_are_validated():
    servo, _ = two_mass("coupling")
    with pytest.raises(ParameterError, match="supply_pressure"):
        replace(servo, supply_pressure=-1.0)
    with pytest.raises(TypeError, match="load"):
        replace(servo, load=MassLoad(mass=1.0))
