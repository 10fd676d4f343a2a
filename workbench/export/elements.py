"""One linear element of a :class:`~workbench.controllers.ServoController` in generated code.

The element's own ``matrices`` run on :class:`~workbench.export.expressions.Named` numbers, so the
generated arithmetic is the element's; :func:`discretize` mirrors the sampled controller's Tustin /
backward-Euler step (``workbench.controllers.servo_controller._discretize``) operation by operation:
``M = I − h·A``, ``Ad = M⁻¹·(I + (Ts − h)·A)``, ``Bd = (M⁻¹·B)·Ts``, ``Cd = C·M⁻¹``, ``Dd = D + h·(Cd·B)``
with ``h = Ts/2`` (Tustin) or ``Ts`` (backward Euler), the 2×2 inverse by its adjugate as CasADi forms it.
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass

from workbench.controllers.blocks import LinearElement
from workbench.export.errors import ExportError
from workbench.export.expressions import Expression, Named, as_expression, literal, symbol
from workbench.export.naming import identifier
from workbench.export.program import Constant, ProgramBuilder, Variable


def field_units(element: LinearElement) -> dict[str, str]:
    """SI units of the element's numeric fields (the design file's table, then the element's parameters)."""
    from workbench.design import UNITS
    return {**UNITS.get(type(element), {}), **element.parameter_units}


def constant_name(element: LinearElement, field: str) -> str:
    """The constant of an element's field in generated code: ``PID_KP``, ``PRESSURE_FEEDBACK_GAIN``."""
    return f"{identifier(element.name)}_{identifier(field)}".upper()


def named_copy(element: LinearElement, notes: dict[str, str]) -> tuple[LinearElement, dict, list[Constant]]:
    """The element with every numeric field a :class:`Named` constant ``<ELEMENT>_<FIELD>``.

    Parameters
    ----------
    element : LinearElement
    notes : dict
        Extra words for a parameter's comment by field name (tuned, bounds).

    Returns
    -------
    copy : LinearElement
        Equal in value, symbolic in arithmetic.
    values : dict
        The parameter values to pass to ``copy.matrices``.
    constants : list of Constant
    """
    units = field_units(element)
    fields, constants = {}, []
    for field in dataclasses.fields(element):
        value = getattr(element, field.name)
        if field.name in ("bounds", "name") or isinstance(value, bool) or not isinstance(value, (int, float)):
            continue
        name = constant_name(element, field.name)
        fields[field.name] = Named(float(value), name)
        note = f"{element.name}.{field.name}" + (f", {notes[field.name]}" if field.name in notes else "")
        constants.append(Constant(name, float(value), units.get(field.name, ""), note))
    copy = dataclasses.replace(element, **fields)
    return copy, {name: fields[name] for name in element.parameter_units}, constants


def _product(left: list, right: list) -> list:
    """``left @ right`` of nested lists, each entry summed in index order as CasADi's ``mtimes`` does."""
    return [[_dot(row, [line[j] for line in right]) for j in range(len(right[0]))] for row in left]


def _dot(row, column) -> Expression:
    total = None
    for a, b in zip(row, column):
        term = as_expression(a) * b
        total = term if total is None else total + term
    return total if total is not None else literal(0.0)


def _inverse(matrix: list, builder: ProgramBuilder, prefix: str) -> list:
    """``matrix⁻¹`` for 1×1 and 2×2, as ``casadi.inv`` forms it (``1/a``; adjugate over the determinant)."""
    if len(matrix) == 1:
        return [[builder.let(f"{prefix}_inverse_0_0", 1.0 / as_expression(matrix[0][0]))]]
    (a, b), (c, d) = [[builder.let(f"{prefix}_implicit_{i}_{j}", as_expression(matrix[i][j])) for j in range(2)]
                      for i in range(2)]
    det = builder.let(f"{prefix}_determinant", a * d - b * c)
    entries = [[d / det, -(b / det)], [-(c / det), a / det]]
    return [[builder.let(f"{prefix}_inverse_{i}_{j}", entries[i][j]) for j in range(2)] for i in range(2)]


