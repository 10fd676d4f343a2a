"""The sampled control law as a small program, independent of the language it is written in.

A :class:`SampledLaw` holds the constants (gains with their SI units), the inputs, the states with
the statements that put them at rest, and the statements of one sample: local definitions
(:class:`Let`), the output saturation (:class:`Clip`) and the anti-windup choice (:class:`Choose`).
The C and Structured Text writers render the same statements, so both compute the same arithmetic.
"""

from __future__ import annotations

from dataclasses import dataclass

from workbench.export.expressions import Expression, symbol


@dataclass(frozen=True)
class Constant:
    """A named constant: a gain or a structural value of the design.

    Attributes
    ----------
    name : str
        Identifier (upper case).
    value : float
        SI value.
    unit : str
        SI unit, ``""`` for a dimensionless one.
    note : str
        What it is (the workbench parameter name, whether it was tuned and its bounds).
    """

    name: str
    value: float
    unit: str
    note: str


@dataclass(frozen=True)
class Variable:
    """An input or a state of the law: identifier, SI unit and what it is."""

    name: str
    unit: str
    note: str


@dataclass(frozen=True)
class Let:
    """``name = expression`` (a local of one evaluation)."""

    name: str
    expression: Expression


@dataclass(frozen=True)
class Clip:
    """``name = min(max(expression, lower), upper)``: the output saturation."""

    name: str
    expression: Expression
    lower: Expression
    upper: Expression


@dataclass(frozen=True)
class Comparison:
    """``left operator right`` with ``operator`` ``">"`` or ``"<"``."""

    left: Expression
    operator: str
    right: Expression


@dataclass(frozen=True)
class Choose:
    """``name = when_true if condition else when_false``; ``condition`` is an OR of ANDs of comparisons."""

    name: str
    condition: tuple[tuple[Comparison, ...], ...]
    when_true: Expression
    when_false: Expression


Statement = Let | Clip | Choose


@dataclass(frozen=True)
class SampledLaw:
    """One sampled controller as a program.

    Attributes
    ----------
    name : str
        Identifier prefix of the generated code (the design name).
    constants : tuple of Constant
        Every constant the statements read, in order of first use.
    unused : tuple of str
        Lines naming the design parameters the law does not read (e.g. ``kd`` without derivative action).
    inputs : tuple of Variable
        Measured signals, reference first.
    states : tuple of Variable
    rest : tuple of Statement
        Statements before :attr:`rest_values`.
    rest_values : tuple of Expression
        Every state at rest with the inputs (filters charged, the integral empty), in :attr:`states` order.
    step : tuple of Statement
        One sample, read from the inputs and the states.
    next_values : tuple of Expression
        The states of the next sample, in :attr:`states` order.
    output : Expression
        The saturated current command, A.
    sample_time : float
        s.
    notes : tuple of str
        Header lines: design, verdict, provenance, discretization.
    """

    name: str
    constants: tuple[Constant, ...]
    unused: tuple[str, ...]
    inputs: tuple[Variable, ...]
    states: tuple[Variable, ...]
    rest: tuple[Statement, ...]
    rest_values: tuple[Expression, ...]
    step: tuple[Statement, ...]
    next_values: tuple[Expression, ...]
    output: Expression
    sample_time: float
    notes: tuple[str, ...]

    @property
    def locals(self) -> tuple[str, ...]:
        """Every local the statements define, in order."""
        return tuple(statement.name for statement in self.rest + self.step)

    @property
    def symbols(self) -> frozenset[str]:
        """Every identifier the statements and values read."""
        return reads(self.rest, self.rest_values) | reads(self.step, self.next_values + (self.output,))


def reads(statements, values=()) -> frozenset[str]:
    """Identifiers read by ``statements`` and the expressions ``values``."""
    names = set()
    for statement in statements:
        if isinstance(statement, Choose):
            names |= statement.when_true.symbols | statement.when_false.symbols
            for conjunction in statement.condition:
                for comparison in conjunction:
                    names |= comparison.left.symbols | comparison.right.symbols
        elif isinstance(statement, Clip):
            names |= statement.expression.symbols | statement.lower.symbols | statement.upper.symbols
        else:
            names |= statement.expression.symbols
    for value in values:
        names |= value.symbols
    return frozenset(names)


class ProgramBuilder:
    """Collects the statements of one part of the program (rest or step); names are unique across ``names``.

    Parameters
    ----------
    names : set of str
        Names claimed so far, lower case (Structured Text is case-insensitive), shared by the parts.
    """

    def __init__(self, names: set[str]):
        self.statements: list[Statement] = []
        self._names = names

    def claim(self, name: str) -> str:
        """Reserve ``name``; a name defined twice is an error of the exporter."""
        if name.lower() in self._names:
            raise ValueError(f"the generated name {name!r} is defined twice")
        self._names.add(name.lower())
        return name

    def let(self, name: str, expression: Expression) -> Expression:
        """Define the local ``name``; a literal or a bare identifier is returned as it is, with no statement."""
        if expression.is_literal() or expression.text in expression.symbols:
            return expression
        return self.add(Let(name, expression))

    def add(self, statement: Statement) -> Expression:
        """Append ``statement``; its name, as an expression."""
        self.statements.append(statement)
        return symbol(self.claim(statement.name))
