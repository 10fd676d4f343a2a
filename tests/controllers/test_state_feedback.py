"""State feedback: pole placement, LQR, integral action and observers on the §7.1 and Appendix-1 servos.

Closed loops are assembled by :func:`workbench.analysis.closed_loop` from the controller's
``to_statespace()`` and the exact servo linearization, so every pole checked here is a pole of
the loop the analysis certifies, not of the design model.
"""

import math
from dataclasses import replace

import control
import numpy as np
import pytest

from workbench.analysis import closed_loop, evaluate, gain_margin, phase_margin, static_gain
from workbench.analysis.frequency import frequency_grid
from workbench.analysis.references import Constant, Step
from workbench.analysis.simulation import simulate
from workbench.controllers.state_feedback import ObserverWeights, StateFeedbackController
from workbench.errors import ParameterError, WorkbenchError
from workbench.plants import FirstOrderValve

POLE_RTOL = 1e-6         # relative distance of each closed-loop pole from the requested one
REGULATOR = [-60.0, -80 + 60j, -80 - 60j]         # 1/s, three movable modes at mid-stroke
OBSERVER = [-300.0, -400 + 200j, -400 - 200j]      # 1/s, 5× faster than the regulator
FULL_STATE = ("position", "velocity", "pressure_a", "pressure_b")
POSITION_AND_LOAD_PRESSURE = ("position", "load_pressure")
# §7.1 (rydberg_ch6-7.md §3.1 E1): βe 1e9 Pa, Kce 1e-11 m⁵/(N·s), Vt 1e-3 m³ → pressure-sum mode −4βe·Kce/Vt
SUM_MODE_7_1 = -4 * 1.0e9 * 1.0e-11 / 1.0e-3     # −40 1/s
SUM_MODE_APPENDIX_1 = -4 * 1.0e9 * 1.2e-11 / 2.0e-3  # −24 1/s (Vt = Ap·stroke = 2e-3 m³)


def assert_same_poles(actual, expected, rtol=POLE_RTOL):
    """Each expected pole has its own actual pole within ``rtol·|pole|`` (a multiset match)."""
    actual, expected = list(np.asarray(actual, dtype=complex)), list(np.asarray(expected, dtype=complex))
    assert len(actual) == len(expected), (np.sort_complex(actual), np.sort_complex(expected))
    for pole in expected:
        nearest = min(range(len(actual)), key=lambda k: abs(actual[k] - pole))
        assert abs(actual[nearest] - pole) <= rtol * abs(pole), (pole, np.sort_complex(actual))
        actual.pop(nearest)


@pytest.fixture
def point(section_7_1_servo):
    return section_7_1_servo.operating_point(position=0.2)


@pytest.fixture
def full_state(section_7_1_servo, point):
    return StateFeedbackController.pole_placement(section_7_1_servo, point, REGULATOR)


def lqr_weights(integral):
    """Q on the scaled states (position, velocity, pA, pB[, z]); R = 1 on the current in rated units."""
    return np.diag([100.0, 1.0, 1.0, 1.0] + ([100.0] if integral else [])), 1.0


# -- pole placement ----------------------------------------------------------------------------------

def test_full_state_closed_loop_has_the_requested_poles(section_7_1_servo, point, full_state):
    """4 plant states, no controller states: closed-loop poles = requested ∪ {pressure-sum mode}."""
    poles = closed_loop(section_7_1_servo, full_state, point).system.poles()
    assert_same_poles(poles, REGULATOR + [SUM_MODE_7_1])


def test_mid_stroke_pressure_sum_is_the_only_fixed_mode(full_state):
    """At mid-stroke of the symmetric §7.1 servo pA + pB decays at −4βe·Kce/Vt = −40 1/s whatever the current."""
    assert full_state.design.uncontrollable_modes == pytest.approx([SUM_MODE_7_1], rel=1e-9)


def test_mid_stroke_rejects_four_regulator_poles(section_7_1_servo, point):
    with pytest.raises(ParameterError, match=r"3 poles.*-40"):
        StateFeedbackController.pole_placement(section_7_1_servo, point, REGULATOR + [-50.0])


