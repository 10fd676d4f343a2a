"""Requirement objects with certified verdicts.

A spec measures its physical value from an independent, exact analysis of the final design
(:class:`Evidence`), never from the optimiser's proxy. ``normalized`` follows MATLAB systune:
≤ 1 means met. A spec may offer a smooth ``proxy`` for the CasADi tuner: constraint expressions
``g(p) ≤ 0`` built on the :class:`~workbench.tuning.symbolic_loop.SymbolicLoop`, optionally with
extra decision variables (e.g. a crossover frequency) and equalities.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import ClassVar

from workbench.analysis.closed_loop import LoopAnalysis
from workbench.analysis.simulation import TimeResponse
from workbench.errors import ParameterError

TOLERANCE = 1e-9


#: the largest (and the inverse of the smallest non-zero) spec limit: far beyond any servo, and its square is finite
LIMIT_MAGNITUDE = 1e100


@dataclass(frozen=True)
class Evidence:
    """What the certificate measured for one scenario.

    Attributes
    ----------
    analysis : LoopAnalysis
        Exact linear analysis of the final design at the scenario's operating point.
    response : TimeResponse or None
        Nonlinear simulation of the scenario's test step (for time-domain specs).
    step : (float, float) or None
        (initial, target) position of that step, m.
    rated_current : float or None
        The valve's rated current, A (default limit of the peak-current spec).
    """

    analysis: LoopAnalysis
    response: TimeResponse | None = None
    step: tuple[float, float] | None = None
    rated_current: float | None = None


@dataclass
class Proxy:
    """Smooth constraints ``inequalities ≤ 0`` and ``equalities = 0`` over parameters and extra variables.

    Each entry is a CasADi scalar or vector (every element a constraint); ``variables`` are
    (symbol, initial, lower, upper) of extra decision variables.
    """

    inequalities: list = field(default_factory=list)
    equalities: list = field(default_factory=list)
    variables: list = field(default_factory=list)


@dataclass(frozen=True)
class Verdict:
    """A spec's certified result for one scenario; ``at`` says where it was measured (the loop-breaking point of
    a margin, the frequency of a stiffness), empty where that is implied by the kind."""

    kind: str
    value: float
    limit: float
    unit: str
    hard: bool
    passed: bool
    normalized: float
    scenario: str = ""
    at: str = ""


@dataclass(frozen=True, kw_only=True)
class Spec:
    """Base of the requirements: a ``limit`` with a sense (``min``: value ≥ limit, ``max``: value ≤ limit).

    Attributes
    ----------
    limit : float
        In the spec's unit.
    hard : bool
        Hard specs are constraints; soft specs are penalties in the tuner's objective.
    """

    limit: float
    hard: bool = True

    kind: ClassVar[str]
    unit: ClassVar[str]
    sense: ClassVar[str]
    needs_simulation: ClassVar[bool] = False
    #: the smallest sensible limit (exclusive) and the largest (inclusive)
    valid_range: ClassVar[tuple[float, float]] = (0.0, math.inf)

    def __post_init__(self) -> None:
        low, high = self.valid_range
        if not (isinstance(self.limit, (int, float)) and low < self.limit <= high):
            raise ParameterError("limit", self.limit, f"in ({low:g}, {high:g}] {self.unit}", type(self).__name__)
        if not 1.0 / LIMIT_MAGNITUDE <= abs(self.limit) <= LIMIT_MAGNITUDE and self.limit != 0:
            raise ParameterError("limit", self.limit, f"of magnitude {1.0 / LIMIT_MAGNITUDE:g} to {LIMIT_MAGNITUDE:g} "
                                 f"{self.unit} (its square enters the tuner's proxies)", type(self).__name__)

    def measure(self, evidence: Evidence) -> float:
        """The physical value from the certified evidence."""
        raise NotImplementedError

    def measure_at(self, evidence: Evidence) -> tuple[float, str]:
        """The value and where it was measured (see :attr:`Verdict.at`); specs checked at several places
        return the worst."""
        return self.measure(evidence), ""

    def normalized(self, value: float) -> float:
        """≤ 1 when met: ``limit/value`` for a minimum, ``value/limit`` for a maximum."""
        if self.sense == "min":
            if value == math.inf:
                return 0.0
            return self.limit / value if value > 0 else math.inf
        return value / self.limit if math.isfinite(value) else math.inf

    def verdict(self, evidence: Evidence, scenario: str = "") -> Verdict:
        value, at = self.measure_at(evidence)
        value = float(value)
        normalized = self.normalized(value)
        return Verdict(self.kind, value, self.limit, self.unit, self.hard,
                       bool(normalized <= 1 + TOLERANCE), normalized, scenario, at)

    def proxy(self, loop, evidence: Evidence) -> Proxy | None:
        """Smooth constraints for the tuner (``None``: certified only, no proxy)."""
        return None
