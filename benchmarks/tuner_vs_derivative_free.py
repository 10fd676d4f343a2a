"""CasADi tuner against a derivative-free baseline on the same problems, in the same run.

Run ``python benchmarks/tuner_vs_derivative_free.py``. The baseline is what a competent user would
write with scipy and python-control: the plant linearized once into a plain ``control.StateSpace``,
each candidate's loops built from ``control.ss``/``control.tf`` objects (:func:`plain_loops`, margins at
every loop-breaking point, as the specs' default ``at = "every"`` asks), Nelder–Mead in log-parameter
space (xatol = fatol = 1e-4) on the same objective with a quadratic penalty on the hard specs, margins
from ``control.stability_margins``. Both results are then certified by the same exact analysis; a
design counts only if every hard spec is certified met, and both objectives are measured the same
way. Each tool is timed after one untimed warm-up run (median of the repeats). Problems:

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
import warnings

import control
import numpy as np
from scipy.optimize import minimize

from workbench.analysis import velocity_constant
from workbench.analysis.closed_loop import connect
from workbench.controllers import PID, AccelerationFeedback, ServoController, VelocityFeedForward
from workbench.plants import (
    AsymmetricCylinder,
    FirstOrderValve,
    Fluid,
    FourWayValve,
    MassLoad,
    SymmetricCylinder,
    ValveControlledServo,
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


def plain_plants(problem: TuningProblem) -> list[control.StateSpace]:
    """Each scenario's linear plant as a plain ``control.StateSpace`` (current → position, acceleration), built
    once before the search: what the engineer starts from."""
    return [control.ss(scenario.linear_plant()[["position", "acceleration"], "current"]) for scenario in problem.scenarios]


def plain_loops(problem: TuningProblem, plant: control.StateSpace, values: dict[str, float]):
    """One candidate's loops as a python-control user writes them: ``(loops at every breaking point, reference →
    position)``.

    (a) P + acceleration feedback, ``u = kp·(r − x) − ka·a``: broken at the valve current ``kp·Gx + ka·Ga``,
    at the position feedback ``kp·Gx`` around the inner loop ``feedback(G, [0, ka])``. (b) PID (derivative
    on the measurement, filter τ) + velocity feed-forward ``kff·s/(1 + s/ωf)``: one loop ``C·Gx``, the
    reference channel ``feedback(Gx, C)·(kp + ki/s + F)``.
    """
    s = control.tf("s")
    pid = problem.controller.pid
    kp, ki, kd = (values.get(f"{pid.name}.{k}", getattr(pid, k)) for k in ("kp", "ki", "kd"))
    gx, ga = plant[0, 0], plant[1, 0]
    if problem.controller.feedbacks:
        ka = values["acceleration_feedback.gain"]
        inner = control.feedback(plant, np.array([[0.0, ka]]))[0, 0]
        return (kp * gx + ka * ga, kp * inner), control.feedback(kp * inner, 1)
    feedforward = problem.controller.feedforward[0]
    gain = values.get(f"{feedforward.name}.gain", feedforward.gain)
    controller = control.ss(kp + ki / s + kd * s / (pid.derivative_filter_time * s + 1))
    reference = control.ss(kp + ki / s + gain * s / (1 + s / feedforward.filter_bandwidth))
    return (controller * gx,), control.feedback(gx, controller) * reference


def plain_velocity_constant(loop: control.StateSpace) -> float:
    """``K_v = lim ω→0 |jω·L(jω)|`` of a type-1 loop, read at ω = 1e-6 rad/s."""
    return float(abs(1e-6j * loop(1e-6j)))


def baseline(problem: TuningProblem):
    """Nelder–Mead (xatol = fatol = 1e-4) in log-parameter space on objective + 1e3·Σ(normalized violation)², the
    margins of every loop from ``control.stability_margins`` on plain python-control objects.

    The penalty acts on limits backed off by 1 % so that the penalised optimum lands feasible.
    """
    tunable = [p for p in problem.controller.parameters if p.tunable]
    plants = plain_plants(problem)
    times = np.linspace(0.0, problem.objective.horizon, 601)
    backed_off = {spec.kind: 1.01 * spec.limit for spec in problem.specs}

    def values_of(z):
        return {p.name: float(np.clip(math.exp(v), p.lower, p.upper)) for p, v in zip(tunable, z)}

    def cost(z):
        values = values_of(z)
        penalty, terms = 0.0, []
        for plant in plants:
            loops, tracking = plain_loops(problem, plant, values)
            for loop in loops:
                gm, pm, *_ = control.stability_margins(loop)
                gm_db = 20 * math.log10(gm) if np.isfinite(gm) and gm > 0 else 1e3
                penalty += (max(0.0, backed_off["gain_margin"] / max(gm_db, 1e-6) - 1.0) ** 2
                            + max(0.0, backed_off["phase_margin"] / max(pm, 1e-6) - 1.0) ** 2)
            if not np.all(tracking.poles().real < 0):
                penalty += 10.0
            if problem.objective.kind == "loop_gain":
                terms.append(plain_velocity_constant(loops[-1]))
            else:
                step = control.step_response(tracking, T=times)
                terms.append(float(np.sum((1.0 - step.outputs) ** 2) * times[1]))
        objective = combined(problem, terms)
        objective = -objective if problem.objective.kind == "loop_gain" else objective
        return objective + 1e3 * penalty * (abs(objective) + 1.0)

    start = np.log([p.value for p in tunable])
    result = minimize(cost, start, method="Nelder-Mead", options={"maxiter": 2000, "xatol": 1e-4, "fatol": 1e-4})
    return problem.controller.with_values(values_of(result.x)), result.nfev


def scenario_objective(problem: TuningProblem, loop, times: np.ndarray) -> float:
    """One scenario's term, measured on workbench's exact loop for both designs: K_v of the position loop, or the
    unit-step ISE simulated on ``times``."""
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
    warnings.simplefilter("ignore", RuntimeWarning)  # python-control compares NaN crossovers of loops without any
    run("a", problem_a(), repeats=5)
    run("b", problem_b(), repeats=1)
