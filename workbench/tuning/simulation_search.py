"""Derivative-free tuning on the nonlinear closed-loop simulation: for laws without a symbolic face (MPC).

A linear MPC solves a QP every sample, so its weights have no CasADi expression the gradient tuners
could differentiate. This tuner searches them on the evidence itself: each candidate runs the
cases on the nonlinear servo (:mod:`workbench.analysis.comparison`, the simulator the report uses),
is scored by its RMS tracking error plus a valve-effort term, and is penalised for a peak current
above the rated current or a chamber pressure outside (0, ps). Continuous parameters are searched
by Nelder–Mead in log space inside their bounds; an integer parameter (the horizon) by enumerating
its candidates, each with its own Nelder–Mead. The result carries the certified measures of the
best candidate from its own runs.
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass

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

    def _violation(self, outcome) -> float:
        """How far a run leaves the rated current and (0, ps), as a sum of normalized excesses (0: inside)."""
        rated, supply = self.servo.valve.rated_current, self.servo.supply_pressure
        low, high = outcome.pressure_range
        return (max(0.0, outcome.peak_current / rated - 1.0 - 1e-9) + max(0.0, -low / supply)
                + max(0.0, high / supply - 1.0))

    def _score(self, values: dict) -> tuple[float, tuple]:
        try:
            contender = self.build(values)
            outcomes = tuple(study.run(self.servo, contender, case) for case in self.cases)
        except WorkbenchError:
            return FAILED, ()
        score = sum(o.rms_error * (1.0 + 1e3 * self._violation(o)) + self.effort_weight * o.rms_current
                    for o in outcomes)
        return score, outcomes

    def tune(self, start: Mapping[str, float]) -> SearchResult:
        """Search from ``start`` (every bounded name, and the integer one if any); the result carries the best
        candidate's own closed-loop runs (the simulation is deterministic: they are its evidence)."""
        clock = time.perf_counter()
        names = list(self.bounds)
        missing = [name for name in names if name not in start]
        if missing:
            raise ParameterError("start", dict(start), f"a value for {missing}", OWNER)
        low = np.log([self.bounds[n][0] for n in names])
        high = np.log([self.bounds[n][1] for n in names])
        x0 = np.clip(np.log([float(start[n]) for n in names]), low, high)
        candidates = [None] if self.choices is None else list(self.choices[1])
        runs: dict = {}  # values -> (score, outcomes) of every simulated candidate
        for candidate in candidates:
            fixed = {} if candidate is None else {self.choices[0]: int(candidate)}

            def values_of(z, fixed=fixed):
                return {**fixed, **{n: float(math.exp(v)) for n, v in zip(names, np.clip(z, low, high))}}

            def objective(z, values_of=values_of):
                values = values_of(z)
                key = tuple(sorted(values.items()))
                if key not in runs:
                    runs[key] = self._score(values)
                return runs[key][0]

            # the first simplex spans a factor e³ on each axis (inside the bounds): weights span decades
            simplex = np.vstack([x0] + [np.clip(x0 + 3.0 * np.eye(len(names))[k] * np.where(x0 + 3.0 <= high, 1, -1),
                                                low, high) for k in range(len(names))])
            minimize(objective, x0, method="Nelder-Mead",
                     options={"maxfev": self.max_evaluations, "xatol": 1e-2, "fatol": 1e-9, "initial_simplex": simplex})
        key, (score, outcomes) = min(runs.items(), key=lambda item: item[1][0])
        feasible = bool(outcomes) and all(self._violation(o) == 0.0 for o in outcomes)
        return SearchResult(dict(key), score, len(runs), time.perf_counter() - clock, outcomes, feasible)
