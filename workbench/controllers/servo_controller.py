"""The servo controller: PID core, feed-forward, stabilising feedbacks, saturation and anti-windup.

``i = sat( PD(r_f, y) + I + Σ feed-forward(r_f) + Σ feedback(signals) )`` with ``r_f`` the
(optionally pre-filtered) reference — Rydberg's general structure, Fig. 9-1. The integral ``I``
of the position error is clamped (conditional integration) or back-calculated with tracking time
``Tt`` when the output saturates (§9.3.2, Fig. 9-9). The controller is continuous, or sampled at
``sample_time`` with every linear element discretized by Tustin or backward Euler; the same law
serves numbers and CasADi symbols, so the tuner differentiates what the simulator runs.
"""

from __future__ import annotations

import functools
import math
from collections.abc import Mapping
from dataclasses import dataclass, replace

import casadi as ca
import control
import numpy as np

from workbench.controllers.blocks import PID, SIGNALS, LinearElement, PreFilter, StateSpaceMatrices
from workbench.controllers.parameters import Parameter
from workbench.controllers.protocol import linearized_law, rest_state, saturate
from workbench.errors import ParameterError
from workbench.plants.validation import require_positive

ANTI_WINDUP = ("none", "clamping", "back-calculation")
DISCRETIZATIONS = ("tustin", "backward-euler")


def _matrix(rows: list, n_rows: int, n_cols: int) -> ca.SX:
    if n_rows == 0 or n_cols == 0:
        return ca.SX(n_rows, n_cols)
    return ca.vertcat(*[ca.horzcat(*row) for row in rows])


def _discretize(m: StateSpaceMatrices, n: int, n_in: int, step: float, method: str):
    """Discrete (Ad, Bd, Cd, Dd) of an element: Tustin or backward Euler, ``x[k+1] = Ad·x + Bd·s``, ``u = Cd·x + Dd·s``."""
    a, b, c, d = _matrix(m.a, n, n), _matrix(m.b, n, n_in), _matrix(m.c, 1, n), _matrix(m.d, 1, n_in)
    if n == 0:
        return a, b, c, d
    eye = ca.SX.eye(n)
    half = 0.5 if method == "tustin" else 1.0
    inverse = ca.inv(eye - half * step * a)
    ad = inverse @ (eye + (1 - half) * step * a)
    return ad, inverse @ b * step, c @ inverse, d + half * step * (c @ inverse @ b)


