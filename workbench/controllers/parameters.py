"""Controller parameters: a value, optional bounds for tuning, a scale and a unit."""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass, replace

from workbench.errors import ParameterError


@dataclass(frozen=True)
class Parameter:
    """One controller parameter as the tuner and the report see it.

    Attributes
    ----------
    name : str
    value : float
        Current value, SI units.
    lower, upper : float or None
        Tuning bounds; both ``None`` means the parameter is fixed.
    unit : str
    scale : float
        Typical magnitude, used to scale the tuner's variables (geometric mean of the bounds,
        or ``|value|`` when fixed).
    """

    name: str
    value: float
    lower: float | None = None
    upper: float | None = None
    unit: str = ""

    @property
    def tunable(self) -> bool:
        """True if the parameter has tuning bounds."""
        return self.lower is not None

    @property
    def scale(self) -> float:
        if self.tunable and self.lower > 0:
            return math.sqrt(self.lower * self.upper)
        return abs(self.value) or 1.0


class Parameterised:
    """Mixin for frozen dataclasses whose float fields named in ``parameter_units`` are parameters.

    Subclasses declare ``parameter_units = {"name": "unit", ...}`` and a field
    ``bounds: Mapping[str, tuple[float, float]]`` holding the tuning bounds of the tunable ones.
    """

    parameter_units: dict[str, str] = {}

    def _check_bounds(self) -> None:
        owner = type(self).__name__
        for name, pair in self.bounds.items():
            if name not in self.parameter_units:
                raise ParameterError("bounds", name, f"one of {sorted(self.parameter_units)}", owner)
            lower, upper = pair
            if not (math.isfinite(lower) and math.isfinite(upper)) or lower >= upper:
                raise ParameterError(f"bounds[{name!r}]", pair, "a (lower, upper) pair with lower < upper", owner)

    @property
    def parameters(self) -> tuple[Parameter, ...]:
        """All parameters with their values, bounds and units."""
        result = []
        for name, unit in self.parameter_units.items():
            lower, upper = self.bounds.get(name, (None, None))
            result.append(Parameter(name, float(getattr(self, name)), lower, upper, unit))
        return tuple(result)

    def values(self) -> dict[str, float]:
        """Parameter values by name."""
        return {name: getattr(self, name) for name in self.parameter_units}

    def with_values(self, values: Mapping[str, float]):
        """A copy with some parameter values replaced; unknown names raise :class:`ParameterError`."""
        unknown = set(values) - set(self.parameter_units)
        if unknown:
            raise ParameterError(", ".join(sorted(unknown)), values, f"names among {sorted(self.parameter_units)}",
                                 type(self).__name__)
        return replace(self, **values)
