"""Running a design: size, tune or analyse, certify, and assemble the results (no terminal, no argv)."""

from __future__ import annotations

import dataclasses
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path

from workbench.controllers import ServoController
from workbench.design import Design, MonteCarloSettings
from workbench.errors import ImplausibleResultError, ParameterError, WorkbenchError
from workbench.plausibility import implausible_numbers
from workbench.results import build_results
from workbench.serialization import finite_json
from workbench.tuning.casadi_tuner import CasadiTuner
from workbench.tuning.distributions import with_values
from workbench.tuning.problem import Scenario, TuningProblem, TuningResult
from workbench.tuning.studies import MonteCarloResult, monte_carlo, tradeoff

#: robust tuning: re-tune at most this often, adding at most this many failing training draws each time
ROBUST_ROUNDS = 6
ROBUST_DRAWS_PER_ROUND = 3


def with_parameters(design: Design, parameters: dict):
    """The design's servo with drawn ``parameters`` (SI), by servo path (``"fluid.bulk_modulus"``) or by the short
    names of the ``[monte_carlo]`` ranges (``bulk_modulus``, ``mass``, ``centre_leakage``)."""
    return with_values(design.servo, {MonteCarloSettings.PATHS.get(name, name): value
                                      for name, value in parameters.items()})


def _sampler(design: Design, settings: MonteCarloSettings):
    """``rng -> (servo, parameters)``: each ranged parameter drawn uniformly, then each of the study's
    distributions."""
    def sample(rng):
        parameters = {name: float(rng.uniform(*getattr(settings, name))) for name in settings.PARAMETERS
                      if getattr(settings, name) is not None}
        parameters.update({spread.path: spread.draw(rng) for spread in settings.distributions})
        return with_parameters(design, parameters), parameters
    return sample


@dataclass(frozen=True)
class RobustTuning:
    """How a robust tune went: the fresh-draw pass rate of the nominal design, and the draws added.

    Attributes
    ----------
    before : MonteCarloResult
        The nominal design checked on the study's (fresh) draws.
    rounds : int
        Re-tunes after the nominal one.
    added : tuple of dict
        The training draws designed against (their parameters), in the order they were added.
    training_pass_rate : float
        The final design's pass rate on the training draws.
    message : str
    """

    before: MonteCarloResult
    rounds: int
    added: tuple[dict, ...]
    training_pass_rate: float
    message: str


def robust_tune(design: Design, problem: TuningProblem, tuner: CasadiTuner, nominal: TuningResult,
                progress: Callable[[str], None]) -> tuple[TuningProblem, TuningResult, RobustTuning]:
    """Tune against the sampled worst case of the Monte Carlo set (the scenario approach).

    The training draws (``training_draws``, seeded apart from the study's) are certified; the worst
    failing ones (at most :data:`ROBUST_DRAWS_PER_ROUND`) join the problem as scenarios at every
    operating position and the design is re-tuned from the last one, until the training pass rate
    reaches ``required_pass_rate``, a re-tune is infeasible (the last feasible design is kept) or
    :data:`ROBUST_ROUNDS` are used. The verdict then comes from the study's fresh draws, never the
    training draws.
    """
    settings = design.monte_carlo
    sample = _sampler(design, settings)
    before = monte_carlo(problem, nominal.values, sample, positions=design.positions, draws=settings.draws,
                         seed=settings.seed, required_pass_rate=settings.required_pass_rate)
    result, added, retunes = nominal, [], 0
    message = "the nominal design already meets the pass rate on the training draws"
    for round_ in range(ROBUST_ROUNDS + 1):
        training = monte_carlo(problem, result.values, sample, positions=design.positions,
                               draws=settings.training_draws, seed=settings.seed + 1,
                               required_pass_rate=settings.required_pass_rate)
        if training.meets_requirement:
            message = message if round_ == 0 else f"meets the pass rate on the training draws after {round_} re-tune(s)"
            break
        if round_ == ROBUST_ROUNDS:
            message = f"stopped after {ROBUST_ROUNDS} re-tunes; the training pass rate is {training.pass_rate:.0%}"
            break
        failing = sorted((d for d in training.outcomes if not d.passed), key=lambda d: -d.normalized)
        chosen = failing[:ROBUST_DRAWS_PER_ROUND]
        scenarios = tuple(Scenario.at(with_parameters(design, draw.parameters), x, design.load_force,
                                      name=f"training draw {draw.index} at x = {x:g} m", step=design.step,
                                      duration=design.duration)
                          for draw in chosen for x in design.positions)
        candidate = dataclasses.replace(problem, scenarios=problem.scenarios + scenarios,
                                        controller=problem.controller.with_values(result.values))
        progress(f"robust tuning round {round_ + 1}: designing against {len(chosen)} more training draw(s)")
        retuned = tuner.tune(candidate)
        if not retuned.success:
            message = (f"re-tuning against training draw {chosen[0].index} is infeasible "
                       f"({', '.join(retuned.conflicting) or retuned.message}); the last feasible design is kept")
            break
        problem, result, retunes = candidate, retuned, retunes + 1
        added.extend(draw.parameters for draw in chosen)
    return problem, result, RobustTuning(before=before, rounds=retunes, added=tuple(added),
                                         training_pass_rate=training.pass_rate, message=message)


