"""CasADi tuner against a derivative-free baseline on the same problems, in the same run.

Run ``python benchmarks/tuner_vs_derivative_free.py``. The baseline is what a user would write
with scipy and python-control: Nelder–Mead in log-parameter space on the same objective with a
quadratic penalty on the hard specs, margins from ``control.stability_margins``. Both results are
then certified by the same exact analysis; a design counts only if every hard spec is certified
met. Each tool is timed after one untimed warm-up run (median of the repeats). Problems:

(a) P gain + acceleration feedback on the Appendix-1 servo with a first-order valve
    (ωv = 200 rad/s): Am ≥ 6 dB, φm ≥ 45° hard, maximise Kv;
(b) PID + velocity feed-forward over 5 stroke positions of an asymmetric cylinder: Am ≥ 6 dB,
    φm ≥ 45° hard at every position, minimise the summed unit-step ISE of the linear loops (the
    tuner by Parseval on the frequency response, the baseline by simulating 3 s; both designs are
    scored by the same 3 s simulation).
"""

from __future__ import annotations

import math
import time

import control
import numpy as np
from scipy.optimize import minimize

from workbench.analysis import velocity_constant
from workbench.analysis.closed_loop import connect
from workbench.controllers import PID, AccelerationFeedback, ServoController, VelocityFeedForward
from workbench.plants import (
    AsymmetricCylinder, FirstOrderValve, Fluid, FourWayValve, MassLoad, SymmetricCylinder, ValveControlledServo,
)
from workbench.specs import GainMarginSpec, PhaseMarginSpec
from workbench.tuning import CasadiTuner, Objective, Scenario, TuningProblem

SPECS = (GainMarginSpec(limit=6.0), PhaseMarginSpec(limit=45.0))


def problem_a() -> TuningProblem:
    servo = ValveControlledServo(
        valve=FourWayValve(rated_flow=0.0015, rated_current=0.05, centre_leakage=1.2e-11,
                           dynamics=FirstOrderValve(bandwidth=200.0)),
        actuator=SymmetricCylinder(piston_area=0.002, stroke=1.0), load=MassLoad(mass=900.0),
        fluid=Fluid(bulk_modulus=1.0e9), supply_pressure=21e6, transducer_gain=10.0)
    controller = ServoController(pid=PID(kp=0.2, bounds={"kp": (0.01, 100.0)}),
                                 feedbacks=(AccelerationFeedback(gain=1e-4, bounds={"gain": (1e-6, 1e-1)}),))
    return TuningProblem(controller=controller, scenarios=(Scenario.at(servo, 0.5),), specs=SPECS)


def problem_b() -> TuningProblem:
    servo = ValveControlledServo(
        valve=FourWayValve(rated_flow=0.002, rated_current=0.05, centre_leakage=1.0e-11,
                           dynamics=FirstOrderValve(bandwidth=300.0)),
        actuator=AsymmetricCylinder(piston_area=0.003, area_ratio=0.5, stroke=1.0, line_volume_a=1.5e-3,
                                    line_volume_b=1e-4),
        load=MassLoad(mass=900.0), fluid=Fluid(bulk_modulus=1.0e9), supply_pressure=21e6, transducer_gain=10.0)
    controller = ServoController(
        pid=PID(kp=0.2, ki=0.2, kd=1e-3, derivative_filter_time=2e-3,
                bounds={"kp": (0.01, 10.0), "ki": (0.01, 20.0), "kd": (1e-5, 0.1)}),
        feedforward=(VelocityFeedForward(gain=0.01, bounds={"gain": (1e-4, 1.0)}),))
    return TuningProblem(controller=controller, scenarios=tuple(Scenario.at(servo, x) for x in (0.1, 0.3, 0.5, 0.7, 0.9)),
                         specs=SPECS, objective=Objective(kind="tracking_error", horizon=3.0))


