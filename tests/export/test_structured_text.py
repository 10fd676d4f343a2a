"""The Structured Text export: its structure, its constants to 17 significant digits, and its arithmetic.

No IEC 61131-3 runtime is available; besides the structural checks, the function block's body (assignments,
IF/ELSE, MIN/MAX, AND/OR) is translated line by line to Python and run on the recorded inputs against the
Python sampled law (1e-12 A absolute, as the C).
"""

from __future__ import annotations

import re

import numpy as np
import pytest
from export_harness import PRESSURE_FEEDBACK, python_controller, python_law, recorded_inputs, results_of, variant

from workbench.export import export_design

IDENTIFIER = re.compile(r"^[A-Za-z]([A-Za-z0-9]|_(?=[A-Za-z0-9]))*$")  # IEC 61131-3: no double or trailing _
SEVENTEEN_DIGITS = re.compile(r"^-?\d\.\d{16}e[+-]\d{2}$")


@pytest.fixture(scope="module")
def clamping_design(tmp_path_factory):
    """A sampled PID with derivative filter, clamping anti-windup, feed-forward, pre-filter, pressure feedback."""
    folder = tmp_path_factory.mktemp("st")
    path = variant(folder, PRESSURE_FEEDBACK, "st_pid",
                   {"ki": "4 A/(m*s)", "kd": "0.004 A*s/m", "derivative_filter_time": "2 ms", "setpoint_weight": 0.8},
                   {"output_limits": ["-30 mA", "30 mA"], "sample_time": "1 ms"},
                   feedforward=[{"kind": "velocity", "gain": "0.03 A*s/m"}], prefilter={"bandwidth": "40 rad/s"})
    results = results_of(path, tune=False)
    return results, export_design(results, "st")["st_pid_controller.st"]


def blocks(text: str) -> dict[str, list[tuple[str, str]]]:
    """``{section: [(name, declaration)]}`` of the VAR sections."""
    found = {}
    sections = r"^(VAR_INPUT|VAR_OUTPUT|VAR_TEMP|VAR CONSTANT|VAR)\n(.*?)^END_VAR"
    for section, body in re.findall(sections, text, re.M | re.S):
        found[section] = re.findall(r"^\s+(\w+) : (.*?);", body, re.M)
    return found


def test_structure_is_balanced_and_declares_every_name(clamping_design):
    results, text = clamping_design
    code = re.sub(r"\(\*.*?\*\)", "", text, flags=re.S)
    assert text.count("(*") == text.count("*)")
    assert code.count("FUNCTION_BLOCK st_pid_controller") == 1 and code.count("END_FUNCTION_BLOCK") == 1
    assert len(re.findall(r"^VAR", code, re.M)) == code.count("END_VAR") == 5
    assert len(re.findall(r"\bIF\b", code)) == code.count("END_IF;") == 2
    declared = {name for section in blocks(text).values() for name, _ in section}
    assert all(IDENTIFIER.match(name) for name in declared)
    body = code.split("END_VAR")[-1]
    used = set(re.findall(r"\b[A-Za-z_]\w*\b", re.sub(r"\d\.\d+e[+-]?\d+|\d+\.\d+", "", body)))
    keywords = {"IF", "THEN", "ELSE", "END_IF", "AND", "OR", "NOT", "MIN", "MAX", "TRUE", "END_FUNCTION_BLOCK"}
    assert used - keywords <= declared
    controller = python_controller(results)
    sections = blocks(text)
    assert [name for name, _ in sections["VAR_INPUT"]] == [*controller.signals, "reset"]
    assert [name for name, _ in sections["VAR_OUTPUT"]] == ["current"]
    assert [name for name, _ in sections["VAR"]][1:] == [name.replace(".", "_") for name in controller.state_names]


def test_constants_carry_the_results_values_to_17_digits(clamping_design):
    results, text = clamping_design
    constants = {name: declaration.split(":=")[1].strip() for name, declaration in blocks(text)["VAR CONSTANT"]}
    assert all(SEVENTEEN_DIGITS.match(value) for value in constants.values())
    for parameter in results["controller"]["parameters"]:
        name = parameter["name"].upper().replace(".", "_")
        if name in constants:
            assert float(constants[name]) == parameter["value"]
    assert float(constants["SAMPLE_TIME"]) == results["controller"]["structure"]["sample_time"]
    assert [float(constants["OUTPUT_LOWER"]), float(constants["OUTPUT_UPPER"])] == \
        results["controller"]["structure"]["output_limits"]
    assert {"PID_KP", "PID_KI", "PID_KD", "VELOCITY_FEEDFORWARD_GAIN", "PRESSURE_FEEDBACK_GAIN"} <= set(constants)


def python_of_structured_text(text: str):
    """The function block's body as a Python function ``call(v)`` of its variables ``v`` (a dict updated in place):
    ``:=`` an assignment, IF / ELSE / END_IF a block, MIN / MAX / AND / OR / NOT their Python names."""
    body = text.split("END_VAR\n")[-1].split("END_FUNCTION_BLOCK")[0]
    lines, depth = [], 1
    for line in (raw.strip() for raw in body.splitlines()):
        line = re.sub(r"\bMIN\(", "min(", re.sub(r"\bMAX\(", "max(", line))
        line = re.sub(r"\bAND\b", "and", re.sub(r"\bOR\b", "or", re.sub(r"\bNOT\b", "not", line)))
        if not line:
            continue
        if line.startswith("IF ") and line.endswith(" THEN"):
            lines.append("    " * depth + f"if {line[3:-5]}:")
            depth += 1
        elif line == "ELSE":
            lines.append("    " * (depth - 1) + "else:")
        elif line == "END_IF;":
            depth -= 1
        else:
            target, expression = line.rstrip(";").split(" := ")
            lines.append("    " * depth + f"{target} = v[{target!r}] = {expression}")
    assert depth == 1
    names = set(re.findall(r"\b[A-Za-z_]\w*\b", "\n".join(lines))) - {"v", "if", "else", "and", "or", "not", "min",
                                                                        "max", "TRUE"}
    entry = [f"    {name} = v.get({name!r})" for name in sorted(names)]
    namespace = {}
    exec(compile("\n".join(["def call(v):", *entry, *lines]), "<structured text>", "exec"), {"TRUE": True},
         namespace)
    return namespace["call"]


def test_structured_text_arithmetic_matches_python(clamping_design):
    results, text = clamping_design
    controller = python_controller(results)
    inputs = recorded_inputs(controller)
    python, _ = python_law(controller, inputs)
    call = python_of_structured_text(text)
    variables = {name: float(value.split(":=")[1]) for name, value in blocks(text)["VAR CONSTANT"]}
    variables.update(initialized=False, reset=False)
    currents = []
    for row in inputs:
        variables.update(zip(controller.signals, map(float, row)))
        call(variables)
        currents.append(variables["current"])
    lower, upper = controller.output_limits
    assert ((python <= lower) | (python >= upper)).sum() >= 10
    assert np.max(np.abs(np.array(currents) - python)) <= 1e-12
