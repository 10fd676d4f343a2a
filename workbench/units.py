"""Unit strings at the boundary: "210 bar", "90 L/min", "50 mA" → SI floats (pint).

Numbers without a unit are taken as SI. Frequencies in Hz are converted to rad/s with the 2π
factor (pint treats the radian as dimensionless and would not). Margins in dB are plain numbers
with an optional "dB" suffix. This module is used only where text enters the program.
"""

from __future__ import annotations

import functools
import math
import re

import pint

from workbench.errors import WorkbenchError


class UnitError(WorkbenchError, ValueError):
    """A value cannot be read in the expected unit; ``str()`` says why, ``expected`` names the unit."""

    def __init__(self, message: str, expected: str):
        self.expected = expected
        super().__init__(message)


@functools.cache
def registry() -> pint.UnitRegistry:
    """The shared unit registry (created on first use)."""
    return pint.UnitRegistry()


_DECIBEL = re.compile(r"^\s*([-+0-9.eE]+)\s*dB\s*$")
_HERTZ = re.compile(r"\b[kMG]?Hz\b")


def to_si(value, unit: str) -> float:
    """``value`` (a number in SI, or a string with a unit) as a float in ``unit``.

    Parameters
    ----------
    value : int, float or str
        E.g. ``21e6`` or ``"210 bar"``.
    unit : str
        The SI (or conventional) unit expected, e.g. ``"Pa"``, ``"m^3/s"``, ``"rad/s"``,
        ``"deg"``, ``"dB"``, ``""`` for dimensionless.

    Raises
    ------
    UnitError
        Wrong type, an unknown unit, or the wrong dimension ("210 kg" for a pressure).

    Examples
    --------
    >>> round(to_si("90 L/min", "m^3/s"), 10)
    0.0015
    >>> round(to_si("50 Hz", "rad/s"), 3)
    314.159
    """
    if isinstance(value, bool) or not isinstance(value, (int, float, str)):
        raise UnitError(f"expected a number or a string with a unit, got {type(value).__name__} {value!r}", unit)
    if not isinstance(value, str):
        if not math.isfinite(value):
            raise UnitError(f"{value!r} is not a finite number", unit)
        return float(value)
    if unit == "dB":
        match = _DECIBEL.match(value)
        if match:
            return float(match.group(1))
    try:
        quantity = registry().Quantity(value)
    except Exception as error:  # pint's parser raises many types (tokenize, syntax, undefined unit, ...)
        raise UnitError(f"cannot read {value!r} as a quantity ({error})", unit) from error
    try:
        if unit == "rad/s" and _HERTZ.search(value):
            result = quantity.to("Hz").magnitude * 2 * math.pi
        else:
            result = quantity.to(unit or "dimensionless").magnitude
    except pint.errors.DimensionalityError as error:
        raise UnitError(f"{value!r} is not in {unit or 'a dimensionless unit'} ({error})", unit) from error
    except (pint.errors.PintError, ValueError, TypeError) as error:
        raise UnitError(f"cannot convert {value!r} to {unit} ({error})", unit) from error
    result = float(result)
    if not math.isfinite(result):
        raise UnitError(f"{value!r} is not finite", unit)
    return result
