"""Number and unit text for reports: 4 significant digits, ``×10ⁿ`` exponents, ∞ for ``"inf"``."""

from __future__ import annotations

import math
import numbers
import re

SUPERSCRIPTS = str.maketrans("-0123456789", "⁻⁰¹²³⁴⁵⁶⁷⁸⁹")
NON_FINITE = {"inf": "∞", "-inf": "-∞", "nan": "—"}  # NaN: not defined (ω₁₈₀ of an infinite margin)


def format_value(value) -> str:
    """A results value as table text: 4 significant digits, ``×10ⁿ`` exponents, ∞ for ``"inf"``.

    Examples
    --------
    >>> [format_value(v) for v in (94.2809, 1.197e-11, 4.0e6, 12, "inf", -math.inf, None, True, "rk4")]
    ['94.28', '1.197×10⁻¹¹', '4×10⁶', '12', '∞', '-∞', '—', 'yes', 'rk4']
    >>> format_value([0.05, "inf"]), format_value([])
    ('0.05, ∞', '—')
    """
    if value is None:
        return "—"
    if isinstance(value, bool):
        return "yes" if value else "no"
    if isinstance(value, str):
        return NON_FINITE.get(value, value)
    if isinstance(value, (list, tuple)):
        return ", ".join(format_value(v) for v in value) or format_value(None)
    if isinstance(value, numbers.Integral) or not isinstance(value, numbers.Real):
        return str(value)
    if not math.isfinite(value):
        return format_value(str(float(value)))
    mantissa, _, exponent = f"{value:.4g}".partition("e")
    return f"{mantissa}×10{str(int(exponent)).translate(SUPERSCRIPTS)}" if exponent else mantissa


def format_percent(fraction) -> str:
    """A fraction as a percentage with 4 significant digits.

    Examples
    --------
    >>> format_percent(0.0023), format_percent("inf"), format_percent(None)
    ('0.23 %', '∞ %', '—')
    """
    if fraction is None:
        return format_value(None)
    return f"{format_value(100.0 * float(fraction))} %"


def format_unit(unit: str) -> str:
    """An ASCII unit string with superscript powers and a centred dot.

    Examples
    --------
    >>> format_unit("m^5/(N*s)"), format_unit("m^-1")
    ('m⁵/(N·s)', 'm⁻¹')
    """
    return re.sub(r"\^(-?\d+)", lambda power: power[1].translate(SUPERSCRIPTS), unit.replace("*", "·"))