def test_off_mid_stroke_all_four_poles_are_placed(section_7_1_servo):
    """At 0.1 m the chamber volumes differ, the pressure sum is controllable and four poles are placed."""
    point = section_7_1_servo.operating_point(position=0.1)
    controller = StateFeedbackController.pole_placement(section_7_1_servo, point, REGULATOR + [-50.0])
    assert controller.design.uncontrollable_modes == ()
    assert_same_poles(closed_loop(section_7_1_servo, controller, point).system.poles(), REGULATOR + [-50.0])


def test_observer_from_position_and_load_pressure_obeys_separation(section_7_1_servo, point):
    """Closed loop (8 states) = regulator poles ∪ observer poles ∪ the pressure-sum mode twice.

    The mode is uncontrollable (plant) and unobservable from position and pA − pB (observer error).
    """
    controller = StateFeedbackController.pole_placement(
        section_7_1_servo, point, REGULATOR, measured=POSITION_AND_LOAD_PRESSURE, observer_poles=OBSERVER)
    assert controller.design.unobservable_modes == pytest.approx([SUM_MODE_7_1], rel=1e-9)
    poles = closed_loop(section_7_1_servo, controller, point).system.poles()
    assert_same_poles(poles, REGULATOR + OBSERVER + [SUM_MODE_7_1, SUM_MODE_7_1])


def test_integral_action_adds_one_placed_pole(section_7_1_servo, point):
    controller = StateFeedbackController.pole_placement(section_7_1_servo, point, REGULATOR + [-30.0],
                                                        integral=True)
    assert controller.state_names == ("integral",)
    assert_same_poles(closed_loop(section_7_1_servo, controller, point).system.poles(),
                      REGULATOR + [-30.0, SUM_MODE_7_1])


def test_dynamic_valve_spool_is_estimated(section_7_1_servo):
    """First-order valve (ωv 600 rad/s): the spool is a state that no signal measures, so it is observed."""
    servo = replace(section_7_1_servo, valve=replace(section_7_1_servo.valve, dynamics=FirstOrderValve(600.0)))
    point = servo.operating_point(position=0.2)
    regulator, observer = REGULATOR + [-300.0], [-500.0, -600.0, -700.0, -800.0, -900.0]
    controller = StateFeedbackController.pole_placement(servo, point, regulator, observer_poles=observer)
    assert controller.state_names[-1] == "observer.spool"
    assert_same_poles(closed_loop(servo, controller, point).system.poles(), regulator + observer + [SUM_MODE_7_1])


# -- LQR -----------------------------------------------------------------------------------------------

def scaled_model(servo, point, integral):
    """(A, B) in the documented scaled variables, built independently of the module."""
    plant = servo.linearize(point)
    a, b, scale = np.asarray(plant.A), np.asarray(plant.B)[:, [0]], servo.state_scale
    if integral:
        a = np.block([[a, np.zeros((4, 1))], [-np.eye(1, 4), np.zeros((1, 1))]])
        b = np.vstack([b, [[0.0]]])
        scale = np.append(scale, scale[0] * 1.0)  # z scaled by position scale × 1 s
    return np.diag(1 / scale) @ a @ np.diag(scale), np.diag(1 / scale) @ b * servo.input_scale[0], scale


@pytest.mark.parametrize("integral", [False, True], ids=["plain", "integral"])
def test_lqr_gain_is_control_lqr_on_the_scaled_model(section_7_1_servo, point, integral):
    q, r = lqr_weights(integral)
    controller = StateFeedbackController.lqr(section_7_1_servo, point, q, r, integral=integral)
    a, b, scale = scaled_model(section_7_1_servo, point, integral)
    expected = section_7_1_servo.input_scale[0] * control.lqr(a, b, q, r)[0][0] / scale
    designed = np.append(controller.gain, [controller.integral_gain] if integral else [])
    np.testing.assert_allclose(designed, expected, rtol=1e-9)


def test_lqr_closed_loop_is_stable_with_the_design_poles(section_7_1_servo, point):
    controller = StateFeedbackController.lqr(section_7_1_servo, point, *lqr_weights(False))
    poles = closed_loop(section_7_1_servo, controller, point).system.poles()
    assert np.all(poles.real < 0)
    assert_same_poles(poles, controller.regulator_poles)


