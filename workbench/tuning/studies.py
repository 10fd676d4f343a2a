"""Studies around a tuned design: Monte Carlo robustness and requirement trade-offs."""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np
from scipy.stats import beta, spearmanr

from workbench.errors import ParameterError
from workbench.plants.servo import ValveControlledServo
from workbench.tuning.casadi_tuner import CasadiTuner
from workbench.tuning.problem import Scenario, TuningProblem, TuningResult


@dataclass(frozen=True)
class Draw:
    """One random plant of a Monte Carlo study and its certified outcome.

    Attributes
    ----------
    index : int
        0-based position in the study's draws.
    parameters : dict
        The drawn plant parameters by name (SI).
    passed : bool
        Every hard spec and closed-loop stability certified met at every position.
    failed : tuple of str
        The hard verdicts that failed, as ``"kind @ scenario"``.
    normalized : float
        The largest normalized hard verdict (≤ 1: met; the draw's distance from failing).
    """

    index: int
    parameters: dict
    passed: bool
    failed: tuple[str, ...]
    normalized: float


@dataclass(frozen=True)
class MonteCarloResult:
    """Pass rate of a fixed design over random plant draws.

    Attributes
    ----------
    draws : int
    passed : int
        Draws in which every hard spec (and closed-loop stability) was certified met.
    worst : dict
        Worst normalized value seen per spec kind.
    outcomes : tuple of Draw
        Every draw with its parameters and verdict.
    required_pass_rate : float
        The pass rate the design must reach for the study to pass.
    """

    draws: int
    passed: int
    worst: dict
    outcomes: tuple[Draw, ...] = ()
    required_pass_rate: float = 1.0
    sensitivity: dict = dataclasses.field(default_factory=dict)
    """Spearman rank correlation of each hard spec's worst normalized value over the draws (closer to failing:
    larger) with each drawn parameter: ``{kind: {parameter: ρ}}``, ρ in [−1, 1] (``None`` where a column does
    not vary; a spec that never varies, such as a stability met by every draw, is left out); empty below
    :data:`SENSITIVITY_DRAWS` draws."""

    @property
    def pass_rate(self) -> float:
        return self.passed / self.draws

    @property
    def meets_requirement(self) -> bool:
        """The pass rate reaches :attr:`required_pass_rate`."""
        return self.passed >= self.required_pass_rate * self.draws - 1e-9

    @property
    def worst_draw(self) -> Draw | None:
        """The draw with the largest normalized hard verdict (the first failing one if any fail)."""
        return max(self.outcomes, key=lambda draw: (not draw.passed, draw.normalized), default=None)

    def confidence_interval(self, level: float = 0.95) -> tuple[float, float]:
        """Clopper–Pearson (exact binomial) interval of the true pass rate at ``level``."""
        tail = (1 - level) / 2
        low = 0.0 if self.passed == 0 else float(beta.ppf(tail, self.passed, self.draws - self.passed + 1))
        high = 1.0 if self.passed == self.draws else float(beta.ppf(1 - tail, self.passed + 1, self.draws - self.passed))
        return low, high


