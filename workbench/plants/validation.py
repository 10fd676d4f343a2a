"""Parameter checks shared by the plant models; each raises :class:`ParameterError`."""

from __future__ import annotations

import math

from workbench.errors import OperatingPointError, ParameterError


def _finite(owner: str, name: str, value: float, unit: str) -> None:
    if not isinstance(value, (int, float)) or isinstance(value, bool) or not math.isfinite(value):
        raise ParameterError(name, value, f"a finite number in {unit}", owner)


def require_positive(owner: str, name: str, value: float, unit: str) -> None:
    """Raise unless ``value`` is a finite number > 0."""
    _finite(owner, name, value, unit)
    if value <= 0:
        raise ParameterError(name, value, f"> 0 {unit}", owner)


def require_non_negative(owner: str, name: str, value: float, unit: str) -> None:
    """Raise unless ``value`` is a finite number >= 0."""
    _finite(owner, name, value, unit)
    if value < 0:
        raise ParameterError(name, value, f">= 0 {unit}", owner)


def require_in_range(
    owner: str,
    name: str,
    value: float,
    low: float,
    high: float,
    unit: str,
    *,
    open_low: bool = False,
    open_high: bool = False,
    error: type[ParameterError] = ParameterError,
) -> None:
    """Raise ``error`` unless ``low <= value <= high`` (or strict at an open end)."""
    _finite(owner, name, value, unit)
    below = value <= low if open_low else value < low
    above = value >= high if open_high else value > high
    if below or above:
        left = "(" if open_low else "["
        right = ")" if open_high else "]"
        raise error(name, value, f"in {left}{low:g}, {high:g}{right} {unit}", owner)


def require_operating_point(owner: str, name: str, value: float, low: float, high: float, unit: str) -> None:
    """Raise :class:`OperatingPointError` unless ``low < value < high`` (an open interval)."""
    require_in_range(owner, name, value, low, high, unit, open_low=True, open_high=True, error=OperatingPointError)


def require_current_input(servo, owner: str, commanded_by: str = "the controller") -> None:
    """Raise :class:`ParameterError` unless ``servo``'s first input is the valve current (no ``amplifier_gain``)."""
    if servo.input_names[0] != "current":
        raise ParameterError("servo.amplifier_gain", servo.amplifier_gain, f"None ({commanded_by} drives the current)",
                             owner)