@pytest.mark.parametrize("integral", [False, True], ids=["plain", "integral"])
def test_full_state_lqr_has_the_guaranteed_margins_at_the_valve(section_7_1_servo, point, integral):
    """Kalman's return-difference |1 + L(jω)| ≥ 1 holds whatever the state scaling: PM ≥ 60°, GM −6 dB … +∞.

    Measured: no phase crossover (GM = +∞), PM 81.1° (plain) / 80.9° (integral) at about 267 rad/s.
    """
    controller = StateFeedbackController.lqr(section_7_1_servo, point, *lqr_weights(integral), integral=integral)
    loop = closed_loop(section_7_1_servo, controller, point).open_loop
    margin = gain_margin(loop)
    assert math.isinf(margin.value_db) or margin.value_db <= -20 * math.log10(2) + 1e-9
    assert phase_margin(loop).value_deg >= 60.0
    assert np.abs(1 + evaluate(loop, frequency_grid(loop))).min() >= 1 - 1e-6


def test_lqr_observer_is_a_stable_kalman_filter(section_7_1_servo, point):
    weights = ObserverWeights(process_noise=[1.0, 1.0, 1.0, 1.0], measurement_noise=[1e-4, 1e-4])
    controller = StateFeedbackController.lqr(section_7_1_servo, point, *lqr_weights(False),
                                             measured=POSITION_AND_LOAD_PRESSURE, observer_weights=weights)
    poles = closed_loop(section_7_1_servo, controller, point).system.poles()
    assert np.all(controller.observer_poles.real < 0)
    assert_same_poles(poles, np.concatenate([controller.regulator_poles, controller.observer_poles]))


# -- integral action -------------------------------------------------------------------------------

def static_gains(servo, controller, point):
    loop = closed_loop(servo, controller, point)
    return (static_gain(loop.channel("position", "reference")),
            static_gain(loop.channel("position", "load_force")))


@pytest.mark.parametrize("measured, observer_poles", [(FULL_STATE, None), (POSITION_AND_LOAD_PRESSURE, OBSERVER)],
                         ids=["full-state", "observer"])
def test_integral_action_removes_the_static_load_error(section_7_1_servo, point, measured, observer_poles):
    """DC gains: reference → position 1 (1e-9), load force → position 0 (below 1e-9 of the plain loop's)."""
    plain = StateFeedbackController.pole_placement(section_7_1_servo, point, REGULATOR, measured=measured,
                                                   observer_poles=observer_poles)
    integral = StateFeedbackController.pole_placement(section_7_1_servo, point, REGULATOR + [-30.0],
                                                      measured=measured, observer_poles=observer_poles,
                                                      integral=True)
    _, compliance = static_gains(section_7_1_servo, plain, point)
    tracking, load = static_gains(section_7_1_servo, integral, point)
    assert tracking == pytest.approx(1.0, rel=1e-9)
    assert abs(load) <= 1e-9 * abs(compliance)


def test_without_integral_action_a_load_leaves_an_error(section_7_1_servo, point, full_state):
    """Type-1 plant: the reference is tracked (DC 1), a load force leaves −F/S with, at steady state,

    ``S = Ap·K_x/(Kce/Kqi + K_pL)`` (flow balance ``Kqi·δi = Kce·δpL``, force ``Ap·δpL = F``, law
    ``δi = −K_x·e − K_pL·δpL`` with ``K_pL = (K_pA − K_pB)/2``): 4.09e6 N/m here (Rydberg §7.2 form,
    1e-5 for the √Δp smoothing).
    """
    area, k_qi, k_ce = 2.5e-3, 0.02, 1.0e-11  # rydberg_ch6-7.md §3.1 E1
    tracking, compliance = static_gains(section_7_1_servo, full_state, point)
    k_x, k_pa, k_pb = full_state.gain[[0, 2, 3]]
    assert tracking == pytest.approx(1.0, rel=1e-9)
    assert -1 / compliance == pytest.approx(area * k_x / (k_ce / k_qi + (k_pa - k_pb) / 2), rel=1e-5)


