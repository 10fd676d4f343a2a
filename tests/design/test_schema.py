"""`workbench schema`: the JSON Schema of design files validates every shipped design and names a wrong key's path."""

import contextlib
import copy
import io
import json
import tomllib
from pathlib import Path

import jsonschema
import pytest
from jsonschema.exceptions import best_match

from workbench.cli import main

DESIGNS = sorted((Path(__file__).parents[2] / "designs").glob("*.toml"))


@pytest.fixture(scope="module")
def schema():
    """The schema as `workbench schema` prints it."""
    printed = io.StringIO()
    with contextlib.redirect_stdout(printed):
        assert main(["schema"]) == 0
    schema = json.loads(printed.getvalue())
    jsonschema.Draft202012Validator.check_schema(schema)
    return jsonschema.Draft202012Validator(schema)


@pytest.mark.parametrize("path", DESIGNS, ids=lambda p: p.stem)
def test_every_shipped_design_is_valid(schema, path):
    assert list(schema.iter_errors(tomllib.loads(path.read_text(encoding="utf-8")))) == []


BASE = "rydberg_appendix1_acceleration_feedback"


@pytest.mark.parametrize("mutate, path, message", [
    (lambda d: d["requirements"].update(suply_pressure="210 bar"), "$.requirements", "'suply_pressure' was unexpected"),
    (lambda d: d["specs"][0].update(limt="6 dB"), "$.specs[0]", "'limt' was unexpected"),
    (lambda d: d["controller"]["feedbacks"][0].update(kind="acceleraton"), "$.controller.feedbacks[0].kind",
     "'acceleraton' is not one of"),
    (lambda d: d["comparison"]["controllers"][1].update(horizon=1000), "$.comparison.controllers[1].horizon",
     "greater than the maximum of 200"),
    (lambda d: d["controller"]["pid"]["kp"].update(bound=[1, 2]), "$.controller.pid.kp", "'bound' was unexpected"),
    (lambda d: d["tuner"].update(objective="speed"), "$.tuner.objective", "'speed' is not one of"),
    (lambda d: d["requirements"]["valve_dynamics"].update(kind="third_order"),
     "$.requirements.valve_dynamics.kind", "'third_order' is not one of"),
    (lambda d: d.update(plant={"kind": "lti", "numerator": [1.0], "denominator": [1.0, 1.0]}), "$",
     "is not valid under any of the given schemas"),  # both [requirements] and [plant]
])
def test_a_mutated_design_is_rejected_at_its_key(schema, mutate, path, message):
    data = copy.deepcopy(tomllib.loads((DESIGNS[0].parent / f"{BASE}.toml").read_text(encoding="utf-8")))
    mutate(data)
    error = best_match(schema.iter_errors(data))
    assert error is not None and error.json_path == path and message in error.message