def monte_carlo(problem: TuningProblem, values: dict,
                sample: Callable[[np.random.Generator], tuple[ValveControlledServo, dict]],
                positions: tuple[float, ...], draws: int = 100, seed: int = 0,
                required_pass_rate: float = 1.0) -> MonteCarloResult:
    """Certify the design ``values`` on ``draws`` random servos from ``sample(rng)`` at ``positions``.

    Parameters
    ----------
    problem : TuningProblem
        Supplies the controller structure and the specs (its scenarios are not used).
    values : dict
        The tuned parameter values (``TuningResult.values``).
    sample : callable
        ``rng -> (ValveControlledServo, parameters)``, e.g. bulk modulus, mass, leakage and flow gain
        drawn from their ranges, with the drawn values by name.
    positions : tuple of float
        Operating positions checked for every draw, m.
    required_pass_rate : float
        In (0, 1]: the share of draws that must pass.
    """
    if draws < 1:
        raise ParameterError("draws", draws, ">= 1", "monte_carlo")
    if not 0 < required_pass_rate <= 1:
        raise ParameterError("required_pass_rate", required_pass_rate, "in (0, 1]", "monte_carlo")
    controller = problem.controller.with_values(values)
    generator = np.random.default_rng(seed)
    worst, outcomes, measured = {}, [], []
    for index in range(draws):
        servo, parameters = sample(generator)
        scenarios = tuple(Scenario.at(servo, x) for x in positions)
        verdicts = dataclasses.replace(problem, scenarios=scenarios).certify(controller)
        hard = [v for v in verdicts if v.hard]
        outcomes.append(Draw(index=index, parameters=dict(parameters), passed=all(v.passed for v in hard),
                             failed=tuple(f"{v.kind} @ {v.scenario}" for v in hard if not v.passed),
                             normalized=max(v.normalized for v in hard)))
        by_kind = {}
        for verdict in verdicts:
            worst[verdict.kind] = max(worst.get(verdict.kind, -math.inf), verdict.normalized)
            if verdict.hard:
                by_kind[verdict.kind] = max(by_kind.get(verdict.kind, -math.inf), verdict.normalized)
        measured.append(by_kind)
    return MonteCarloResult(draws=draws, passed=sum(draw.passed for draw in outcomes), worst=worst,
                            outcomes=tuple(outcomes), required_pass_rate=required_pass_rate,
                            sensitivity=rank_sensitivity(outcomes, measured))


#: draws below which no sensitivity is computed
SENSITIVITY_DRAWS = 5


def rank_sensitivity(outcomes, measured: list[dict]) -> dict:
    """``{kind: {parameter: ρ}}``: Spearman's rank correlation between each drawn parameter and each hard spec's
    worst normalized value; infinite values (an unstable draw) rank above every finite one."""
    if len(outcomes) < SENSITIVITY_DRAWS:
        return {}
    names = list(outcomes[0].parameters)
    result = {}
    for kind in measured[0]:
        column = np.array([row.get(kind, math.nan) for row in measured], dtype=float)
        column = np.where(np.isposinf(column), np.finfo(float).max, column)
        result[kind] = {}
        for name in names:
            drawn = np.array([draw.parameters[name] for draw in outcomes], dtype=float)
            finite = column[np.isfinite(column)]
            varies = np.ptp(drawn) > 0 and finite.size > 1 and np.ptp(finite) > 0
            rho = spearmanr(drawn, column, nan_policy="omit").statistic if varies else math.nan
            result[kind][name] = float(rho) if math.isfinite(rho) else None
    return {kind: row for kind, row in result.items() if any(rho is not None for rho in row.values())}


@dataclass(frozen=True)
class TradeoffPoint:
    """One point of a requirement sweep: the limit asked for and what the tuner achieved."""

    limit: float
    success: bool
    objective: float
    result: TuningResult


def tradeoff(problem: TuningProblem, kind: str, limits, tuner: CasadiTuner | None = None) -> tuple[TradeoffPoint, ...]:
    """Sweep the limit of the spec ``kind`` and tune at each: the front of what the plant allows.

    Each point starts from the previous point's design (continuation), so the sweep follows one
    branch of solutions.
    """
    if not any(spec.kind == kind for spec in problem.specs):
        raise ParameterError("kind", kind, f"one of the problem's specs {[s.kind for s in problem.specs]}", "tradeoff")
    tuner = tuner or CasadiTuner()
    points, controller = [], problem.controller
    for limit in limits:
        specs = tuple(dataclasses.replace(s, limit=limit) if s.kind == kind else s for s in problem.specs)
        result = tuner.tune(dataclasses.replace(problem, specs=specs, controller=controller))
        points.append(TradeoffPoint(limit=float(limit), success=result.success, objective=result.objective,
                                    result=result))
        if result.success:
            controller = problem.controller.with_values(result.values)
    return tuple(points)
