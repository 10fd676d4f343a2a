"""Linear and nonlinear MPC of the Appendix-1 servo (first-order valve, 200 rad/s), on the nonlinear plant.

Every closed loop here runs on the nonlinear servo (CVODES over each sample with the current held,
:func:`~workbench.analysis.receding_horizon.simulate_receding_horizon`). The unconstrained LQR
of the comparison is computed in this file with ``control.dlqr`` on the MPC's own discrete model
and weights, so the two differ only by the constraints.
"""

import dataclasses
import math
from dataclasses import dataclass

import control
import numpy as np
import pytest

from workbench.analysis.receding_horizon import RecedingHorizonResponse, simulate_receding_horizon
from workbench.analysis.references import Constant, Sine, Step
from workbench.analysis.simulation import TimeResponse, simulate
from workbench.analysis.tracking import tracking_metrics
from workbench.controllers import PID, ServoController
from workbench.controllers.mpc import LinearMPC, MPCLimits, MPCSettings, MPCWeights
from workbench.controllers.nonlinear_mpc import NMPCSettings, NonlinearMPC
from workbench.errors import MPCSolveError, ParameterError
from workbench.plants import (
    FirstOrderValve,
    Fluid,
    FourWayValve,
    MassLoad,
    SymmetricCylinder,
    ValveControlledServo,
)

SUPPLY = 21e6            # Pa
RATED_CURRENT = 0.05     # A
LARGE_STEP = (0.3, 0.7)  # m: a 0.4 m step, the valve saturates for about 0.25 s
# MPC pressure limits backed off 1 MPa (≈ 5 % of ps) from (0, ps): the linear prediction misses the
# √Δp flow law at full flow, and the back-off keeps the NONLINEAR pressures inside (0, ps)
BACKED_OFF = MPCLimits(pressure=(1.0e6, 20.0e6))
CURRENT_TOLERANCE = 1e-9  # A: the step result is clipped to the hard limit


@pytest.fixture(scope="module")
def servo():
    """Appendix-1 servo (Rydberg App. 1) with a first-order valve at 200 rad/s."""
    return ValveControlledServo(
        valve=FourWayValve(rated_flow=0.0015, rated_current=RATED_CURRENT, centre_leakage=1.2e-11,
                           dynamics=FirstOrderValve(bandwidth=200.0)),
        actuator=SymmetricCylinder(piston_area=0.002, stroke=1.0), load=MassLoad(mass=900.0),
        fluid=Fluid(bulk_modulus=1.0e9), supply_pressure=SUPPLY, transducer_gain=10.0)


@pytest.fixture(scope="module")
def point(servo):
    return servo.operating_point(position=0.5)


@dataclass(frozen=True)
class Held:
    current: float


class UnconstrainedLQR:
    """``u = u0 − K·(ξ − ξ_ref)`` with ``K`` from ``control.dlqr`` on the MPC's discrete model and weights."""

    def __init__(self, mpc: LinearMPC):
        model, weights = mpc.model, mpc.settings.weights
        n = len(model.state_names)
        a = np.zeros((n + 1, n + 1))
        a[:n, :n] = model.state_matrix
        b = np.append(model.input_matrix, 1.0)[:, None]
        q = np.diag([weights.position] + [0.0] * (n - 1) + [weights.current_rate])
        cross = np.zeros((n + 1, 1))
        cross[n, 0] = -weights.current_rate
        self.gain = control.dlqr(a, b, q, weights.current + weights.current_rate, cross)[0][0]
        self.model, self.sample_time = model, mpc.sample_time

    def reset(self):
        self.previous = 0.0

    def step(self, state, reference):
        target = np.zeros(len(state))
        target[0] = (reference - self.model.operating_state[0]) / self.model.state_scale[0]
        self.previous = -self.gain @ np.append(self.model.scaled(state) - target, self.previous)
        return Held(self.model.operating_current + self.model.current_scale * self.previous)


def pressure_range(response):
    pressures = np.column_stack([response.output("pressure_a"), response.output("pressure_b")])
    return pressures.min(), pressures.max()


@pytest.fixture(scope="module")
def large_step_mpc(servo, point):
    mpc = LinearMPC(servo, point, MPCSettings(limits=BACKED_OFF))
    return simulate_receding_horizon(servo, mpc, Step(LARGE_STEP[1] - LARGE_STEP[0], initial=LARGE_STEP[0]), 0.8)