@dataclass(frozen=True, kw_only=True)
class ServoController:
    """A position-servo controller; see the module docstring.

    Attributes
    ----------
    pid : PID
        Core on the position error.
    feedforward : tuple of VelocityFeedForward / AccelerationFeedForward
        Elements driven by the (pre-filtered) reference.
    feedbacks : tuple of VelocityFeedback / AccelerationFeedback / PressureFeedback
        Stabilising feedbacks (negative), Rydberg ch. 7.
    prefilter : PreFilter or None
    output_limits : (float, float) or None
        Saturation of the current command (lower, upper) in A.
    anti_windup : {"none", "clamping", "back-calculation"}
    tracking_time : float or None
        Tt for back-calculation, s; default the integral time kp/ki.
    sample_time : float or None
        Ts in s for a sampled controller; ``None`` for continuous.
    discretization : {"tustin", "backward-euler"}

    Examples
    --------
    >>> controller = ServoController(pid=PID(kp=0.46), output_limits=(-0.05, 0.05))
    >>> controller.state_names
    ()
    """

    pid: PID
    feedforward: tuple[LinearElement, ...] = ()
    feedbacks: tuple[LinearElement, ...] = ()
    prefilter: PreFilter | None = None
    output_limits: tuple[float, float] | None = None
    anti_windup: str = "clamping"
    tracking_time: float | None = None
    sample_time: float | None = None
    discretization: str = "tustin"

    def __post_init__(self) -> None:
        owner = type(self).__name__
        names = [element.name for element in self.elements]
        if len(set(names)) != len(names):
            raise ParameterError("elements", names, "elements with distinct names", owner)
        if self.output_limits is not None:
            lower, upper = self.output_limits
            if not (math.isfinite(lower) and math.isfinite(upper)) or lower >= upper:
                raise ParameterError("output_limits", self.output_limits, "(lower, upper) A with lower < upper",
                                     owner)
        if self.anti_windup not in ANTI_WINDUP:
            raise ParameterError("anti_windup", self.anti_windup, f"one of {ANTI_WINDUP}", owner)
        if self.tracking_time is not None:
            require_positive(owner, "tracking_time", self.tracking_time, "s")
        if self.anti_windup == "back-calculation" and self.tracking_time is None and self.pid.ki == 0:
            raise ParameterError("tracking_time", None, "> 0 s for back-calculation without integral action", owner)
        if self.sample_time is not None:
            require_positive(owner, "sample_time", self.sample_time, "s")
        if self.discretization not in DISCRETIZATIONS:
            raise ParameterError("discretization", self.discretization, f"one of {DISCRETIZATIONS}", owner)

    # -- structure --------------------------------------------------------------------------------
    @property
    def elements(self) -> tuple[LinearElement, ...]:
        """All linear elements: pre-filter, PID core, feed-forwards, feedbacks."""
        head = (self.prefilter,) if self.prefilter is not None else ()
        return head + (self.pid,) + tuple(self.feedforward) + tuple(self.feedbacks)

    @property
    def sampled(self) -> bool:
        return self.sample_time is not None

    @property
    def signals(self) -> tuple[str, ...]:
        """Measured signals the controller reads, reference first, in :data:`SIGNALS` order."""
        used = {"reference"} | {name for element in self.elements for name in element.signals}
        return tuple(name for name in SIGNALS if name in used)

    @property
    def state_names(self) -> tuple[str, ...]:
        names = [f"{e.name}.{s}" for e in self.elements for s in e.state_names]
        return tuple(names + (["pid.integral"] if self.pid.has_integral else []))

    @property
    def parameters(self) -> tuple[Parameter, ...]:
        """All parameters, named ``element.parameter`` (e.g. ``pid.kp``)."""
        return tuple(replace(p, name=f"{e.name}.{p.name}") for e in self.elements for p in e.parameters)

    def values(self) -> dict[str, float]:
        return {p.name: p.value for p in self.parameters}

    def with_values(self, values: Mapping[str, float]) -> ServoController:
        """A copy with parameters (qualified names, e.g. ``{"pid.kp": 0.5}``) replaced."""
        known = {p.name for p in self.parameters}
        unknown = set(values) - known
        if unknown:
            raise ParameterError(", ".join(sorted(unknown)), dict(values), f"names among {sorted(known)}",
                                 type(self).__name__)
        changes = {}
        for element in self.elements:
            mine = {k.split(".", 1)[1]: v for k, v in values.items() if k.split(".", 1)[0] == element.name}
            if mine:
                changes[id(element)] = element.with_values(mine)
        swap = lambda e: changes.get(id(e), e)  # noqa: E731
        return replace(self, pid=swap(self.pid), prefilter=None if self.prefilter is None else swap(self.prefilter),
                       feedforward=tuple(map(swap, self.feedforward)), feedbacks=tuple(map(swap, self.feedbacks)))

    # -- the law ------------------------------------------------------------------------------------
    @property
    def integral_time(self) -> float:
        """Ti = kp/ki (s), the default tracking time of back-calculation."""
        return self.pid.kp / self.pid.ki if self.pid.ki else math.inf

    def law(self, state, signals, values: Mapping[str, object]):
        """One evaluation of the control law.

        Parameters
        ----------
        state : casadi.SX or casadi.MX
            Controller states, ordered as :attr:`state_names`.
        signals : casadi.SX or casadi.MX
            Measured signals, ordered as :attr:`signals` (reference first).
        values : mapping
            Parameter values by qualified name (floats or symbols).

        Returns
        -------
        next_or_derivative : casadi expression
            ``dx/dt`` (continuous) or ``x[k+1]`` (sampled).
        current : casadi expression
            The saturated current command, A.
        unsaturated : casadi expression
            The command before saturation, A.
        """
        signal = {name: signals[k] for k, name in enumerate(self.signals)}
        offset = 0
        pieces = []
        reference = signal["reference"]

        def run(element, inputs):
            nonlocal offset
            n = len(element.state_names)
            local = {k.split(".", 1)[1]: v for k, v in values.items() if k.split(".", 1)[0] == element.name}
            m = element.matrices(local)
            s = ca.vertcat(*inputs)
            if self.sampled:
                a, b, c, d = _discretize(m, n, len(inputs), self.sample_time, self.discretization)
            else:
                a, b, c, d = (_matrix(m.a, n, n), _matrix(m.b, n, len(inputs)), _matrix(m.c, 1, n),
                              _matrix(m.d, 1, len(inputs)))
            if n == 0:
                return d @ s
            x = state[offset:offset + n]
            offset += n
            pieces.append(a @ x + b @ s)
            return c @ x + d @ s

        if self.prefilter is not None:
            reference = run(self.prefilter, [reference])
        position = signal["position"]
        unsaturated = run(self.pid, [reference, position])
        for element in self.feedforward:
            unsaturated = unsaturated + run(element, [reference])
        for element in self.feedbacks:
            unsaturated = unsaturated + run(element, [signal[name] for name in element.signals])

        if not self.pid.has_integral:
            return ca.vertcat(*pieces), saturate(unsaturated, self.output_limits), unsaturated
        integral, error, ki = state[offset], reference - position, values["pid.ki"]
        step = self.sample_time if self.sampled else 0.0
        share = 0.5 if self.discretization == "tustin" else 1.0
        candidate = unsaturated + integral + share * step * ki * error
        current = saturate(candidate, self.output_limits)
        rate = ki * error
        if self.output_limits is not None and self.anti_windup == "clamping":
            lower, upper = self.output_limits
            pushing = ca.logic_or(ca.logic_and(candidate > upper, error > 0), ca.logic_and(candidate < lower, error < 0))
            rate = ca.if_else(pushing, 0.0, rate)
            candidate = unsaturated + integral + share * step * rate
            current = saturate(candidate, self.output_limits)
        elif self.output_limits is not None and self.anti_windup == "back-calculation":
            tracking = self.tracking_time if self.tracking_time is not None else self.integral_time
            rate = rate + (current - candidate) / tracking
        pieces.append(integral + step * rate if self.sampled else rate)
        return ca.vertcat(*pieces), current, candidate

    @functools.cached_property
    def function(self) -> ca.Function:
        """Compiled ``(x, signals, p) -> (x_next or dx/dt, current, unsaturated)`` with ``p`` in :attr:`parameters` order."""
        x = ca.SX.sym("x", len(self.state_names))
        s = ca.SX.sym("s", len(self.signals))
        p = ca.SX.sym("p", len(self.parameters))
        values = {param.name: p[k] for k, param in enumerate(self.parameters)}
        return ca.Function("controller", [x, s, p], list(self.law(x, s, values)), ["x", "s", "p"],
                           ["next", "current", "unsaturated"])

    @property
    def parameter_vector(self) -> np.ndarray:
        return np.array([p.value for p in self.parameters], dtype=float)

    def initial_state(self, signals: np.ndarray) -> np.ndarray:
        """Filters in equilibrium with the signals at rest, the integral empty (:func:`rest_state`)."""
        return rest_state(self, signals)

    def to_statespace(self) -> control.StateSpace:
        """The linear controller (saturation ignored): inputs :attr:`signals`, output ``current``.

        Continuous, or discrete with ``dt = sample_time`` for a sampled controller.
        """
        x = ca.SX.sym("x", len(self.state_names))
        s = ca.SX.sym("s", len(self.signals))
        nxt, _, command = self.law(x, s, self.values())
        return linearized_law(x, s, nxt, command, self.signals, self.state_names, self.sample_time)
