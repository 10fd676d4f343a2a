"""Studies around a tuned design: Monte Carlo robustness and requirement trade-offs."""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass
from typing import Callable

import numpy as np

from workbench.errors import ParameterError
from workbench.plants.servo import ValveControlledServo
from workbench.tuning.casadi_tuner import CasadiTuner
from workbench.tuning.problem import Scenario, TuningProblem, TuningResult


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
    """

    draws: int
    passed: int
    worst: dict

    @property
    def pass_rate(self) -> float:
        return self.passed / self.draws


def monte_carlo(problem: TuningProblem, values: dict, sample: Callable[[np.random.Generator], ValveControlledServo],
                positions: tuple[float, ...], draws: int = 100, seed: int = 0) -> MonteCarloResult:
    """Certify the design ``values`` on ``draws`` random servos from ``sample(rng)`` at ``positions``.

    Parameters
    ----------
    problem : TuningProblem
        Supplies the controller structure and the specs (its scenarios are not used).
    values : dict
        The tuned parameter values (``TuningResult.values``).
    sample : callable
        ``rng -> ValveControlledServo``, e.g. bulk modulus, mass, leakage and flow gain drawn
        from their ranges.
    positions : tuple of float
        Operating positions checked for every draw, m.
    """
    if draws < 1:
        raise ParameterError("draws", draws, ">= 1", "monte_carlo")
    controller = problem.controller.with_values(values)
    generator = np.random.default_rng(seed)
    passed, worst = 0, {}
    for _ in range(draws):
        servo = sample(generator)
        scenarios = tuple(Scenario.at(servo, x) for x in positions)
        verdicts = dataclasses.replace(problem, scenarios=scenarios).certify(controller)
        passed += all(v.passed for v in verdicts if v.hard)
        for verdict in verdicts:
            worst[verdict.kind] = max(worst.get(verdict.kind, -math.inf), verdict.normalized)
    return MonteCarloResult(draws=draws, passed=passed, worst=worst)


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
