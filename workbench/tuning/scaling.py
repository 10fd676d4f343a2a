"""The tuners' decision variables: bounded controller parameters in log space, or linearly on [0, 1].

A parameter with a positive lower bound is optimised as ``z = log(value)`` (gains span decades), one
whose lower bound is zero or negative as ``z = (value − lower)/(upper − lower)``. The same map serves
the frequency-domain :class:`~workbench.tuning.casadi_tuner.CasadiTuner` and the
:class:`~workbench.tuning.rollout_tuner.RolloutTuner`.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import casadi as ca
import numpy as np

from workbench.errors import ParameterError


@dataclass(frozen=True)
class ParameterScaling:
    """Tunable parameters and their map between values and the variables ``z``.

    Attributes
    ----------
    names : tuple of str
        Every parameter's qualified name, in the controller's order.
    start : ndarray
        Every parameter's value (the tunable ones clipped into their bounds).
    tunable : tuple of int
        Indices of the tunable parameters into ``names``.
    lower, upper : ndarray
        Bounds of the tunable parameters, SI.
    """

    names: tuple[str, ...]
    start: np.ndarray
    tunable: tuple[int, ...]
    lower: np.ndarray
    upper: np.ndarray

    @classmethod
    def of(cls, controller, owner: str) -> ParameterScaling:
        """The map of ``controller``'s parameters; raises :class:`ParameterError` without a tunable parameter or
        for bounds that are not finite with lower < upper."""
        parameters = tuple(controller.parameters)
        tunable = tuple(k for k, p in enumerate(parameters) if p.tunable)
        if not tunable:
            raise ParameterError("parameters", [p.name for p in parameters],
                                 "at least one parameter with tuning bounds (lower, upper)", owner)
        for k in tunable:
            p = parameters[k]
            if p.upper is None or not (math.isfinite(p.lower) and math.isfinite(p.upper)) or not p.lower < p.upper:
                raise ParameterError(f"bounds of {p.name}", (p.lower, p.upper), "finite with lower < upper", owner)
        lower = np.array([parameters[k].lower for k in tunable], dtype=float)
        upper = np.array([parameters[k].upper for k in tunable], dtype=float)
        start = np.array([p.value for p in parameters], dtype=float)
        start[list(tunable)] = np.clip(start[list(tunable)], lower, upper)
        return cls(tuple(p.name for p in parameters), start, tunable, lower, upper)

    @property
    def logs(self) -> np.ndarray:
        """Which tunable parameters are optimised in log space."""
        return self.lower > 0

    def values(self, z) -> list:
        """Every parameter's value for the variables ``z`` (numbers or CasADi); the others from :attr:`start`."""
        values = [float(v) for v in self.start]
        for j, k in enumerate(self.tunable):
            low, high = self.lower[j], self.upper[j]
            values[k] = ca.exp(z[j]) if self.logs[j] else low + (high - low) * z[j]
        return values

    def inside(self, z) -> np.ndarray:
        """Every parameter's value for numeric ``z`` taken into the bounds: IPOPT may end a hair outside a bound
        (its ``bound_relax_factor``), and exp(log(high)) may round above ``high``."""
        z = np.clip(np.asarray(z, dtype=float).ravel(), *self.z_bounds)
        values = np.array(self.values(z), dtype=float)
        values[list(self.tunable)] = np.clip(values[list(self.tunable)], self.lower, self.upper)
        return values

    def z(self, values) -> np.ndarray:
        """The variables of the parameter ``values`` (every parameter, in order), clipped into the bounds."""
        picked = np.clip(np.asarray(values, dtype=float)[list(self.tunable)], self.lower, self.upper)
        return np.where(self.logs, np.log(np.where(self.logs, picked, 1.0)),
                        (picked - self.lower) / (self.upper - self.lower))

    @property
    def z_bounds(self) -> tuple[np.ndarray, np.ndarray]:
        """Bounds of ``z``: the logs of the bounds, or 0 and 1."""
        safe = np.where(self.logs, self.lower, 1.0), np.where(self.logs, self.upper, 1.0)
        return np.where(self.logs, np.log(safe[0]), 0.0), np.where(self.logs, np.log(safe[1]), 1.0)

    def draw(self, generator: np.random.Generator) -> np.ndarray:
        """Every parameter's value with the tunable ones drawn uniformly in ``z`` (a random start)."""
        low, high = self.z_bounds
        return np.array(self.values(generator.uniform(low, high)), dtype=float)