def run_design(design: Design, tune: bool, progress: Callable[[str], None] = lambda message: None,
               advice: bool = True) -> dict:
    """Tune (or analyse with the given gains), certify every spec in every scenario, build the results; with
    ``advice``, a design that fails a hard spec gets its remedies tried (:mod:`workbench.advice`).

    Returns
    -------
    dict
        The results dictionary; ``results["passed"]`` is true only if every hard spec was met in every
        scenario at every loop point and the Monte Carlo check (if any) reached its required pass rate.
    """
    problem: TuningProblem = design.problem()
    log = [f"design {design.name}: {len(problem.scenarios)} scenario(s), {len(design.specs)} spec(s)"]
    tuning, robust = None, None
    if tune:
        tunable = [p.name for p in design.controller.parameters if p.tunable]
        progress(f"tuning {', '.join(tunable)} over {len(problem.scenarios)} scenario(s)"
                 + (f" with {design.tuner.multistart} extra starts" if design.tuner.multistart else ""))
        tuner = CasadiTuner(max_retries=design.tuner.max_retries)
        tuning = tuner.tune(problem)
        if design.monte_carlo is not None and design.monte_carlo.robust and tuning.success:
            problem, tuning, robust = robust_tune(design, problem, tuner, tuning, progress)
            log.append(f"robust tuning: {robust.message}; {len(robust.added)} training draw(s) added")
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
    worst = worst_scenario(verdicts, problem.scenarios)
    # the report's nonlinear step is the certificate's when a time-domain spec asked for it
    step = None if design.servo is None else (  # an LTI plant's step is the linear one the series computes
        evidences[worst].response or problem.scenarios[worst].evidence(controller, simulate_step=True).response)
    study, study_error = None, None
    if design.monte_carlo is not None:
        progress(f"Monte Carlo check over {design.monte_carlo.draws} random plants")
        try:
            study = monte_carlo(problem, controller.values(), _sampler(design, design.monte_carlo),
                                positions=design.positions, draws=design.monte_carlo.draws,
                                seed=design.monte_carlo.seed, required_pass_rate=design.monte_carlo.required_pass_rate)
        except WorkbenchError as error:
            study_error = f"the Monte Carlo check could not be completed: {error}"
            log.append(study_error)
        else:
            log.append(f"Monte Carlo: {study.passed}/{study.draws} draws pass every hard spec "
                       f"(required {study.required_pass_rate:.0%})")
    comparison = None
    if design.comparison is not None:
        from workbench.comparison_run import run_comparison
        progress(f"comparing {len(design.comparison.controllers)} controller(s) with the design on the nonlinear plant")
        comparison = run_comparison(design, controller, problem.scenarios[0].point)
        log.extend(f"comparison {o.case}: {o.contender} RMS error {o.rms_error:.3g} m, peak current "
                   f"{o.peak_current:.3g} A" for o in comparison.outcomes)
    failed = [f"{v.kind} @ {v.scenario}" for v in verdicts if v.hard and not v.passed]
    remedies = None
    if advice and failed and isinstance(controller, ServoController) and design.servo is not None:
        from workbench.advice import advise
        remedies = advise(design, controller, problem.scenarios[0].point, progress)
        log.extend(f"advice: {r.change}: {'would pass' if r.passed else 'would still fail'} ({r.message})"
                   for r in remedies)
    progress("simulating the nonlinear step response and assembling the results")
    log.append("every hard spec certified met" if not failed else f"hard specs failed: {', '.join(failed)}")
    return build_results(design, controller, verdicts, problem.scenarios, analyses, step, tuning, study, log,
                         comparison, worst=worst, robust=robust, study_error=study_error, remedies=remedies)