def baseline(problem: TuningProblem):
    """Nelder–Mead on objective + 1e3·Σ(normalized violation)², margins by python-control.

    The penalty acts on limits backed off by 1 % so that the penalised optimum lands feasible.
    """
    tunable = [p for p in problem.controller.parameters if p.tunable]
    plants = [scenario.linear_plant() for scenario in problem.scenarios]
    times = np.linspace(0.0, problem.objective.horizon, 601)
    backed_off = {spec.kind: 1.01 * spec.limit for spec in problem.specs}

    def design(z):
        values = {p.name: float(np.clip(math.exp(v), p.lower, p.upper)) for p, v in zip(tunable, z)}
        return problem.controller.with_values(values)

    def cost(z):
        controller = design(z)
        penalty, terms = 0.0, []
        for plant in plants:
            loop = connect(plant, controller)
            gm, pm, *_ = control.stability_margins(loop.open_loop)
            gm_db = 20 * math.log10(gm) if np.isfinite(gm) and gm > 0 else 1e3
            penalty += (max(0.0, backed_off["gain_margin"] / max(gm_db, 1e-6) - 1.0) ** 2
                        + max(0.0, backed_off["phase_margin"] / max(pm, 1e-6) - 1.0) ** 2)
            if not np.all(loop.system.poles().real < 0):
                penalty += 10.0
            terms.append(scenario_objective(problem, loop, times))
        objective = combined(problem, terms)
        objective = -objective if problem.objective.kind == "loop_gain" else objective
        return objective + 1e3 * penalty * (abs(objective) + 1.0)

    start = np.log([p.value for p in tunable])
    result = minimize(cost, start, method="Nelder-Mead", options={"maxiter": 2000, "xatol": 1e-6, "fatol": 1e-9})
    controller = design(result.x)
    return controller, result.nfev


def scenario_objective(problem: TuningProblem, loop, times: np.ndarray) -> float:
    """One scenario's term: K_v of the position loop, or the unit-step ISE simulated on ``times``."""
    if problem.objective.kind == "loop_gain":
        return velocity_constant(loop.broken_at("position_feedback"))
    step = control.forced_response(loop.channel("position", "reference"), T=times, U=np.ones_like(times))
    return float(np.sum((1.0 - step.outputs) ** 2) * times[1])


def combined(problem: TuningProblem, terms: list[float]) -> float:
    """The worst K_v over the scenarios, or the summed ISE."""
    return min(terms) if problem.objective.kind == "loop_gain" else sum(terms)


def objective_of(problem: TuningProblem, controller) -> float:
    """The objective measured identically for both designs (K_v worst case, or summed ISE on 6001 samples)."""
    times = np.linspace(0.0, problem.objective.horizon, 6001)
    return combined(problem, [scenario_objective(problem, connect(scenario.linear_plant(), controller), times)
                              for scenario in problem.scenarios])


def timed(function, repeats: int):
    """The result of ``function()`` and its median wall time over ``repeats`` calls after one untimed warm-up
    (plugin loading, caches), s."""
    result = function()
    times = []
    for _ in range(repeats):
        start = time.perf_counter()
        result = function()
        times.append(time.perf_counter() - start)
    return result, float(np.median(times))


def run(name: str, problem: TuningProblem, repeats: int) -> None:
    result, ours = timed(lambda: CasadiTuner().tune(problem), repeats)
    ours_controller = problem.controller.with_values(result.values)
    (theirs_controller, evaluations), theirs = timed(lambda: baseline(problem), repeats)
    feasible = {label: all(v.passed for v in problem.certify(c) if v.hard)
                for label, c in (("casadi", ours_controller), ("nelder-mead", theirs_controller))}
    better = "max" if problem.objective.kind == "loop_gain" else "min"
    print(f"({name}) objective ({better}): CasADi {objective_of(problem, ours_controller):.5g} in {ours:.3f} s "
          f"(certified feasible: {feasible['casadi']}); Nelder-Mead {objective_of(problem, theirs_controller):.5g} "
          f"in {theirs:.3f} s, {evaluations} evaluations (certified feasible: {feasible['nelder-mead']}); "
          f"speed ratio {theirs / ours:.1f}x (median of {repeats} after a warm-up)")


if __name__ == "__main__":
    run("a", problem_a(), repeats=9)
    run("b", problem_b(), repeats=1)