def test_nonlinear_servo_with_integral_action_returns_to_the_set_point(section_7_1_servo, point):
    """A 5 kN load step at 10 ms on the nonlinear servo: the position is back within 1 nm after 1 s."""
    controller = StateFeedbackController.pole_placement(section_7_1_servo, point, REGULATOR + [-30.0],
                                                        integral=True, output_limits=(-0.05, 0.05))
    response = simulate(section_7_1_servo, controller, Constant(0.2), 1.0, load_force=Step(5000.0, time=0.01))
    assert abs(response.output("position")[-1] - 0.2) < 1e-9
    assert np.abs(response.output("position") - 0.2).max() > 1e-4  # the load did move it (0.65 mm)


# -- observer -----------------------------------------------------------------------------------------

@pytest.fixture
def appendix1_observer(appendix1_servo):
    point = appendix1_servo.operating_point(position=0.5)
    return point, StateFeedbackController.pole_placement(
        appendix1_servo, point, [-40.0, -50 + 40j, -50 - 40j], measured=("position",),
        observer_poles=[-200.0, -250 + 100j, -250 - 100j], output_limits=(-0.05, 0.05))


def test_position_only_observer_error_dynamics_are_stable(appendix1_observer):
    """A − L·C has the three requested poles and the unobservable pressure-sum mode −24 1/s."""
    _, controller = appendix1_observer
    assert controller.design.unobservable_modes == pytest.approx([SUM_MODE_APPENDIX_1], rel=1e-9)
    assert_same_poles(controller.observer_poles, [-200.0, -250 + 100j, -250 - 100j, SUM_MODE_APPENDIX_1])


def test_position_only_observer_converges_on_the_nonlinear_servo(appendix1_servo, appendix1_observer):
    """Plant started 1 mm off, estimate at the design point: after 0.3 s the estimate error is below
    1e-9 m, 1e-7 m/s and 10 Pa per chamber (peak pressure-estimate error during the transient ~1.6 MPa)."""
    point, controller = appendix1_observer
    response = simulate(appendix1_servo, controller, Constant(0.5), 0.3,
                        initial=appendix1_servo.operating_point(position=0.501))
    error = response.controller_states[-1] - (response.states[-1] - point.state)
    assert abs(error[0]) < 1e-9
    assert abs(error[1]) < 1e-7
    assert np.all(np.abs(error[2:]) < 10.0)


# -- the Controller protocol -----------------------------------------------------------------------

def test_protocol_faces(full_state):
    assert full_state.signals == ("reference",) + FULL_STATE
    assert full_state.state_names == ()
    assert full_state.parameters == ()
    assert full_state.parameter_vector.shape == (0,)
    assert full_state.with_values({}) is full_state
    assert not full_state.sampled and full_state.sample_time is None
    system = full_state.to_statespace()
    assert list(system.input_labels) == list(full_state.signals) and list(system.output_labels) == ["current"]


def test_function_is_the_affine_law_and_saturates(section_7_1_servo, point):
    """At the operating point the command is u0; a 1 mm set-point offset gives K_position·1 mm (1e-12),
    clipped to the upper limit for a 10 cm offset."""
    controller = StateFeedbackController.pole_placement(section_7_1_servo, point, REGULATOR,
                                                        output_limits=(-0.05, 0.05))
    measured = section_7_1_servo.outputs(point.state, point.input)[[0, 1, 3, 4]]
    _, current, _ = controller.function([], [0.2, *measured], [])
    assert float(current) == pytest.approx(float(point.input[0]), abs=1e-12)
    _, current, _ = controller.function([], [0.201, *measured], [])
    assert float(current) == pytest.approx(controller.gain[0] * 1e-3, abs=1e-12)
    _, current, unsaturated = controller.function([], [0.3, *measured], [])
    assert float(current) == 0.05 and float(unsaturated) > 0.05


# -- bad input ---------------------------------------------------------------------------------------

