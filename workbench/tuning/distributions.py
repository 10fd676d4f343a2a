"""The spread of one plant parameter in a Monte Carlo study: uniform, normal, log-normal or an explicit list.

A parameter is named by its path in the servo (``"fluid.bulk_modulus"``, ``"load.mass"``,
``"valve.centre_leakage"``, ``"actuator.line_volume"``, ...), and :func:`with_values` builds the servo with
drawn values at those paths. A normal spread is truncated at ±4 standard deviations (and refused where that
reaches zero), so that a draw is always a physical, positive value; a log-normal spread is given by its
median and the factor one standard deviation multiplies by (σ = ln factor), the natural form for leakage
or bulk modulus, which vary by factors rather than by amounts.
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass

import numpy as np

from workbench.errors import ParameterError

OWNER = "Distribution"

#: each kind and the values it takes, in order
KINDS = {"uniform": ("low", "high"), "normal": ("mean", "std"), "log_normal": ("median", "factor"),
         "choice": ("values",)}
#: standard deviations a normal draw may lie from its mean
TRUNCATION = 4.0


@dataclass(frozen=True)
class Distribution:
    """One parameter's spread.

    Attributes
    ----------
    path : str
        Where the parameter sits in the servo, e.g. ``"fluid.bulk_modulus"``.
    kind : {"uniform", "normal", "log_normal", "choice"}
    values : tuple of float
        ``(low, high)``, ``(mean, std)``, ``(median, factor)`` or the values to choose among (SI).

    Examples
    --------
    >>> spread = Distribution("load.mass", "normal", (900.0, 50.0))
    >>> 700.0 <= spread.draw(np.random.default_rng(0)) <= 1100.0
    True
    """

    path: str
    kind: str
    values: tuple[float, ...]

    def __post_init__(self) -> None:
        if self.kind not in KINDS:
            raise ParameterError("distribution", self.kind, f"one of {sorted(KINDS)}", OWNER)
        values = self.values
        if not values or not all(isinstance(v, float) and math.isfinite(v) and v >= 0 for v in values):
            raise ParameterError(self.path, values, "finite values >= 0 (SI)", OWNER)
        if self.kind == "uniform" and not (len(values) == 2 and values[0] <= values[1]):
            raise ParameterError(self.path, values, "a range [low, high] with low <= high", OWNER)
        if self.kind == "normal" and not (len(values) == 2 and values[0] - TRUNCATION * values[1] > 0):
            raise ParameterError(self.path, values, f"mean and std with mean > {TRUNCATION:g}·std (a normal draw is "
                                 f"kept within ±{TRUNCATION:g} std, which must stay positive)", OWNER)
        if self.kind == "log_normal" and not (len(values) == 2 and values[0] > 0 and values[1] >= 1.0):
            raise ParameterError(self.path, values, "median > 0 and factor >= 1 (one standard deviation multiplies "
                                 "by the factor)", OWNER)

    def draw(self, rng: np.random.Generator) -> float:
        """One value."""
        first, *rest = self.values
        if self.kind == "uniform":
            return float(rng.uniform(first, rest[0]))
        if self.kind == "normal":
            return float(first + rest[0] * np.clip(rng.standard_normal(), -TRUNCATION, TRUNCATION))
        if self.kind == "log_normal":
            return float(first * math.exp(math.log(rest[0]) * rng.standard_normal()))
        return float(self.values[int(rng.integers(len(self.values)))])


def with_values(servo, values: dict[str, float]):
    """``servo`` with each ``path → value`` of ``values`` replaced (paths of nested dataclass fields).

    Raises
    ------
    ParameterError
        A path that names no numeric field of the servo.

    Examples
    --------
    >>> from workbench.plants import Fluid
    >>> with_values(Fluid(bulk_modulus=1e9), {"bulk_modulus": 1.4e9}).bulk_modulus
    1400000000.0
    """
    for path, value in values.items():
        servo = _replaced(servo, path.split("."), value, path)
    return servo


def _replaced(obj, parts: list[str], value: float, path: str):
    head, *rest = parts
    if not dataclasses.is_dataclass(obj) or head not in {f.name for f in dataclasses.fields(obj)}:
        raise ParameterError("path", path, "the path of a numeric parameter of the servo, e.g. fluid.bulk_modulus",
                             OWNER)
    if rest:
        return dataclasses.replace(obj, **{head: _replaced(getattr(obj, head), rest, value, path)})
    if isinstance(getattr(obj, head), bool) or not isinstance(getattr(obj, head), (int, float)):
        raise ParameterError("path", path, "a numeric parameter (not a component or a switch)", OWNER)
    return dataclasses.replace(obj, **{head: value})