def discretize(matrices, n: int, sample_time: Named, method: str, builder: ProgramBuilder, prefix: str):
    """``(Ad, Bd, Cd, Dd)`` of an element with ``n`` (1 or 2) states, as locals of ``builder``."""
    a, b, c, d = matrices.a, matrices.b, matrices.c, matrices.d
    half = 0.5 if method == "tustin" else 1.0
    implicit, explicit = half * sample_time, (1 - half) * sample_time
    eye = [[1.0 if i == j else 0.0 for j in range(n)] for i in range(n)]
    inverse = _inverse([[eye[i][j] - implicit * a[i][j] for j in range(n)] for i in range(n)], builder, prefix)
    ad = _product(inverse, [[eye[i][j] + explicit * a[i][j] for j in range(n)] for i in range(n)])
    bd = [[entry * sample_time for entry in row] for row in _product(inverse, b)]
    cd = _product(c, inverse)

    def name(kind, rows):
        return [[builder.let(f"{prefix}_{kind}_{i}_{j}", entry) for j, entry in enumerate(row)]
                for i, row in enumerate(rows)]

    ad, bd, cd = name("ad", ad), name("bd", bd), name("cd", cd)
    dd = name("dd", [[as_expression(d[0][j]) + implicit * entry for j, entry in enumerate(_product(cd, b)[0])]])
    return ad, bd, cd, dd


@dataclass
class ElementCode:
    """An element in generated code: its output in one sample and at rest, its states at rest and next."""

    output: Expression
    rest_output: Expression | None
    states: list[Variable]
    rest: list[Expression]
    next: list[Expression]


def element_code(element: LinearElement, inputs: list[Expression], rest_inputs: list[Expression],
                 sample_time: Named, method: str, step: ProgramBuilder, rest: ProgramBuilder,
                 constants: dict[str, Constant], notes: dict[str, str], rest_output: bool = False) -> ElementCode:
    """Generate one element: ``u = Cd·x + Dd·s``, ``x⁺ = Ad·x + Bd·s`` (just ``u = D·s`` without states).

    The rest state solves ``A·x + B·s = 0`` (the sampled element's rest ``x = Ad·x + Bd·s`` is the same
    point for both discretizations), so a filter starts charged, as ``ServoController.initial_state``
    starts it; with ``rest_output`` the element's output at rest is returned too (the pre-filter's,
    which feeds the elements downstream).
    """
    copy, values, named = named_copy(element, notes)
    constants.update((constant.name, constant) for constant in named)
    prefix = identifier(element.name)
    try:
        matrices = copy.matrices(values)
    except TypeError as error:
        raise ExportError(f"the {type(element).__name__} {element.name!r} computes its matrices with operations "
                          f"the exporter cannot write ({error})") from error
    n = len(element.state_names)
    if n > 2:
        raise ExportError(f"the {type(element).__name__} {element.name!r} has {n} states; the exporter writes "
                          "elements of at most 2")
    if n == 0:
        output = step.let(f"{prefix}_output", _dot(matrices.d[0], inputs))
        held = rest.let(f"{prefix}_rest_output", _dot(matrices.d[0], rest_inputs)) if rest_output else None
        return ElementCode(output, held, [], [], [])
    names = [identifier(f"{element.name}_{state}") for state in element.state_names]
    states = [Variable(name, "", f"{element.name}.{state}, a state of the {type(element).__name__}")
              for name, state in zip(names, element.state_names)]
    ad, bd, cd, dd = discretize(matrices, n, sample_time, method, step, prefix)
    x = [symbol(name) for name in names]
    output = step.let(f"{prefix}_output", _dot(cd[0], x) + _dot(dd[0], inputs))
    following = [step.let(f"{name}_next", _dot(ad[i], x) + _dot(bd[i], inputs)) for i, name in enumerate(names)]
    at_rest = _rest(matrices, n, rest_inputs, rest, names)
    held = None
    if rest_output:
        held = rest.let(f"{prefix}_rest_output", _dot(matrices.c[0], at_rest) + _dot(matrices.d[0], rest_inputs))
    return ElementCode(output, held, states, at_rest, following)


def _rest(matrices, n: int, inputs: list[Expression], builder: ProgramBuilder, names: list[str]) -> list[Expression]:
    """``x = A⁻¹·(−B·s)``: the element's states at rest with constant inputs."""
    a = [[as_expression(entry) for entry in row] for row in matrices.a]
    pushed = [-_dot(matrices.b[i], inputs) for i in range(n)]
    if n == 1:
        return [builder.let(f"{names[0]}_rest", pushed[0] / a[0][0])]
    det = builder.let(f"{names[0]}_rest_determinant", a[0][0] * a[1][1] - a[0][1] * a[1][0])
    first = (pushed[0] * a[1][1] - a[0][1] * pushed[1]) / det
    second = (a[0][0] * pushed[1] - pushed[0] * a[1][0]) / det
    return [builder.let(f"{names[0]}_rest", first), builder.let(f"{names[1]}_rest", second)]
