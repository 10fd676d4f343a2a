"""Running a design: size, tune or analyse, certify, and assemble the results (no terminal, no argv)."""

from __future__ import annotations

import dataclasses
from typing import Callable

from workbench.design import Design, MonteCarloSettings
from workbench.errors import WorkbenchError
from workbench.results import build_results
from workbench.tuning.casadi_tuner import CasadiTuner
from workbench.tuning.problem import TuningProblem
from workbench.tuning.studies import MonteCarloResult, monte_carlo


def _sampler(design: Design, settings: MonteCarloSettings):
    def sample(rng):
        servo = design.servo
        if settings.bulk_modulus is not None:
            fluid = dataclasses.replace(servo.fluid, bulk_modulus=rng.uniform(*settings.bulk_modulus))
            servo = dataclasses.replace(servo, fluid=fluid)
        if settings.mass is not None:
            servo = dataclasses.replace(servo, load=dataclasses.replace(servo.load, mass=rng.uniform(*settings.mass)))
        if settings.centre_leakage is not None:
            valve = dataclasses.replace(servo.valve, centre_leakage=rng.uniform(*settings.centre_leakage))
            servo = dataclasses.replace(servo, valve=valve)
        return servo
    return sample


def run_design(design: Design, tune: bool, progress: Callable[[str], None] = lambda message: None) -> dict:
    """Tune (or analyse with the given gains), certify every spec in every scenario, build the results.

    Returns
    -------
    dict
        The results dictionary; ``results["passed"]`` tells whether every hard spec was met.
    """
    problem: TuningProblem = design.problem()
    log = [f"design {design.name}: {len(problem.scenarios)} scenario(s), {len(design.specs)} spec(s)"]
    tuning = None
    if tune:
        tunable = [p.name for p in design.controller.parameters if p.tunable]
        progress(f"tuning {', '.join(tunable)} over {len(problem.scenarios)} scenario(s)"
                 + (f" with {design.tuner.multistart} extra starts" if design.tuner.multistart else ""))
        tuning = CasadiTuner(max_retries=design.tuner.max_retries).tune(problem)
        controller = design.controller.with_values(tuning.values)
        verdicts = tuning.verdicts
        log.append(f"tuner: {tuning.message}; {tuning.iterations} IPOPT iterations, {tuning.retries} retries, "
                   f"{tuning.wall_time_s:.2f} s")
        log.extend(f"tuned {name} = {value:.6g}" for name, value in tuning.values.items())
    else:
        controller = design.controller
    progress("certifying the design in every scenario" if not tune else "analysing every scenario")
    evidences = problem.evidences(controller)
    if not tune:
        verdicts = problem.certify(controller, evidences)
    analyses = [evidence.analysis for evidence in evidences]
    # the report's nonlinear step is the certificate's when a time-domain spec asked for it
    step = evidences[0].response or problem.scenarios[0].evidence(controller, simulate_step=True).response
    study: MonteCarloResult | None = None
    if design.monte_carlo is not None:
        progress(f"Monte Carlo check over {design.monte_carlo.draws} random plants")
        try:
            study = monte_carlo(problem, controller.values(), _sampler(design, design.monte_carlo),
                                positions=design.positions, draws=design.monte_carlo.draws,
                                seed=design.monte_carlo.seed)
        except WorkbenchError as error:
            log.append(f"Monte Carlo check stopped: {error}")
        else:
            log.append(f"Monte Carlo: {study.passed}/{study.draws} draws pass every hard spec")
    comparison = None
    if design.comparison is not None:
        from workbench.comparison_run import run_comparison
        progress(f"comparing {len(design.comparison.controllers)} controller(s) with the design on the nonlinear plant")
        comparison = run_comparison(design, controller, problem.scenarios[0].point)
        log.extend(f"comparison {o.case}: {o.contender} RMS error {o.rms_error:.3g} m, peak current "
                   f"{o.peak_current:.3g} A" for o in comparison.outcomes)
    progress("simulating the nonlinear step response and assembling the results")
    failed = [f"{v.kind} @ {v.scenario}" for v in verdicts if v.hard and not v.passed]
    log.append("every hard spec certified met" if not failed else f"hard specs failed: {', '.join(failed)}")
    return build_results(design, controller, verdicts, problem.scenarios, analyses, step, tuning, study, log,
                         comparison)
