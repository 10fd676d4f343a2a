"""The sampled law of a :class:`~workbench.controllers.ServoController` as a :class:`SampledLaw` program.

It mirrors ``ServoController.law`` for a sampled controller statement by statement: the pre-filter's
output replaces the reference; the PID core (P and filtered D) on (reference, position); the
feed-forwards on the reference and the feedbacks on their signals are added in element order; then
``candidate = unsaturated + I + share·Ts·ki·e`` (share ½ for Tustin, 1 for backward Euler), the
integral clamped (no integration while the saturated output is pushed further by the error) or
back-calculated (``rate = ki·e + (current − candidate)/Tt``), ``I⁺ = I + Ts·rate`` and the output
clipped to its limits. Every state is updated from the values of the same sample.
"""

from __future__ import annotations

import dataclasses

from workbench.controllers import ServoController
from workbench.controllers.parameters import Parameter
from workbench.export.elements import constant_name, element_code
from workbench.export.errors import ExportError
from workbench.export.expressions import Expression, Named, literal, symbol
from workbench.export.naming import identifier
from workbench.export.program import (
    Choose,
    Clip,
    Comparison,
    Constant,
    ProgramBuilder,
    SampledLaw,
    Variable,
)

#: SI units and meaning of the measured signals
SIGNALS = {"reference": ("m", "position command"), "position": ("m", "measured position"),
           "velocity": ("m/s", "measured velocity"), "acceleration": ("m/s^2", "measured acceleration"),
           "pressure_a": ("Pa", "chamber A pressure"), "pressure_b": ("Pa", "chamber B pressure"),
           "load_pressure": ("Pa", "load pressure pA - pB")}
#: names of the C and Structured Text code that generated names must not take
RESERVED = {"s", "in", "current", "reset", "initialized", "math"}


def _notes(element, parameters: dict[str, Parameter], tuned: bool) -> dict[str, str]:
    """Comment words of the element's parameters: tuned (with its bounds) or fixed."""
    notes = {}
    for field in element.parameter_units:
        parameter = parameters.get(f"{element.name}.{field}")
        if parameter is not None and parameter.tunable:
            how = "tuned" if tuned else "tunable, not tuned in this run"
            notes[field] = f"{how} in [{parameter.lower:g}, {parameter.upper:g}]"
        elif parameter is not None:
            notes[field] = "fixed"
    return notes


def sampled_law(controller: ServoController, name: str, tuned: bool, notes: tuple[str, ...] = ()) -> SampledLaw:
    """The program of ``controller``'s sampled law.

    Parameters
    ----------
    controller : ServoController
        Sampled (``sample_time`` set).
    name : str
        Identifier prefix of the generated code.
    tuned : bool
        Whether the tunable parameters come from a tuning run (for the comments).
    notes : tuple of str
        Header lines.

    Examples
    --------
    >>> from workbench.controllers import PID
    >>> law = sampled_law(ServoController(pid=PID(kp=0.4), sample_time=1e-3), "demo", tuned=False)
    >>> print(law.step[0].name, "=", law.step[0].expression.text)
    pid_output = (((PID_KP * PID_SETPOINT_WEIGHT) * reference) + ((-PID_KP) * position))
    """
    if not controller.sampled:
        raise ExportError("the law of a continuous controller cannot be written sample by sample: give a sample time")
    names = {word.lower() for word in RESERVED}
    step, rest = ProgramBuilder(names), ProgramBuilder(names)
    inputs = tuple(Variable(step.claim(signal), *SIGNALS[signal]) for signal in controller.signals)
    signal = {variable.name: symbol(variable.name) for variable in inputs}
    parameters = {p.name: p for p in controller.parameters}
    sample_time = Named(controller.sample_time, "SAMPLE_TIME")
    constants = {"SAMPLE_TIME": Constant("SAMPLE_TIME", controller.sample_time, "s", "sample time Ts")}
    states, rest_values, next_values = [], [], []

    def run(element, inputs_now, inputs_at_rest, rest_output=False):
        code = element_code(element, inputs_now, inputs_at_rest, sample_time, controller.discretization, step, rest,
                            constants, _notes(element, parameters, tuned), rest_output)
        states.extend(code.states)
        rest_values.extend(code.rest)
        next_values.extend(code.next)
        return code

    try:
        reference, reference_at_rest = signal["reference"], signal["reference"]
        if controller.prefilter is not None:
            code = run(controller.prefilter, [reference], [reference], rest_output=True)
            reference, reference_at_rest = code.output, code.rest_output
        position = signal["position"]
        unsaturated = run(controller.pid, [reference, position], [reference_at_rest, position]).output
        for element in controller.feedforward:
            unsaturated = unsaturated + run(element, [reference], [reference_at_rest]).output
        for element in controller.feedbacks:
            measured = [signal[name] for name in element.signals]
            unsaturated = unsaturated + run(element, measured, measured).output
        unsaturated = step.let("unsaturated", unsaturated)
        limits = _limits(controller, constants)
        if controller.pid.has_integral:
            output = _integral(controller, step, rest, unsaturated, reference, position, limits, constants, states,
                               rest_values, next_values)
        else:
            output = step.add(Clip("command", unsaturated, *limits)) if limits else unsaturated
        for taken in [variable.name for variable in states] + list(constants):
            step.claim(taken)
    except ValueError as error:
        if isinstance(error, ExportError):
            raise
        raise ExportError(f"the controller's element names do not give distinct identifiers ({error})") from error
    law = SampledLaw(name=name, constants=(), unused=(), inputs=inputs, states=tuple(states),
                     rest=tuple(rest.statements), rest_values=tuple(rest_values), step=tuple(step.statements),
                     next_values=tuple(next_values), output=output, sample_time=controller.sample_time,
                     notes=tuple(notes))
    used = law.symbols
    unused = tuple(f"{element.name}.{field} = {getattr(element, field):g} {unit}".rstrip()
                   for element in controller.elements for field, unit in element.parameter_units.items()
                   if constant_name(element, field) not in used)
    return dataclasses.replace(law, constants=tuple(c for c in constants.values() if c.name in used), unused=unused)


