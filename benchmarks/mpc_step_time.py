"""Per-step time of the linear MPC (exact dual active set, built once, warm-started) against cvxpy on the same QP.

Run ``python benchmarks/mpc_step_time.py``. The plant is the linearized Appendix-1 servo with a
first-order valve (5 states: position, velocity, both chamber pressures, spool), horizon 20,
sample time 2 ms, the default weights and pressure limits backed off to (1, 20) MPa.

1. The closed-loop trajectory: ``LinearMPC`` on the NONLINEAR servo for a 0.3 → 0.7 m step
   (0.6 s, 301 samples), by :func:`~workbench.analysis.receding_horizon.simulate_receding_horizon`.
2. The same trajectory replayed through a fresh ``LinearMPC`` (timed: ``step()`` wall time, which
   includes the observer, the target, the QP data, the active-set solve and the shifted warm
   start; the QP's own solve time is printed too), then, in separate passes over the same samples
   with the same disturbance estimate, target and previous current, through cvxpy (timed:
   parameter assignment and ``Problem.solve``).
3. cvxpy baselines, both what a user would write — the standard sparse formulation (states as
   variables, dynamics as equality constraints, the same soft constraints, L1 penalty and LQR
   terminal cost), solved by OSQP at ``OSQP_OPTIONS``: cvxpy's own defaults for OSQP (eps_abs = eps_rel =
   1e-5, polishing), with the iteration limit raised from 10 000 to 20 000:
   * *parameters*: a DPP problem built once with ``cp.Parameter`` for the measured state,
     disturbance, target and previous current, re-solved each step (``warm_start=True``);
   * *re-created*: the problem built anew each step around numeric data (first 60 samples only).
   The first control moves of both are compared with an interior-point solve (cvxpy + Clarabel) of
   the same QP: the two formulations pose the same problem while no soft constraint is relaxed (the
   workbench slacks carry a curvature without slope at zero); the difference is the solver's accuracy.
4. Nonlinear MPC (multiple shooting, RK4): per-step time on a 50 mm step, horizon 20 at 5 ms, with one
   real-time iteration per sample (the default) and with the NLP converged by SQP with qrqp, and the
   largest position difference of the two closed loops.
"""

from __future__ import annotations

import time

import cvxpy as cp
import numpy as np

from workbench.analysis.receding_horizon import simulate_receding_horizon
from workbench.analysis.references import Step
from workbench.controllers.mpc import LinearMPC, MPCLimits, MPCSettings
from workbench.controllers.nonlinear_mpc import NMPCSettings, NonlinearMPC
from workbench.errors import MPCSolveError
from workbench.plants import FirstOrderValve, Fluid, FourWayValve, MassLoad, SymmetricCylinder, ValveControlledServo

SERVO = ValveControlledServo(
    valve=FourWayValve(rated_flow=0.0015, rated_current=0.05, centre_leakage=1.2e-11,
                       dynamics=FirstOrderValve(bandwidth=200.0)),
    actuator=SymmetricCylinder(piston_area=0.002, stroke=1.0), load=MassLoad(mass=900.0),
    fluid=Fluid(bulk_modulus=1.0e9), supply_pressure=21e6, transducer_gain=10.0)
POINT = SERVO.operating_point(position=0.5)
SETTINGS = MPCSettings(sample_time=2e-3, horizon=20, limits=MPCLimits(pressure=(1.0e6, 20.0e6)))
REFERENCE = Step(0.4, initial=0.3)
DURATION = 0.6
RECREATED_SAMPLES = 60
#: OSQP's settings for the cvxpy baselines (cvxpy's defaults, a larger iteration limit)
OSQP_OPTIONS = {"eps_abs": 1e-5, "eps_rel": 1e-5, "max_iter": 20000}


