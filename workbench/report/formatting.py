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


#: SI unit → (the unit engineers read it in, factor from SI)
DISPLAY_UNITS = {
    "Pa": ("bar", 1e-5), "m^3/s": ("L/min", 6e4), "m": ("mm", 1e3), "m^2": ("cm²", 1e4), "m^3": ("cm³", 1e6),
    "N": ("kN", 1e-3), "rad/s": ("Hz", 1 / (2 * math.pi)), "N/m": ("kN/mm", 1e-6), "m/s": ("mm/s", 1e3),
    "A": ("mA", 1e3), "m^3/rad": ("cm³/rev", 2e6 * math.pi), "m^5/(N*s)": ("L/(min·bar)", 6e9),
    "m^3/(s*A)": ("L/(min·mA)", 60.0), "N*s/m": ("kN·s/m", 1e-3),
}


def format_display(value, unit: str) -> str:
    """``value`` (SI, in ``unit``) in the unit engineers read, or ``""`` where there is none or it is not a number.

    Examples
    --------
    >>> format_display(7e6, "Pa"), format_display(0.0015, "m^3/s"), format_display(0.5, "kg")
    ('70 bar', '90 L/min', '')
    >>> format_display([-0.05, 0.05], "A"), format_display("inf", "N/m")
    ('-50, 50 mA', '∞ kN/mm')
    """
    if unit not in DISPLAY_UNITS or isinstance(value, bool):
        return ""
    name, factor = DISPLAY_UNITS[unit]
    try:
        magnitudes = [float(v) * factor for v in (value if isinstance(value, (list, tuple)) else [value])]
    except (TypeError, ValueError):
        return ""
    if not magnitudes:
        return ""
    return f"{format_value(magnitudes if len(magnitudes) > 1 else magnitudes[0])} {name}"
