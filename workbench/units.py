"""Unit strings at the boundary: "210 bar", "90 L/min", "50 mA" → SI floats (pint).

Numbers without a unit are taken as SI. Frequencies in Hz are converted to rad/s with the 2π
factor (pint treats the radian as dimensionless and would not). Margins in dB are plain numbers
with an optional "dB" suffix: nothing else is read as dB (pint would read "6 deg" as the ratio
0.105 and take its logarithm, -9.8 dB). Because pint treats angles as dimensionless, an angle
must not stand for a ratio nor a ratio for an angle: "6 deg" for a damping ratio, "50 %" or
"45 dB" for a phase margin are refused. A string that is only a number ("6") is the same as the
bare number for a dimensionless or angle unit (pint would read "45" in degrees as 45 rad). This
module is used only where text enters the program.

Strings are screened before pint sees them (:func:`screen`), because pint evaluates its
expressions with Python's exact integers: ``"9**9**9 Pa"`` would run for ever and
``"10^400 Pa"`` overflows a float. A unit string is at most :data:`MAX_LENGTH` characters,
nests parentheses at most :data:`MAX_NESTING` deep, and every exponent is one plain number of
magnitude at most :data:`MAX_EXPONENT` (``m^5``, ``s^-2``, ``m^(1/2)``), never itself raised to a
power. Every result must be a finite float.
"""

from __future__ import annotations

import functools
import math
import re

import pint

from workbench.errors import WorkbenchError, shown


class UnitError(WorkbenchError, ValueError):
    """A value cannot be read in the expected unit; ``str()`` says why, ``expected`` names the unit."""

    def __init__(self, message: str, expected: str):
        self.expected = expected
        super().__init__(message)


@functools.cache
def registry() -> pint.UnitRegistry:
    """The shared unit registry (created on first use)."""
    return pint.UnitRegistry()


_DECIBEL = re.compile(r"^\s*([-+0-9.eE]+)\s*(?:dB|decibels?)\s*$")
_NUMBER = re.compile(r"^\s*[-+]?(?:\d+\.?\d*|\.\d+)(?:[eE][-+]?\d+)?\s*$")
#: a logarithmic level: pint cannot multiply it ("Ambiguous operation with offset unit") and it is never SI
_LEVEL = re.compile(r"\bdB|decibel")
_HERTZ = re.compile(r"\b[kMG]?Hz\b")

#: longest unit string read (the longest in the shipped designs, "1.2e-11 m^5/(N*s)", has 17)
MAX_LENGTH = 80
#: deepest parenthesis nesting ("m^5/(N*s)" nests one level)
MAX_NESTING = 4
#: largest exponent magnitude (SI derived units need at most m^5 and s^-4)
MAX_EXPONENT = 12
_POWER = re.compile(r"\*\*|\^")
#: what may follow a power operator: one number, or one parenthesized number or fraction
_EXPONENT = re.compile(r"\s*(?:([-+]?\d+(?:\.\d*)?)(?![\w.])|\(\s*([-+]?\d+(?:\.\d*)?)(?:\s*/\s*(\d+(?:\.\d*)?))?\s*\))")


def screen(text: str, unit: str) -> None:
    """Refuse unit strings whose evaluation could hang or overflow, before pint evaluates them.

    Raises
    ------
    UnitError
        Longer than :data:`MAX_LENGTH`, parentheses nested deeper than :data:`MAX_NESTING`, an
        exponent that is not a plain number of magnitude <= :data:`MAX_EXPONENT`, or a power of a
        power (an exponent tower such as ``"9**9**9"``).

    Examples
    --------
    >>> screen("1.2e-11 m^5/(N*s)", "m^5/(N*s)")
    >>> screen("9**9**9 Pa", "Pa")
    Traceback (most recent call last):
    ...
    workbench.units.UnitError: '9**9**9 Pa': an exponent may not itself be raised to a power (no exponent towers)
    """
    if len(text) > MAX_LENGTH:
        raise UnitError(f"{shown(text)} is {len(text)} characters long; a value with its unit has at most "
                        f"{MAX_LENGTH}", unit)
    depth = 0
    for character in text:
        depth += {"(": 1, ")": -1}.get(character, 0)
        if depth > MAX_NESTING:
            raise UnitError(f"{text!r} nests parentheses more than {MAX_NESTING} deep", unit)
    for operator in _POWER.finditer(text):
        exponent = _EXPONENT.match(text, operator.end())
        if exponent is None:
            raise UnitError(f"{text!r}: an exponent must be a plain number (m^5, s^-2, m^(1/2))", unit)
        value = float(exponent.group(1) or exponent.group(2))
        if exponent.group(3) is not None:
            value /= float(exponent.group(3)) or math.nan
        if not abs(value) <= MAX_EXPONENT:
            raise UnitError(f"{text!r}: exponent {exponent.group(0).strip()} is outside [-{MAX_EXPONENT}, "
                            f"{MAX_EXPONENT}]", unit)
        if _POWER.match(text[exponent.end():].lstrip()):
            raise UnitError(f"{text!r}: an exponent may not itself be raised to a power (no exponent towers)", unit)