class CvxpyMPC:
    """The same QP in the sparse form a cvxpy user writes; parameters, or data baked in when re-created."""

    def __init__(self, mpc: LinearMPC, parametric: bool = True):
        model, settings = mpc.model, mpc.settings
        self.mpc, self.parametric = mpc, parametric
        self.n, self.horizon = len(model.state_names), settings.horizon
        self.soft = [model.state_names.index(name) for name in mpc.state_limits]
        scale, origin = model.state_scale[self.soft], model.operating_state[self.soft]
        limits = np.array(list(mpc.state_limits.values()))
        self.low, self.high = (limits[:, 0] - origin) / scale, (limits[:, 1] - origin) / scale
        self.current = (np.asarray(mpc.current_limits) - model.operating_current) / model.current_scale
        values, vectors = np.linalg.eigh(model.lqr(settings.weights)[1])
        self.terminal_root = np.sqrt(np.clip(values, 0.0, None))[:, None] * vectors.T  # Pᵀ = RᵀR, keeps DPP
        if parametric:
            self.parameters = [cp.Parameter(self.n), cp.Parameter(self.n), cp.Parameter(self.n), cp.Parameter(),
                               cp.Parameter()]
            self.problem, self.first = self._problem(*self.parameters)

    def _problem(self, measured, disturbance, target_state, target_current, previous):
        model, weights, horizon = self.mpc.model, self.mpc.settings.weights, self.horizon
        states, currents, slack = cp.Variable((self.n, horizon + 1)), cp.Variable(horizon), cp.Variable(len(self.soft))
        position = model.position_index
        cost = weights.position * cp.sum_squares(states[position, 1:horizon] - target_state[position])
        cost += weights.current * cp.sum_squares(currents - target_current)
        cost += weights.current_rate * (cp.square(currents[0] - previous) + cp.sum_squares(cp.diff(currents)))
        tail = cp.hstack([states[:, horizon] - target_state, currents[horizon - 1] - target_current])
        cost += cp.sum_squares(self.terminal_root @ tail) + self.mpc.settings.soft_penalty * cp.sum(slack)
        constraints = [states[:, 0] == measured, slack >= 0, currents >= self.current[0], currents <= self.current[1]]
        for k in range(horizon):
            constraints.append(states[:, k + 1] == model.state_matrix @ states[:, k]
                               + model.input_matrix * currents[k] + disturbance)
            constraints += [states[self.soft, k + 1] + slack >= self.low, states[self.soft, k + 1] - slack <= self.high]
        return cp.Problem(cp.Minimize(cost), constraints), currents

    def solve(self, measured, disturbance, target_state, target_current, previous, solver=cp.OSQP) -> float:
        """First current (scaled) of the QP for these data; OSQP at :data:`OSQP_OPTIONS` unless ``solver``."""
        options = OSQP_OPTIONS if solver == cp.OSQP else {}
        if self.parametric:
            for parameter, value in zip(self.parameters, (measured, disturbance, target_state, target_current,
                                                           previous)):
                parameter.value = value
            self.problem.solve(solver=solver, warm_start=True, **options)
            return float(self.first.value[0])
        problem, first = self._problem(measured, disturbance, target_state, target_current, previous)
        problem.solve(solver=solver, **options)
        return float(first.value[0])


def statistics(times) -> str:
    times = np.asarray(times) * 1e3
    return (f"median {np.median(times):8.3f} ms   p95 {np.percentile(times, 95):8.3f} ms   "
            f"p99 {np.percentile(times, 99):8.3f} ms")


def workbench_pass(states, references):
    """Time ``LinearMPC.step`` along the trajectory; keep what cvxpy needs to pose the same QP."""
    mpc = LinearMPC(SERVO, POINT, SETTINGS)
    model = mpc.model
    mpc.step(states[0], references[0])  # warm-up of the code paths (not timed), then a fresh run
    mpc.reset()
    times, solves, iterations, moves, data = [], [], [], [], []
    previous = 0.0
    for state, reference in zip(states, references):
        start = time.perf_counter()
        result = mpc.step(state, reference)
        times.append(time.perf_counter() - start)
        solves.append(result.solve_time)
        iterations.append(result.iterations)
        target_state, target_current = mpc.target(reference)
        data.append((model.scaled(state), mpc.disturbance, model.scaled(target_state),
                     (target_current - model.operating_current) / model.current_scale, previous))
        previous = (result.current - model.operating_current) / model.current_scale
        moves.append(previous)
    return mpc, times, solves, iterations, np.array(moves), data


def cvxpy_pass(baseline: CvxpyMPC, data, solver=cp.OSQP):
    times, moves = [], []
    for sample in data:
        start = time.perf_counter()
        moves.append(min(max(baseline.solve(*sample, solver=solver), baseline.current[0]), baseline.current[1]))
        times.append(time.perf_counter() - start)
    return times, np.array(moves)


