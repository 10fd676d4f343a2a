"""Time-domain specs, measured on the nonlinear simulation of a scenario's test step.

Overshoot also has a proxy for the tuner: the linear closed-loop step response rolled out with
the trapezoidal rule on the symbolic loop.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import ClassVar

import casadi as ca
import numpy as np

from workbench.errors import ParameterError
from workbench.specs.base import Evidence, Proxy, Spec


def _response(evidence: Evidence):
    """The certificate's nonlinear step response (time-domain specs cannot be measured without it)."""
    if evidence.response is None:
        raise ValueError("time-domain specs need the certificate's nonlinear step response")
    return evidence.response


def _metrics(evidence: Evidence):
    if evidence.step is None:
        raise ValueError("step metrics need the certificate's step (initial, target)")
    return _response(evidence).step_metrics(*evidence.step)


@dataclass(frozen=True, kw_only=True)
class OvershootSpec(Spec):
    """Step overshoot ≤ ``limit`` (fraction of the step, e.g. 0.05).

    Proxy: every sample of the linear step rollout (trapezoidal, 400 steps over
    ``horizon`` s; by default the certificate's step duration, so that the proxy sees the loop's own time
    scale) stays below ``(1 + limit)`` of the step.
    """

    horizon: float | None = None

    kind: ClassVar[str] = "overshoot"
    unit: ClassVar[str] = ""
    sense: ClassVar[str] = "max"
    needs_simulation: ClassVar[bool] = True

    def measure(self, evidence: Evidence) -> float:
        return _metrics(evidence).overshoot

    def proxy(self, loop, evidence: Evidence) -> Proxy:
        horizon = self.horizon
        if horizon is None:
            horizon = float(evidence.response.time[-1]) if evidence.response is not None else 1.0
        positions = loop.step_rollout(1.0, horizon, 400)
        return Proxy(inequalities=[(ca.vertcat(*positions[::4]) - 1.0) / self.limit - 1.0])


@dataclass(frozen=True, kw_only=True)
class RiseTimeSpec(Spec):
    """10–90 % rise time of the test step ≤ ``limit`` s (certified on the nonlinear simulation)."""

    kind: ClassVar[str] = "rise_time"
    unit: ClassVar[str] = "s"
    sense: ClassVar[str] = "max"
    needs_simulation: ClassVar[bool] = True

    def measure(self, evidence: Evidence) -> float:
        return _metrics(evidence).rise_time


@dataclass(frozen=True, kw_only=True)
class SettlingTimeSpec(Spec):
    """2 % settling time of the test step ≤ ``limit`` s (certified on the nonlinear simulation)."""

    kind: ClassVar[str] = "settling_time"
    unit: ClassVar[str] = "s"
    sense: ClassVar[str] = "max"
    needs_simulation: ClassVar[bool] = True

    def measure(self, evidence: Evidence) -> float:
        return _metrics(evidence).settling_time


@dataclass(frozen=True, kw_only=True)
class SteadyStateErrorSpec(Spec):
    """|target − final position| of the test step ≤ ``limit`` m."""

    kind: ClassVar[str] = "steady_state_error"
    unit: ClassVar[str] = "m"
    sense: ClassVar[str] = "max"
    needs_simulation: ClassVar[bool] = True

    def measure(self, evidence: Evidence) -> float:
        return abs(_metrics(evidence).steady_state_error)


@dataclass(frozen=True, kw_only=True)
class PeakCurrentSpec(Spec):
    """Peak |valve current| during the test step ≤ ``limit`` A (typically the rated current iN)."""

    kind: ClassVar[str] = "peak_current"
    unit: ClassVar[str] = "A"
    sense: ClassVar[str] = "max"
    needs_simulation: ClassVar[bool] = True

    def measure(self, evidence: Evidence) -> float:
        return float(np.max(np.abs(_response(evidence).output("current"))))


@dataclass(frozen=True, kw_only=True)
class CavitationSpec(Spec):
    """Lowest chamber pressure during the test step ≥ ``limit`` Pa (default 0: no cavitation)."""

    limit: float = 0.0

    kind: ClassVar[str] = "cavitation"
    unit: ClassVar[str] = "Pa"
    sense: ClassVar[str] = "min"
    needs_simulation: ClassVar[bool] = True

    def __post_init__(self) -> None:
        if not (isinstance(self.limit, (int, float)) and 0 <= self.limit < math.inf):
            raise ParameterError("limit", self.limit, "in [0, inf) Pa", type(self).__name__)

    def normalized(self, value: float) -> float:
        if self.limit == 0:
            return 0.0 if value > 0 else math.inf
        return super().normalized(value)

    def measure(self, evidence: Evidence) -> float:
        response = _response(evidence)
        names = [n for n in ("pressure_a", "pressure_b") if n in response.output_names]
        return float(min(np.min(response.output(n)) for n in names))