@pytest.fixture(scope="module")
def large_step_lqr(servo, point):
    lqr = UnconstrainedLQR(LinearMPC(servo, point, MPCSettings(limits=BACKED_OFF)))
    return simulate_receding_horizon(servo, lqr, Step(LARGE_STEP[1] - LARGE_STEP[0], initial=LARGE_STEP[0]), 0.8)


# -- the large step: LQR violates, MPC keeps -----------------------------------------------------------

def test_unconstrained_lqr_commands_beyond_the_rated_current(large_step_lqr):
    """Same weights, no constraints: the LQR asks for 0.76 A, 15× the rated 50 mA (the valve clips it)."""
    assert np.abs(large_step_lqr.output("current")).max() > 10 * RATED_CURRENT


def test_unconstrained_lqr_drives_a_chamber_above_supply_pressure(large_step_lqr):
    """Braking with the clipped LQR current pumps the meter-out chamber to 22.7 MPa > ps = 21 MPa."""
    assert pressure_range(large_step_lqr)[1] > SUPPLY + 1.0e6


def test_mpc_keeps_the_current_limit(large_step_mpc):
    """Hard current limit: |i| ≤ 50 mA at every sample, and the limit is used (peak = 50 mA)."""
    peak = np.abs(large_step_mpc.output("current")).max()
    assert peak <= RATED_CURRENT + CURRENT_TOLERANCE
    assert peak == pytest.approx(RATED_CURRENT, abs=1e-6)


def test_mpc_keeps_both_chamber_pressures_inside_tank_and_supply(large_step_mpc):
    """Nonlinear pressures stay in (0, ps) with ≥ 0.5 MPa to spare (measured 2.56 … 20.12 MPa)."""
    low, high = pressure_range(large_step_mpc)
    assert low > 0.5e6 and high < SUPPLY - 0.5e6


def test_mpc_never_softens_a_constraint_in_the_large_step(large_step_mpc):
    """Every sample's QP met the pressure and stroke limits as hard constraints (no slack above tolerance)."""
    assert not any(step.softened for step in large_step_mpc.steps)


def test_mpc_settles_on_the_large_step(large_step_mpc):
    """2 % settling within 0.4 s (velocity-limited move of 0.4 m at 1.3 m/s), overshoot below 2 %."""
    metrics = large_step_mpc.step_metrics(*LARGE_STEP)
    assert metrics.settling_time < 0.4
    assert metrics.overshoot < 0.02


@pytest.mark.parametrize("horizon", [10, 35, 40, 60, 100])
def test_every_horizon_solves_the_start_of_the_large_step(servo, point, horizon):
    """The exact active-set QP solves the saturated start of the 0.4 m step at every horizon up to 100 (OSQP, used
    before, stalled at the first sample for N = 35, 40 and 60), keeping the current limit and the pressures."""
    mpc = LinearMPC(servo, point, MPCSettings(horizon=horizon, limits=BACKED_OFF))
    run = simulate_receding_horizon(servo, mpc, Step(LARGE_STEP[1] - LARGE_STEP[0], initial=LARGE_STEP[0]), 0.1)
    assert {step.status for step in run.steps} == {"solved"}
    assert np.abs(run.output("current")).max() <= RATED_CURRENT + CURRENT_TOLERANCE
    assert np.abs(run.output("current")).max() >= 0.99 * RATED_CURRENT  # the start is saturated: constraints bind
    low, high = pressure_range(run)
    assert 0 < low and high < SUPPLY


def test_receding_horizon_response_is_a_time_response(large_step_mpc):
    """The run is a TimeResponse with one step result per sample (401 samples of 2 ms)."""
    assert isinstance(large_step_mpc, TimeResponse) and isinstance(large_step_mpc, RecedingHorizonResponse)
    assert len(large_step_mpc.steps) == large_step_mpc.time.size == 401
    assert np.all(large_step_mpc.solve_times > 0)


# -- unconstrained behaviour and exactness of the QP -----------------------------------------------------

def test_mpc_equals_the_lqr_when_no_constraint_is_active(servo, point):
    """A 1 mm step: the first MPC current is the dlqr current to 1e-3 of the rated current (eps 1e-3)."""
    mpc = LinearMPC(servo, point)
    lqr = UnconstrainedLQR(mpc)
    lqr.reset()
    expected = lqr.step(point.state, 0.501).current
    assert mpc.step(point.state, 0.501).current == pytest.approx(expected, abs=1e-3 * RATED_CURRENT)