@pytest.mark.parametrize("poles, match", [
    ([-60.0, -80.0], "3 poles"),
    ([-60.0, -80.0, 5.0], "negative real parts"),
    ([-60.0, -80 + 60j, -80 - 50j], "conjugate pairs"),
    ([-60.0, -60.0, -80.0], "placeable"),
], ids=["count", "unstable", "unpaired", "repeated"])
def test_bad_poles(section_7_1_servo, point, poles, match):
    with pytest.raises(ParameterError, match=match):
        StateFeedbackController.pole_placement(section_7_1_servo, point, poles)


@pytest.mark.parametrize("measured, match", [
    ((), "at least 'position'"),
    (("velocity",), r"unobservable \(the modes \(0j,\)"),
    (("spool",), "unknown"),
    (("feedback_voltage",), "unknown"),
    ("position", "not one string"),
    (("position", "position"), "distinct"),
], ids=["nothing", "velocity-only", "spool", "voltage", "string", "duplicate"])
def test_bad_measurements(section_7_1_servo, point, measured, match):
    with pytest.raises(ParameterError, match=match):
        StateFeedbackController.pole_placement(section_7_1_servo, point, REGULATOR, measured=measured,
                                               observer_poles=OBSERVER)


@pytest.mark.parametrize("q, r, match", [
    (np.eye(4), 0.0, "R.*positive definite"),
    (np.eye(4), -1.0, "R.*positive definite"),
    (np.eye(3), 1.0, "4×4"),
    (-np.eye(4), 1.0, "positive semi-definite"),
    (np.triu(np.ones((4, 4))), 1.0, "symmetric"),
    (np.zeros(4), 1.0, "stabilising Riccati"),
], ids=["R-zero", "R-negative", "Q-shape", "Q-negative", "Q-asymmetric", "Q-zero"])
def test_bad_lqr_weights(section_7_1_servo, point, q, r, match):
    with pytest.raises(ParameterError, match=match):
        StateFeedbackController.lqr(section_7_1_servo, point, q, r)


@pytest.mark.parametrize("limits, match", [((0.05, -0.05), "lower < upper"), ((0.01, 0.05), "operating current")],
                         ids=["reversed", "excludes-u0"])
def test_bad_output_limits(section_7_1_servo, point, limits, match):
    with pytest.raises(ParameterError, match=match):
        StateFeedbackController.pole_placement(section_7_1_servo, point, REGULATOR, output_limits=limits)


def test_sample_time_is_rejected(full_state):
    with pytest.raises(ParameterError, match="continuous only"):
        replace(full_state, sample_time=1e-3)


def test_unknown_parameter_is_rejected(full_state):
    with pytest.raises(ParameterError, match="no tunable parameters"):
        full_state.with_values({"gain": 1.0})


def test_observer_poles_needed_and_not_needed(section_7_1_servo, point):
    with pytest.raises(ParameterError, match="an observer is needed"):
        StateFeedbackController.pole_placement(section_7_1_servo, point, REGULATOR, measured=("position",))
    with pytest.raises(ParameterError, match="no observer is used"):
        StateFeedbackController.pole_placement(section_7_1_servo, point, REGULATOR, observer_poles=OBSERVER)


def test_observer_weights_needed(section_7_1_servo, point):
    with pytest.raises(ParameterError, match="observer_weights"):
        StateFeedbackController.lqr(section_7_1_servo, point, *lqr_weights(False), measured=("position",))


def test_integral_action_needs_the_position_measured(section_7_1_servo, point):
    """Position-free measurements fail first as unobservable; a direct construction names the rule."""
    controller = StateFeedbackController.pole_placement(section_7_1_servo, point, REGULATOR + [-30.0],
                                                        integral=True)
    measurement = replace(controller.measurement, names=("velocity", "pressure_a", "pressure_b", "load_pressure"))
    with pytest.raises(ParameterError, match="including 'position'"):
        replace(controller, measurement=measurement)


def test_amplifier_input_is_rejected(section_7_1_servo):
    servo = replace(section_7_1_servo, amplifier_gain=0.1)
    with pytest.raises(WorkbenchError, match="amplifier_gain"):
        StateFeedbackController.pole_placement(servo, servo.operating_point(position=0.2), REGULATOR)