def main() -> None:
    closed_loop = simulate_receding_horizon(SERVO, LinearMPC(SERVO, POINT, SETTINGS), REFERENCE, DURATION)
    states, references = closed_loop.states, closed_loop.reference
    mpc, ours, qp_times, iterations, moves, data = workbench_pass(states, references)
    theirs, their_moves = cvxpy_pass(CvxpyMPC(mpc), data)
    rebuilt, _ = cvxpy_pass(CvxpyMPC(mpc, parametric=False), data[:RECREATED_SAMPLES])
    _, exact_moves = cvxpy_pass(CvxpyMPC(mpc), data, solver=cp.CLARABEL)
    moving = np.abs(closed_loop.output("velocity")) > 0.01  # m/s

    print(f"linear MPC, linearized Appendix-1 servo ({len(mpc.model.state_names)} states), horizon "
          f"{SETTINGS.horizon}, Ts {SETTINGS.sample_time * 1e3:g} ms, {len(states)} samples of a 0.3 -> 0.7 m step "
          f"(closed loop on the nonlinear servo; {moving.sum()} samples moving, {(~moving).sum()} holding)")
    print(f"  workbench LinearMPC.step (condensed, exact active set, warm):  {statistics(ours)}")
    print(f"    moving / holding samples:                          {statistics(np.array(ours)[moving])}  /  "
          f"{statistics(np.array(ours)[~moving])}")
    print(f"    of which the QP solve:                             {statistics(qp_times)}"
          f"   active-set changes median {np.median(iterations):.0f}, p95 {np.percentile(iterations, 95):.0f}")
    print(f"  cvxpy {cp.__version__} + OSQP (eps {OSQP_OPTIONS['eps_abs']:g}), Parameters (DPP), warm_start: "
          f"{statistics(theirs)}")
    print(f"  cvxpy + OSQP, problem re-created each step ({RECREATED_SAMPLES} samples): {statistics(rebuilt)}")
    print(f"  speed-up of the median step: {np.median(theirs) / np.median(ours):6.0f}x over cvxpy with Parameters, "
          f"{np.median(rebuilt) / np.median(ours[:RECREATED_SAMPLES]):6.0f}x over cvxpy re-created (same samples)")
    print(f"  speed-up of the p95 step:    {np.percentile(theirs, 95) / np.percentile(ours, 95):6.0f}x over cvxpy "
          "with Parameters")
    print(f"  first move vs an interior-point solve (cvxpy + Clarabel) of the same QP, max |difference| in rated "
          f"current (median / max): workbench {np.median(np.abs(moves - exact_moves)):.1e} / "
          f"{np.abs(moves - exact_moves).max():.1e}, cvxpy + OSQP {np.median(np.abs(their_moves - exact_moves)):.1e}"
          f" / {np.abs(their_moves - exact_moves).max():.1e}")

    print("  horizons 10 … 100, the same step on the nonlinear servo (every sample a solve of the exact QP):")
    for horizon in range(10, 101, 10):
        settings = MPCSettings(sample_time=2e-3, horizon=horizon, limits=SETTINGS.limits)
        try:
            run = simulate_receding_horizon(SERVO, LinearMPC(SERVO, POINT, settings), REFERENCE, DURATION)
        except MPCSolveError as error:
            print(f"    N = {horizon:3d}: FAILED ({error})")
            continue
        solved = sum(step.status == "solved" for step in run.steps)
        print(f"    N = {horizon:3d}: {solved}/{len(run.steps)} solved, QP {statistics(run.solve_times)}")

    runs = {}
    for solver in ("rti", "sqpmethod"):
        nmpc = NonlinearMPC(SERVO, POINT, NMPCSettings(sample_time=5e-3, horizon=20, solver=solver))
        runs[solver] = run = simulate_receding_horizon(SERVO, nmpc, Step(0.05, initial=0.5), 0.3)
        print(f"nonlinear MPC ({solver}; multiple shooting, RK4 x{nmpc.settings.substeps}), horizon "
              f"{nmpc.settings.horizon}, Ts {nmpc.sample_time * 1e3:g} ms, {len(run.steps)} samples of a 50 mm "
              f"step: {statistics(run.solve_times)}")
    gap = np.abs(runs["rti"].output("position") - runs["sqpmethod"].output("position")).max()
    print(f"  speed-up of the median step: {np.median(runs['sqpmethod'].solve_times) / np.median(runs['rti'].solve_times):.0f}x;"
          f" largest position difference of the two closed loops {gap * 1e3:.2f} mm")


if __name__ == "__main__":
    main()