def test_soft_and_hard_constraints_agree_where_the_hard_problem_is_feasible(servo, point):
    """Exact L1 penalty: from rest at 0.3 m towards 0.7 m both give the same first current (1e-3 of rated)."""
    start = servo.operating_point(position=0.3).state
    soft = LinearMPC(servo, point, MPCSettings(limits=BACKED_OFF)).step(start, 0.7)
    hard = LinearMPC(servo, point, MPCSettings(limits=BACKED_OFF, soft_constraints=False)).step(start, 0.7)
    assert soft.softened == ()
    assert soft.current == pytest.approx(hard.current, abs=1e-3 * RATED_CURRENT)


# -- offset-free tracking ----------------------------------------------------------------------------------

def test_mpc_is_offset_free_under_a_constant_load(servo, point):
    """5 kN load, unknown to the model (designed at 0 N): final error below 1 µm after 1 s (measured ~1e-13 m)."""
    mpc = LinearMPC(servo, point)
    response = simulate_receding_horizon(servo, mpc, Step(0.1, initial=0.5), 1.0, load_force=Constant(5000.0),
                                         initial=point)
    assert abs(response.step_metrics(0.5, 0.6).steady_state_error) < 1e-6


def test_lqr_without_disturbance_estimate_has_an_offset_under_the_same_load(servo, point):
    """The same load gives the plain LQR a 1.4 mm offset: the disturbance estimate is what removes it."""
    lqr = UnconstrainedLQR(LinearMPC(servo, point))
    response = simulate_receding_horizon(servo, lqr, Step(0.1, initial=0.5), 1.0, load_force=Constant(5000.0),
                                         initial=point)
    assert abs(response.step_metrics(0.5, 0.6).steady_state_error) > 1e-3


# -- bad input ------------------------------------------------------------------------------------------------

@pytest.mark.parametrize("limits, name", [
    (MPCLimits(pressure=(15e6, 5e6)), "limits.pressure"),         # low > high
    (MPCLimits(current=(0.02, 0.02)), "limits.current"),          # empty interval
    (MPCLimits(pressure=(0.0, 30e6)), "limits.pressure"),         # above the supply pressure
    (MPCLimits(position=(-0.1, 0.9)), "limits.position"),         # outside the stroke
    (MPCLimits(position=(0.6, 0.9)), "point"),                    # design point outside the limits
])
def test_contradictory_or_impossible_limits_raise_at_construction(servo, point, limits, name):
    with pytest.raises(ParameterError) as error:
        LinearMPC(servo, point, MPCSettings(limits=limits))
    assert error.value.name == name


@pytest.mark.parametrize("settings, name", [
    (MPCSettings(horizon=0), "horizon"),
    (MPCSettings(sample_time=0.0), "sample_time"),
    (MPCSettings(weights=MPCWeights(position=0.0)), "weights.position"),
    (MPCSettings(weights=MPCWeights(current=0.0, current_rate=0.0)), "weights.current + weights.current_rate"),
    (MPCSettings(disturbance_gain=0.0), "disturbance_gain"),
])
def test_bad_settings_raise(servo, point, settings, name):
    with pytest.raises(ParameterError) as error:
        LinearMPC(servo, point, settings)
    assert error.value.name == name


def test_reference_outside_the_position_limits_raises(servo, point):
    mpc = LinearMPC(servo, point, MPCSettings(limits=MPCLimits(position=(0.2, 0.8))))
    with pytest.raises(ParameterError, match="reference"):
        mpc.step(point.state, 0.9)


def test_state_of_the_wrong_size_or_not_finite_raises(servo, point):
    mpc = LinearMPC(servo, point)
    with pytest.raises(ParameterError, match="state"):
        mpc.step(point.state[:4], 0.5)
    with pytest.raises(ParameterError, match="state"):
        mpc.step(np.where(np.arange(5) == 2, np.nan, point.state), 0.5)


@pytest.fixture(scope="module")
def outside_stroke_limits(servo):
    """Measured position 0.15 m, below the MPC's position limits (0.2, 0.8) m."""
    return servo.operating_point(position=0.15).state