@functools.cache
def check_unit(unit: str) -> None:
    """Refuse a unit that a value could not be converted to: one :func:`screen` refuses or pint cannot read.

    Examples
    --------
    >>> check_unit("m^5/(N*s)")
    >>> check_unit("9**9**9 Pa")
    Traceback (most recent call last):
    ...
    workbench.units.UnitError: '9**9**9 Pa': an exponent may not itself be raised to a power (no exponent towers)
    """
    if unit in ("", "dB"):
        return
    screen(unit, unit)
    try:
        registry().Unit(unit)
    except Exception as error:  # pint's parser raises many types (tokenize, syntax, undefined unit, ...)
        raise UnitError(f"cannot read {unit!r} as a unit ({error})", unit) from error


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
        Wrong type, an unknown unit, the wrong dimension ("210 kg" for a pressure), a string
        :func:`screen` refuses, or a result that is not a finite float (``nan``, ``1e999``,
        ``10^300 * 10^300 Pa``, an integer beyond 1.8e308); for ``"dB"`` anything but a number
        with an optional ``dB``; an angle for a ratio or a ratio (or a level in dB) for an angle.

    Examples
    --------
    >>> round(to_si("90 L/min", "m^3/s"), 10)
    0.0015
    >>> round(to_si("50 Hz", "rad/s"), 3)
    314.159
    >>> to_si("6 dB", "dB"), to_si("6", "dB"), to_si("45", "deg")
    (6.0, 6.0, 45.0)
    >>> to_si("6 deg", "dB")
    Traceback (most recent call last):
    ...
    workbench.units.UnitError: '6 deg' is not a level in dB: give the number of dB, as 6 or "6 dB" (an angle or a ratio is not read as dB)
    """
    if isinstance(value, bool) or not isinstance(value, (int, float, str)):
        raise UnitError(f"expected a number or a string with a unit, got {type(value).__name__} {shown(value)}", unit)
    check_unit(unit)
    if not isinstance(value, str):
        return _finite(value, value, unit)
    screen(value, unit)
    if unit == "dB":
        return _finite(value, _decibels(value), unit)
    if _LEVEL.search(value):
        raise UnitError(f"{shown(value)} is a level in dB, not {f'a value in {unit}' if unit else 'a dimensionless ratio'}",
                        unit)
    try:
        quantity = registry().Quantity(value)
    except Exception as error:  # pint's parser raises many types (tokenize, syntax, undefined unit, ...)
        raise UnitError(f"cannot read {value!r} as a quantity ({error})", unit) from error
    if _dimensionless(unit):
        return _finite(value, _ratio_or_angle(value, quantity, unit), unit)
    try:
        if unit == "rad/s" and _HERTZ.search(value):
            result = quantity.to("Hz").magnitude * 2 * math.pi
        else:
            result = quantity.to(unit).magnitude
    except pint.errors.DimensionalityError as error:
        if quantity._units:
            raise UnitError(f"{value!r} is not in {unit} ({error})", unit) from error
        raise UnitError(f"{value!r} has no unit: write one (\"{value.strip()} {unit}\") or give a bare number, "
                        "which is SI", unit) from error
    except OverflowError as error:
        raise UnitError(f"{value!r} overflows a float (beyond 1.8e308)", unit) from error
    except (pint.errors.PintError, ValueError, TypeError, ArithmeticError) as error:
        raise UnitError(f"cannot convert {value!r} to {unit} ({error})", unit) from error
    return _finite(value, result, unit)


def _decibels(value: str) -> float:
    """A level written in dB: ``"6 dB"``, ``"6"`` (the number of dB); anything else is refused, never converted."""
    match = _DECIBEL.match(value)
    if match:
        return _float(value, match.group(1), "dB")
    if _NUMBER.match(value):
        return _float(value, value.strip(), "dB")
    raise UnitError(f"{shown(value)} is not a level in dB: give the number of dB, as 6 or \"6 dB\" (an angle or a "
                    "ratio is not read as dB)", "dB")


@functools.cache
def _dimensionless(unit: str) -> bool:
    """``unit`` is a plain ratio or an angle (pint gives both no dimension)."""
    return unit == "" or registry().Unit(unit).dimensionless


def _radians(units) -> float:
    """The power of the radian in ``units`` (1 for an angle, 0 for a ratio)."""
    return dict(registry().get_root_units(units)[1]._units).get("radian", 0)


def _ratio_or_angle(value: str, quantity, unit: str) -> float:
    """A quantity for a dimensionless or angle ``unit``: a bare number in the string is in ``unit`` (as a TOML number
    would be); otherwise an angle only for an angle, a ratio (``"%"``) only for a ratio."""
    if not quantity._units:  # "6", "2*3": no unit at all
        return quantity.magnitude
    expected, given = _radians(unit or "dimensionless"), _radians(quantity.units)
    if given != expected:
        if expected:
            raise UnitError(f"{shown(value)} is not an angle: give degrees (\"45 deg\"), radians (\"0.79 rad\") or a "
                            f"plain number of {unit}", unit)
        raise UnitError(f"{shown(value)} is an angle, not a dimensionless ratio: give a plain number (\"0.5\") or a "
                        "percentage (\"50 %\")", unit)
    try:
        return quantity.to(unit or "dimensionless").magnitude
    except OverflowError as error:
        raise UnitError(f"{value!r} overflows a float (beyond 1.8e308)", unit) from error
    except (pint.errors.PintError, ValueError, TypeError, ArithmeticError) as error:
        raise UnitError(f"cannot convert {value!r} to {unit or 'a ratio'} ({error})", unit) from error


def _float(written, number, unit: str) -> float:
    try:
        return float(number)
    except OverflowError as error:
        raise UnitError(f"{shown(written)} overflows a float (beyond 1.8e308)", unit) from error
    except (TypeError, ValueError) as error:
        raise UnitError(f"cannot read {shown(written)} as a number", unit) from error


def _finite(written, number, unit: str) -> float:
    """``number`` as a finite float; ``written`` is the value as the user wrote it, for the message."""
    result = _float(written, number, unit)
    if not math.isfinite(result):
        raise UnitError(f"{shown(written)} is not a finite number", unit)
    return result
