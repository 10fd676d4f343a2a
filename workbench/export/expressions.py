"""Expressions of generated code: the third face of a controller element, beside floats and CasADi symbols.

An element's ``matrices`` written for floats and CasADi symbols also runs on :class:`Named` numbers
(floats that remember the constant they stand for): every operation on them builds an
:class:`Expression`, the text of the same arithmetic in the same order. Operations on two plain
numbers are folded, as CasADi folds them, and ``x·1``, ``x·0``, ``x + 0``, ``0/x`` are simplified as CasADi
simplifies them (exactly, for finite values). The text is valid C99 and IEC 61131-3 Structured Text:
``+ - * /``, parentheses, identifiers and literals with a decimal point.

Examples
--------
>>> kp = Named(0.4, "PID_KP")
>>> (kp * 1.0 - 2 * kp).text
'(PID_KP - (2.0 * PID_KP))'
>>> literal(1e-10).text
'1.0e-10'
"""

from __future__ import annotations

import operator

_OPERATIONS = {"+": operator.add, "-": operator.sub, "*": operator.mul, "/": operator.truediv}


def number_text(value: float) -> str:
    """The shortest text that reads back as ``value``, always with a decimal point (Structured Text needs one)."""
    text = repr(float(value))
    mantissa, _, exponent = text.partition("e")
    if "." not in mantissa:
        mantissa += ".0"
    return f"{mantissa}e{exponent}" if exponent else mantissa


def full_number_text(value: float) -> str:
    """``value`` with 17 significant digits (``4.1285264622670960e-01``): the constants of generated code."""
    return f"{float(value):.16e}"


class Arithmetic:
    """The four operators of generated code, on either side: each builds an :class:`Expression` (:func:`binary`)."""

    def __add__(self, other):
        return binary("+", self, other)

    def __radd__(self, other):
        return binary("+", other, self)

    def __sub__(self, other):
        return binary("-", self, other)

    def __rsub__(self, other):
        return binary("-", other, self)

    def __mul__(self, other):
        return binary("*", self, other)

    def __rmul__(self, other):
        return binary("*", other, self)

    def __truediv__(self, other):
        return binary("/", self, other)

    def __rtruediv__(self, other):
        return binary("/", other, self)


class Expression(Arithmetic):
    """An arithmetic expression of generated code.

    Attributes
    ----------
    text : str
        Fully parenthesized C / Structured Text.
    value : float or None
        The number, for a literal; ``None`` otherwise.
    symbols : frozenset of str
        Identifiers the expression reads.
    """

    __slots__ = ("text", "value", "symbols")

    def __init__(self, text: str, value: float | None = None, symbols: frozenset = frozenset()):
        self.text, self.value, self.symbols = text, value, symbols

    def __repr__(self) -> str:
        return f"Expression({self.text!r})"

    def is_literal(self, number: float | None = None) -> bool:
        return self.value is not None and (number is None or self.value == number)

    def __neg__(self):
        if self.is_literal():
            return literal(-self.value)
        return Expression(f"(-{self.text})", None, self.symbols)

    def __pos__(self):
        return self


class Named(Arithmetic, float):
    """A number that stands for the constant ``symbol`` of generated code: compares as a float, computes as text."""

    def __new__(cls, value: float, symbol: str):
        number = super().__new__(cls, value)
        number.symbol = symbol
        return number

    @property
    def expression(self) -> Expression:
        return symbol(self.symbol)

    def __neg__(self):
        return -self.expression

    def __pos__(self):
        return self.expression


def literal(value: float) -> Expression:
    """A number of the generated code (negative ones in parentheses)."""
    value = float(value)
    text = number_text(value)
    return Expression(f"({text})" if text.startswith("-") else text, value)


def symbol(name: str) -> Expression:
    """An identifier of the generated code (a constant, an input, a state or a local)."""
    return Expression(name, None, frozenset((name,)))


def as_expression(value) -> Expression:
    """``value`` (an Expression, a Named number or a plain number) as an Expression."""
    if isinstance(value, Expression):
        return value
    if isinstance(value, Named):
        return value.expression
    if isinstance(value, (int, float)) and not isinstance(value, bool):
        return literal(value)
    raise TypeError(f"{type(value).__name__} is not a number of generated code")


def binary(operation: str, left, right) -> Expression:
    """``left operation right``: folded for two literals, simplified for the literals 0 and 1."""
    a, b = as_expression(left), as_expression(right)
    if a.is_literal() and b.is_literal():
        return literal(_OPERATIONS[operation](a.value, b.value))
    if operation == "*":
        if a.is_literal(0.0) or b.is_literal(0.0):
            return literal(0.0)
        if a.is_literal(1.0) or b.is_literal(1.0):
            return b if a.is_literal(1.0) else a
    elif operation == "+" and (a.is_literal(0.0) or b.is_literal(0.0)):
        return b if a.is_literal(0.0) else a
    elif operation == "-" and (a.is_literal(0.0) or b.is_literal(0.0)):
        return a if b.is_literal(0.0) else -b
    elif operation == "/" and (a.is_literal(0.0) or b.is_literal(1.0)):
        return a
    return Expression(f"({a.text} {operation} {b.text})", None, a.symbols | b.symbols)