def test_initial_state_outside_hard_limits_raises(servo, point, outside_stroke_limits):
    mpc = LinearMPC(servo, point, MPCSettings(limits=MPCLimits(position=(0.2, 0.8)), soft_constraints=False))
    with pytest.raises(MPCSolveError, match="position"):
        mpc.step(outside_stroke_limits, 0.5)


def test_initial_state_outside_soft_limits_is_flagged_as_softened(servo, point, outside_stroke_limits):
    mpc = LinearMPC(servo, point, MPCSettings(limits=MPCLimits(position=(0.2, 0.8))))
    step = mpc.step(outside_stroke_limits, 0.5)
    assert step.softened == ("position",)
    assert abs(step.current) <= RATED_CURRENT + CURRENT_TOLERANCE


@pytest.fixture(scope="module")
def overrunning(servo):
    """At 0.79 m moving at 1.3 m/s towards the 0.8 m limit: no current can stop it within 10 mm."""
    state = servo.operating_point(position=0.79).state.copy()
    state[servo.state_names.index("velocity")] = 1.3  # m/s, towards the limit
    state[servo.state_names.index("spool")] = 1.0     # rated opening: full flow
    return state


def test_hard_limits_that_no_current_can_meet_raise(servo, point, overrunning):
    mpc = LinearMPC(servo, point, MPCSettings(limits=MPCLimits(position=(0.2, 0.8)), soft_constraints=False))
    with pytest.raises(MPCSolveError, match="primal infeasible"):
        mpc.step(overrunning, 0.7)


def test_soft_limits_that_no_current_can_meet_are_flagged_and_brake_fully(servo, point, overrunning):
    mpc = LinearMPC(servo, point, MPCSettings(limits=MPCLimits(position=(0.2, 0.8))))
    step = mpc.step(overrunning, 0.7)
    assert "position" in step.softened
    assert step.current == pytest.approx(-RATED_CURRENT, abs=1e-3 * RATED_CURRENT)  # eps_abs 1e-3 of rated


# -- the receding-horizon simulator against the sampled rollout -------------------------------------------

class SteppedPID:
    """A sampled ServoController run from Python: the same law as in ``simulate``'s CasADi rollout."""

    def __init__(self, servo, controller):
        self.servo, self.controller, self.sample_time = servo, controller, controller.sample_time

    def reset(self):
        self.state = np.zeros(len(self.controller.state_names))

    def step(self, state, reference):
        outputs = self.servo.outputs(state, [0.0, 0.0])
        signals = [reference if name == "reference" else outputs[self.servo.output_names.index(name)]
                   for name in self.controller.signals]
        following, current, _ = self.controller.function(self.state, signals, self.controller.parameter_vector)
        self.state = np.asarray(following).ravel()
        return Held(float(current))


def test_receding_horizon_simulation_matches_the_sampled_rollout(servo):
    """A 1 ms PID stepped from Python gives the same trajectory as ``simulate`` (relative 1e-6 of each state scale)."""
    controller = ServoController(pid=PID(kp=0.4, ki=1.0), output_limits=(-0.05, 0.05), sample_time=1e-3)
    reference = Step(0.01, initial=0.5)
    rollout = simulate(servo, controller, reference, 0.1)
    stepped = simulate_receding_horizon(servo, SteppedPID(servo, controller), reference, 0.1)
    np.testing.assert_allclose(stepped.states / servo.state_scale, rollout.states / servo.state_scale, rtol=0,
                               atol=1e-6)
    np.testing.assert_allclose(stepped.output("current"), rollout.output("current"), rtol=0, atol=1e-9)


# -- nonlinear MPC -------------------------------------------------------------------------------------------------

@pytest.fixture(scope="module")
def nmpc_step(servo, point):
    """50 mm step with the nonlinear MPC: 5 ms samples, horizon 10 (50 ms), one real-time iteration per sample."""
    nmpc = NonlinearMPC(servo, point, NMPCSettings(sample_time=5e-3, horizon=10))
    return simulate_receding_horizon(servo, nmpc, Step(0.05, initial=0.5), 0.3)


@pytest.fixture(scope="module")
def converged_nmpc_step(servo, point):
    """The same step with the NLP solved to convergence every sample (SQP with qrqp)."""
    nmpc = NonlinearMPC(servo, point, NMPCSettings(sample_time=5e-3, horizon=10, solver="sqpmethod"))
    return simulate_receding_horizon(servo, nmpc, Step(0.05, initial=0.5), 0.3)