def _limits(controller: ServoController, constants: dict) -> tuple[Expression, Expression] | None:
    if controller.output_limits is None:
        return None
    lower, upper = controller.output_limits
    constants["OUTPUT_LOWER"] = Constant("OUTPUT_LOWER", float(lower), "A", "lower limit of the current command")
    constants["OUTPUT_UPPER"] = Constant("OUTPUT_UPPER", float(upper), "A", "upper limit of the current command")
    return symbol("OUTPUT_LOWER"), symbol("OUTPUT_UPPER")


def _integral(controller, step: ProgramBuilder, rest: ProgramBuilder, unsaturated, reference, position, limits,
              constants, states, rest_values, next_values) -> Expression:
    """The integral of the position error with its anti-windup, as ``ServoController.law`` computes it."""
    pid = controller.pid
    prefix = identifier(pid.name)
    ki, sample_time = symbol(constant_name(pid, "ki")), symbol("SAMPLE_TIME")
    name = f"{prefix}_integral"
    states.append(Variable(name, "A", f"{pid.name}.integral, the integral action ki * integral(e dt)"))
    rest_values.append(literal(0.0))
    integral = symbol(name)
    error = step.let(f"{prefix}_error", reference - position)
    share = 0.5 if controller.discretization == "tustin" else 1.0
    candidate = step.let("candidate", unsaturated + integral + share * sample_time * ki * error)
    rate = ki * error
    if limits is not None and controller.anti_windup == "clamping":
        lower, upper = limits
        pushing = ((Comparison(candidate, ">", upper), Comparison(error, ">", literal(0.0))),
                   (Comparison(candidate, "<", lower), Comparison(error, "<", literal(0.0))))
        rate = step.add(Choose(f"{prefix}_rate", pushing, literal(0.0), rate))
        candidate = step.let("clamped_candidate", unsaturated + integral + share * sample_time * rate)
        output = step.add(Clip("command", candidate, lower, upper))
    elif limits is not None:
        output = step.add(Clip("command", candidate, *limits))
        if controller.anti_windup == "back-calculation":
            if controller.tracking_time is not None:
                constants["TRACKING_TIME"] = Constant("TRACKING_TIME", controller.tracking_time, "s",
                                                      "tracking time Tt of the back-calculation")
                tracking = symbol("TRACKING_TIME")
            else:
                tracking = symbol(constant_name(pid, "kp")) / ki
            rate = rate + (output - candidate) / tracking
        rate = step.let(f"{prefix}_rate", rate)
    else:
        output = candidate
        rate = step.let(f"{prefix}_rate", rate)
    next_values.append(step.let(f"{name}_next", integral + sample_time * rate))
    return output