def certified_results(design: Design, tune: bool, progress: Callable[[str], None] = lambda message: None,
                      advice: bool = True) -> dict:
    """:func:`run_design` as results.json holds it (JSON-safe: infinities as strings), refused if it would pass on
    a NaN or an impossible infinity (:mod:`workbench.plausibility`); otherwise those numbers join the design's own
    warnings (``results["warnings"]``).

    Raises
    ------
    ImplausibleResultError
        A passing run whose claimed numbers include such a number: nothing is certified on it.
    """
    results = finite_json(run_design(design, tune=tune, progress=progress, advice=advice))
    implausible = implausible_numbers(results)
    if implausible and results["passed"]:
        raise ImplausibleResultError(f"{design.source}: the run would pass on {implausible[0]}"
                                     f"{f' (and {len(implausible) - 1} more)' if len(implausible) > 1 else ''}; "
                                     "no verdict rests on such a number, so nothing is certified: check the "
                                     "magnitudes of the plant")
    results["warnings"] = [*design.warnings, *(f"{line} (the analysis broke down here)" for line in implausible)]
    return results


def run_and_report(design: Design, folder=None, tune: bool = True, advice: bool = True,
                   progress: Callable[[str], None] = lambda message: None) -> dict:
    """:func:`certified_results`, then the same report pair ``workbench tune`` writes: ``folder/index.html`` and
    ``folder/results.json`` (default ``reports/<design name>``), replaced as one unit. For design scripts and
    notebooks.

    Returns
    -------
    dict
        The results as written to results.json.
    """
    from workbench.report import write_report
    from workbench.report.folder import check_output_folder
    directory = Path(folder) if folder is not None else Path("reports") / design.name
    check_output_folder(directory)
    results = certified_results(design, tune, progress, advice)
    write_report(results, directory, with_results=True)
    return results


def tradeoff_front(design: Design, kind: str, limits, measure: str | None = None) -> list[dict]:
    """What the plant allows: the limit of the spec ``kind`` swept over ``limits`` (each a certified tune from the
    previous point, :func:`workbench.tuning.studies.tradeoff`), with the specs of the kind ``measure`` set aside so
    that their certified values trace the front against it.

    Returns
    -------
    list of dict
        Per limit: ``limit``, ``success`` (every remaining hard spec certified met), ``values`` (tuned parameters),
        ``K_v`` (worst scenario) and ``measured``: the worst certified value of every spec kind, ``measure``'s
        included (its spec taken as a soft, unconstrained one).
    """
    problem = design.problem()
    kinds = {spec.kind for spec in problem.specs}
    if kind not in kinds or (measure is not None and measure not in kinds):
        missing = kind if kind not in kinds else measure
        raise ParameterError("spec", missing, f"one of the design's specs {sorted(kinds)}", "tradeoff")
    swept = dataclasses.replace(problem, specs=tuple(
        dataclasses.replace(spec, hard=False) if spec.kind == measure else spec for spec in problem.specs))
    rows = []
    for point in tradeoff(swept, kind, limits):
        verdicts = point.result.verdicts
        measured = {}
        for verdict in verdicts:
            if verdict.kind not in measured or verdict.normalized > measured[verdict.kind][1]:
                measured[verdict.kind] = (verdict.value, verdict.normalized)
        controller = problem.controller.with_values(point.result.values)
        k_v = min(evidence.analysis.K_v for evidence in problem.evidences(controller))
        rows.append({"limit": point.limit, "success": point.success, "values": dict(point.result.values), "K_v": k_v,
                     "measured": {name: value for name, (value, _) in measured.items()}})
    return rows


def worst_scenario(verdicts, scenarios: tuple[Scenario, ...]) -> int:
    """Index of the scenario closest to failing (or failing most): the largest normalized hard verdict."""
    def severity(scenario: Scenario) -> float:
        return max((v.normalized for v in verdicts if v.hard and v.scenario == scenario.name), default=0.0)
    return max(range(len(scenarios)), key=lambda k: (severity(scenarios[k]), -k))