def test_nmpc_tracks_a_step_on_the_nonlinear_plant(nmpc_step):
    """Settles within 2 % in 0.15 s (measured 0.08 s), overshoot below 2 %, final error below 0.1 mm."""
    metrics = nmpc_step.step_metrics(0.5, 0.55)
    assert metrics.settling_time < 0.15
    assert metrics.overshoot < 0.02
    assert abs(metrics.steady_state_error) < 1e-4


def test_nmpc_keeps_the_current_limit(nmpc_step):
    assert np.abs(nmpc_step.output("current")).max() <= RATED_CURRENT + CURRENT_TOLERANCE


def test_nmpc_reports_each_solve(nmpc_step, converged_nmpc_step):
    """Every sample solved (status) with a positive wall time, by the real-time iteration's QP and by SQP."""
    assert {step.status for step in nmpc_step.steps} == {"solved"}
    assert {step.status for step in converged_nmpc_step.steps} == {"Solve_Succeeded"}
    assert np.all(nmpc_step.solve_times > 0) and np.all(converged_nmpc_step.solve_times > 0)


def test_real_time_iterations_follow_the_converged_nmpc(nmpc_step, converged_nmpc_step):
    """One Gauss-Newton iteration per sample from the shifted plan tracks the fully converged NLP: positions within
    1 mm (2 % of the step; measured 0.65 mm) over the whole step, currents within 10 % of the rated current after the first sample."""
    np.testing.assert_allclose(nmpc_step.output("position"), converged_nmpc_step.output("position"), rtol=0,
                               atol=1e-3)
    # the first sample is one iteration from the cold (holding) plan: 27.5 mA against 32.5 mA converged
    np.testing.assert_allclose(nmpc_step.output("current")[1:], converged_nmpc_step.output("current")[1:], rtol=0,
                               atol=0.1 * RATED_CURRENT)
    assert nmpc_step.output("current")[0] == pytest.approx(converged_nmpc_step.output("current")[0],
                                                            abs=0.15 * RATED_CURRENT)


def test_nmpc_bad_solver_name_raises(servo, point):
    with pytest.raises(ParameterError, match="solver"):
        NonlinearMPC(servo, point, NMPCSettings(solver="snopt"))


@pytest.mark.parametrize("controller, settings, duration, factor", [
    (LinearMPC, MPCSettings(sample_time=2e-3, horizon=20, limits=BACKED_OFF), 1.5, 10),
    (NonlinearMPC, NMPCSettings(sample_time=5e-3, horizon=10, limits=BACKED_OFF), 1.0, 5),
], ids=["linear", "nonlinear"])
def test_reference_preview_cuts_the_tracking_error_of_a_sine(servo, point, controller, settings, duration, factor):
    """20 mm at 1 Hz about 0.5 m, RMS error after 0.5 s without → with the reference over the horizon: linear MPC
    (40 ms ahead) 2.76 → 0.12 mm (23×, ≥ 10× asserted); nonlinear MPC (50 ms ahead) 3.25 → 0.086 mm (38×, ≥ 5×)."""
    command = Sine(amplitude=0.02, frequency=2 * math.pi, offset=0.5, phase=-math.pi / 2)
    errors = {}
    for preview in (False, True):
        mpc = controller(servo, point, dataclasses.replace(settings, preview=preview))
        response = simulate_receding_horizon(servo, mpc, command, duration)
        errors[preview] = tracking_metrics(response, start=0.5).rms_error
    assert errors[True] < errors[False] / factor


def test_a_preview_of_the_wrong_length_raises(servo, point):
    mpc = LinearMPC(servo, point, MPCSettings(preview=True, limits=BACKED_OFF))
    with pytest.raises(ParameterError, match="preview"):
        mpc.step(point.state, 0.5, preview=np.full(5, 0.5))


def test_a_step_without_preview_plans_on_a_constant_reference(servo, point):
    """A preview-enabled MPC given no preview (after one with a far preview) plans as one without preview."""
    with_preview = LinearMPC(servo, point, MPCSettings(preview=True, limits=BACKED_OFF))
    plain = LinearMPC(servo, point, MPCSettings(limits=BACKED_OFF))
    with_preview.step(point.state, 0.5, preview=np.full(with_preview.settings.horizon, 0.6))
    with_preview.reset()
    assert with_preview.step(point.state, 0.52).current == pytest.approx(plain.step(point.state, 0.52).current,
                                                                          abs=1e-9)
