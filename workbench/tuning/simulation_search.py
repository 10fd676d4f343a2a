"""Derivative-free tuning on the nonlinear closed-loop simulation: for laws without a symbolic face (MPC).

A linear MPC solves a QP every sample, so its weights have no CasADi expression the gradient tuners
could differentiate. This tuner searches them on the evidence itself: each candidate runs the
cases on the nonlinear servo (:mod:`workbench.analysis.comparison`, the simulator the report uses),
is scored by its RMS tracking error plus a valve-effort term, and is penalised for a peak current
above the rated current or a chamber pressure outside (0, ps). Continuous parameters are searched
by Nelder–Mead in log space inside their bounds; an integer parameter (the horizon) by enumerating
its candidates, each with its own Nelder–Mead. The result carries the certified measures of the
best candidate from a final, separate run.
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass
from typing import Callable, Mapping, Sequence

import numpy as np
from scipy.optimize import minimize

from workbench.analysis import comparison as study
from workbench.errors import ParameterError, WorkbenchError
from workbench.plants.servo import ValveControlledServo

OWNER = "SimulationSearch"

#: the score of a candidate whose simulation or solver failed: worse than any run
FAILED = 1e6


@dataclass(frozen=True)
class SearchResult:
    """The best candidate and how it was found.

    Attributes
    ----------
    values : dict
        Tuned parameters (the integer one as an int).
    score : float
        Objective of the best candidate (RMS error over the cases, m, plus penalties).
    evaluations : int
        Closed-loop simulations of the search.
    wall_time_s : float
    outcomes : tuple of Outcome
        The certified runs of the best candidate, one per case.
    feasible : bool
        Peak current within the rated current and pressures inside (0, ps) in every case.
    """

    values: dict
    score: float
    evaluations: int
    wall_time_s: float
    outcomes: tuple
    feasible: bool


class SimulationSearch:
    """Tune the parameters of a controller built by ``build(values)`` on the nonlinear servo.

    Parameters
    ----------
    servo : ValveControlledServo
    build : callable
        ``values -> Contender`` (e.g. :func:`workbench.analysis.comparison.stepped` around a LinearMPC).
    bounds : mapping
        Continuous parameters: name -> (lower, upper), 0 < lower < upper.
    cases : sequence of Case
    choices : (str, sequence of int), optional
        One integer parameter and its candidates (e.g. ``("horizon", (10, 20, 30))``).
    effort_weight : float
        Weight (m/A) of the RMS current in the score.
    max_evaluations : int
        Nelder–Mead budget per integer candidate.
    """

    def __init__(self, servo: ValveControlledServo, build: Callable[[dict], study.Contender],
                 bounds: Mapping[str, tuple[float, float]], cases: Sequence[study.Case],
                 choices: tuple[str, Sequence[int]] | None = None, effort_weight: float = 0.0,
                 max_evaluations: int = 40):
        if not bounds:
            raise ParameterError("bounds", dict(bounds), "at least one parameter to tune", OWNER)
        for name, (lower, upper) in bounds.items():
            if not (math.isfinite(lower) and math.isfinite(upper)) or not 0 < lower < upper:
                raise ParameterError(f"bounds[{name!r}]", (lower, upper), "0 < lower < upper", OWNER)
        if not cases:
            raise ParameterError("cases", cases, "at least one case", OWNER)
        if choices is not None and (not choices[1] or any(int(c) != c or c < 1 for c in choices[1])):
            raise ParameterError(f"choices[{choices[0]!r}]", choices[1], "positive integers", OWNER)
        if max_evaluations < 1:
            raise ParameterError("max_evaluations", max_evaluations, ">= 1", OWNER)
        self.servo, self.build, self.bounds, self.cases = servo, build, dict(bounds), tuple(cases)
        self.choices, self.effort_weight, self.max_evaluations = choices, effort_weight, max_evaluations

    def _score(self, values: dict) -> tuple[float, tuple]:
        try:
            contender = self.build(values)
            outcomes = tuple(study.run(self.servo, contender, case) for case in self.cases)
        except WorkbenchError:
            return FAILED, ()
        rated, supply = self.servo.valve.rated_current, self.servo.supply_pressure
        score = 0.0
        for outcome in outcomes:
            low, high = outcome.pressure_range
            violation = (max(0.0, outcome.peak_current / rated - 1.0) + max(0.0, -low / supply)
                         + max(0.0, high / supply - 1.0))
            score += outcome.rms_error + self.effort_weight * outcome.rms_current + 1e3 * violation * outcome.rms_error
        return score, outcomes

    def tune(self, start: Mapping[str, float]) -> SearchResult:
        """Search from ``start`` (every bounded name, and the integer one if any) and certify the best."""
        clock = time.perf_counter()
        names = list(self.bounds)
        missing = [name for name in names if name not in start]
        if missing:
            raise ParameterError("start", dict(start), f"a value for {missing}", OWNER)
        low = np.log([self.bounds[n][0] for n in names])
        high = np.log([self.bounds[n][1] for n in names])
        x0 = np.clip(np.log([float(start[n]) for n in names]), low, high)
        candidates = [None] if self.choices is None else list(self.choices[1])
        evaluations, best = 0, (math.inf, None)
        for candidate in candidates:
            fixed = {} if candidate is None else {self.choices[0]: int(candidate)}

            def objective(z):
                nonlocal evaluations
                evaluations += 1
                values = {**fixed, **{n: float(math.exp(v)) for n, v in zip(names, np.clip(z, low, high))}}
                return self._score(values)[0]

            # the first simplex spans a factor e³ on each axis (inside the bounds): weights span decades
            simplex = np.vstack([x0] + [np.clip(x0 + 3.0 * np.eye(len(names))[k] * np.where(x0 + 3.0 <= high, 1, -1),
                                                low, high) for k in range(len(names))])
            result = minimize(objective, x0, method="Nelder-Mead",
                              options={"maxfev": self.max_evaluations, "xatol": 1e-2, "fatol": 1e-9,
                                       "initial_simplex": simplex})
            values = {**fixed, **{n: float(math.exp(v)) for n, v in zip(names, np.clip(result.x, low, high))}}
            if result.fun < best[0]:
                best = (float(result.fun), values)
        score, outcomes = self._score(best[1])  # the certificate: a separate run of the best candidate
        rated, supply = self.servo.valve.rated_current, self.servo.supply_pressure
        feasible = bool(outcomes) and all(o.peak_current <= rated * (1 + 1e-9) and 0 < o.pressure_range[0]
                                          and o.pressure_range[1] < supply for o in outcomes)
        return SearchResult(best[1], score, evaluations + 1, time.perf_counter() - clock, outcomes, feasible)
