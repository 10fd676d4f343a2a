"""The JSON Schema of design files (``workbench schema``), built from the loader's own tables.

Every key the loader (:mod:`workbench.design`) reads appears here with its type — a number in SI or a string
with a unit, a ``[low, high]`` pair, an integer with its range, one of a set of names — and nothing else is
allowed, so an editor with TOML schema support (or any JSON Schema validator, on the parsed TOML) flags a
misspelt key at its path. The units, kinds and limits come from the same tables the loader uses (``UNITS``,
the kind catalogues, ``SPECS``, the ``MAX_*`` limits): the schema cannot drift from the loader by a missing
unit or kind. It checks the shape of a file; the loader still judges the values (physical ranges,
consistency between keys, work budgets).
"""

from __future__ import annotations

import dataclasses

from workbench import controllers, plants, specs
from workbench.controllers import servo_controller
from workbench.design import (
    ACTUATORS,
    CONTENDER_KEYS,
    DYNAMICS,
    FEEDBACKS,
    FEEDFORWARDS,
    KEY_ALIASES,
    MAX_CONTENDERS,
    MAX_HORIZON,
    MAX_LTI_ORDER,
    MAX_MODEL_ERRORS,
    MAX_MULTISTART,
    MAX_NAME,
    MAX_POSITIONS,
    MAX_PUBLISHED,
    MAX_RETRIES,
    MAX_SEED,
    MAX_SPECS,
    MAX_SUBSTEPS,
    MAX_TABLES,
    PAIR_FIELDS,
    SPEC_FIELDS,
    TEXT_FIELDS,
    UNITS,
    VALVES,
    MonteCarloSettings,
    PositionServoRequirements,
)
from workbench.tuning.problem import Objective

DIALECT = "https://json-schema.org/draft/2020-12/schema"


def quantity(unit: str) -> dict:
    """A number in SI, or a string with a unit (``"210 bar"``)."""
    return {"description": f"a number in SI ({unit or 'dimensionless'}) or a string with a unit",
            "anyOf": [{"type": "number"}, {"type": "string", "maxLength": 80}]}


def pair(unit: str) -> dict:
    """A ``[low, high]`` pair of quantities."""
    return {"type": "array", "items": quantity(unit), "minItems": 2, "maxItems": 2}


def integer(minimum: int = 0, maximum: int = MAX_SEED) -> dict:
    return {"type": "integer", "minimum": minimum, "maximum": maximum}


def table(properties: dict, required=()) -> dict:
    """A TOML table with exactly these keys (the required ones first in ``required``) and their second spellings
    (:data:`~workbench.design.KEY_ALIASES`)."""
    properties = {**properties, **{alias: properties[name] for alias, name in KEY_ALIASES.items() if name in properties}}
    block = {"type": "object", "properties": properties, "additionalProperties": False}
    if required:
        block["required"] = list(required)
    return block


def _required(cls) -> list[str]:
    """The fields of ``UNITS[cls]`` without a default: the keys a design file must give."""
    return [f.name for f in dataclasses.fields(cls) if f.default is dataclasses.MISSING
            and f.default_factory is dataclasses.MISSING and f.name in UNITS[cls]]


def component(cls, kind: str | None = None, **extra) -> dict:
    """A plant component: every field of ``UNITS[cls]`` as a quantity (``kind`` fixed when given)."""
    properties = {name: quantity(unit) for name, unit in UNITS[cls].items()}
    if kind is not None:
        properties["kind"] = {"const": kind}
    properties.update(extra)
    return table(properties, _required(cls) + (["kind"] if kind is not None else []))


def tunable(unit: str) -> dict:
    """A controller gain: a quantity, or ``{value, bounds}`` to tune it."""
    fixed = quantity(unit)
    return {"description": f"{fixed['description']}, or {{value, bounds}} to tune it",
            "if": {"type": "object"}, "then": table({"value": fixed, "bounds": pair(unit)}, ["value"]),
            "else": fixed}


def element(cls, kind: str | None = None) -> dict:
    """A controller element: its tunable parameters take ``{value, bounds}``; ``name`` and ``kind`` as text."""
    properties = {name: tunable(unit) if name in cls.parameter_units else quantity(unit)
                  for name, unit in UNITS[cls].items()}
    properties["name"] = {"type": "string"}
    properties["kind"] = {"const": kind} if kind is not None else {"type": "string"}
    return table(properties, _required(cls) + (["kind"] if kind is not None else []))


def by_kind(branches: dict[str, dict]) -> dict:
    """A table whose ``kind`` selects its schema: an unknown kind is named as such, and a wrong key is reported
    against the schema of the kind given (not as "valid under none of the kinds")."""
    return {"type": "object", "required": ["kind"], "properties": {"kind": {"enum": list(branches)}},
            "allOf": [{"if": {"properties": {"kind": {"const": kind}}}, "then": branch}
                      for kind, branch in branches.items()]}


def one_of(catalogue: dict, build) -> dict:
    """One table per kind of ``catalogue`` (name → class), told apart by ``kind``."""
    return by_kind({kind: build(cls, kind) for kind, cls in catalogue.items()})


def _spec(cls) -> dict:
    names = {f.name for f in dataclasses.fields(cls)}
    properties = {"kind": {"const": cls.kind}, "limit": quantity(cls.unit), "hard": {"type": "boolean"}}
    for name in TEXT_FIELDS & names:
        properties[name] = ({"enum": list(specs.frequency.CHANNELS)} if name == "channel" else {"type": "string"})
    for name, unit in SPEC_FIELDS.get(cls.kind, {}).items():
        properties[name] = pair(unit) if name in PAIR_FIELDS else quantity(unit)
    limit = next(f for f in dataclasses.fields(cls) if f.name == "limit")
    required = ["kind"] + (["limit"] if limit.default is dataclasses.MISSING else [])
    return table(properties, required)


def _plant() -> dict:
    valve = one_of(VALVES, lambda cls, kind: component(cls, kind, dynamics=one_of(DYNAMICS, component)))
    servo = table({"kind": {"const": "valve_controlled"}, "valve": valve, "actuator": one_of(ACTUATORS, component),
                   "load": component(plants.MassLoad), "fluid": component(plants.Fluid),
                   "supply_pressure": quantity("Pa"), "transducer_gain": quantity("V/m")},
                  ["valve", "actuator", "load", "fluid", "supply_pressure"])
    numbers = {"type": "array", "items": {"type": "number"}, "minItems": 1, "maxItems": MAX_LTI_ORDER + 1}
    roots = {"type": "array", "maxItems": MAX_LTI_ORDER + 1, "items": {"anyOf": [
        {"type": "number"}, {"type": "array", "items": {"type": "number"}, "minItems": 2, "maxItems": 2}]}}
    matrix = {"type": "array", "minItems": 1, "maxItems": MAX_LTI_ORDER,
              "items": {"type": "array", "items": {"type": "number"}, "minItems": 1, "maxItems": MAX_LTI_ORDER}}
    lti = table({"kind": {"const": "lti"}, "numerator": numbers, "denominator": numbers, "zeros": roots,
                 "poles": roots, "gain": quantity(""), "A": matrix, "B": matrix, "C": matrix, "D": matrix}, ["kind"])
    return {"if": {"properties": {"kind": {"const": "lti"}}, "required": ["kind"]}, "then": lti, "else": servo}


def _controller() -> dict:
    limited = {"type": "array", "maxItems": MAX_TABLES}
    return table({
        "pid": element(controllers.PID),
        "feedforward": {**limited, "items": one_of(FEEDFORWARDS, lambda cls, kind: element(cls, kind))},
        "feedbacks": {**limited, "items": one_of(FEEDBACKS, lambda cls, kind: element(cls, kind))},
        "prefilter": element(controllers.PreFilter), "output_limits": pair("A"),
        "anti_windup": {"enum": list(servo_controller.ANTI_WINDUP)}, "tracking_time": quantity("s"),
        "sample_time": quantity("s"), "discretization": {"enum": list(servo_controller.DISCRETIZATIONS)},
    }, ["pid"])


def _contender(kind: str) -> dict:
    properties = {key: quantity(unit) for key, unit in CONTENDER_KEYS[kind].items()}
    properties.update(kind={"const": kind}, name={"type": "string"})
    if kind == "adaptive_backstepping_sliding_mode":
        properties.update(bulk_modulus_range=pair("Pa"), leakage_range=pair(""))
    if kind.endswith("_mpc"):
        properties.update(horizon=integer(1, MAX_HORIZON), pressure_limits=pair("Pa"), position_limits=pair("m"),
                          preview={"type": "boolean"})
    else:
        properties["switching"] = {"enum": ["tanh", "saturation"]}
    if kind == "nonlinear_mpc":
        properties["substeps"] = integer(1, MAX_SUBSTEPS)
    return table(properties, ["kind"])


def _spreads() -> dict:
    """``[monte_carlo.parameters]``: a servo path (``"fluid.bulk_modulus"``) → its distribution."""
    spreads = {"uniform": table({"distribution": {"const": "uniform"}, "range": pair("the parameter's")},
                                ["distribution", "range"]),
               "normal": table({"distribution": {"const": "normal"}, "mean": quantity("the parameter's"),
                                "std": quantity("the parameter's")}, ["distribution", "mean", "std"]),
               "log_normal": table({"distribution": {"const": "log_normal"}, "median": quantity("the parameter's"),
                                    "factor": {"type": "number", "minimum": 1}}, ["distribution", "median", "factor"]),
               "choice": table({"distribution": {"const": "choice"},
                                "values": {"type": "array", "items": quantity("the parameter's"), "minItems": 1,
                                           "maxItems": MAX_TABLES}}, ["distribution", "values"])}
    selected = {"type": "object", "required": ["distribution"], "properties": {"distribution": {"enum": list(spreads)}},
                "allOf": [{"if": {"properties": {"distribution": {"const": kind}}}, "then": branch}
                          for kind, branch in spreads.items()]}
    return {"type": "object", "maxProperties": MAX_TABLES, "additionalProperties": selected,
            "propertyNames": {"pattern": r"^[a-z_]+(\.[a-z_]+)*$"}}


def _comparison() -> dict:
    def case(*keys):
        return table({key: quantity(unit) for key, unit in keys}, [key for key, _ in keys])
    return table({
        "sine": case(("amplitude", "m"), ("frequency", "Hz"), ("duration", "s")),
        "trapezoid": case(("distance", "m"), ("max_velocity", "m/s"), ("max_acceleration", "m/s^2"), ("smoothing", "s"),
                          ("duration", "s")),
        "load_step": case(("force", "N"), ("time", "s"), ("duration", "s")),
        "controllers": {"type": "array", "maxItems": MAX_CONTENDERS,
                        "items": by_kind({kind: _contender(kind) for kind in CONTENDER_KEYS})},
        "model_errors": {"type": "array", "maxItems": MAX_MODEL_ERRORS,
                         "items": {"type": "array", "items": {"type": "number"}, "minItems": 2, "maxItems": 2}},
    })


def design_schema() -> dict:
    """The JSON Schema (draft 2020-12) of a parsed design file."""
    requirements = component(PositionServoRequirements, valve_dynamics=one_of(DYNAMICS, component))
    return {
        "$schema": DIALECT, "title": "workbench design file", "type": "object", "additionalProperties": False,
        "oneOf": [{"required": ["requirements"], "not": {"required": ["plant"]}},
                  {"required": ["plant"], "not": {"required": ["requirements"]}}],
        "required": ["design", "controller"],
        "properties": {
            "design": table({"name": {"type": "string", "pattern": "^[A-Za-z0-9_-]+$", "maxLength": MAX_NAME},
                             "title": {"type": "string"}, "description": {"type": "string"}}, ["name"]),
            "requirements": requirements,
            "plant": _plant(),
            "controller": _controller(),
            "specs": {"type": "array", "maxItems": MAX_SPECS,
                      "items": by_kind({cls.kind: _spec(cls) for cls in specs.SPECS.values()})},
            "scenarios": table({"positions": {"type": "array", "items": quantity("m"), "minItems": 1,
                                              "maxItems": MAX_POSITIONS},
                                "load_force": quantity("N"), "step": quantity("m"), "duration": quantity("s")}),
            "tuner": table({"enabled": {"type": "boolean"}, "objective": {"enum": list(Objective.KINDS)},
                            "multistart": integer(0, MAX_MULTISTART), "seed": integer(),
                            "max_retries": integer(0, MAX_RETRIES)}),
            "monte_carlo": table({"draws": integer(1, MonteCarloSettings.MAX_DRAWS), "seed": integer(),
                                  "bulk_modulus": pair("Pa"), "mass": pair("kg"), "centre_leakage": pair("m^5/(N*s)"),
                                  "required_pass_rate": quantity(""), "robust": {"type": "boolean"},
                                  "training_draws": integer(1, MonteCarloSettings.MAX_TRAINING_DRAWS),
                                  "parameters": _spreads()}),
            "published": {"type": "array", "maxItems": MAX_PUBLISHED, "items": table(
                {"quantity": {"type": "string"}, "value": quantity("the unit given"), "unit": {"type": "string"},
                 "tolerance": quantity(""), "note": {"type": "string"}}, ["quantity", "value"])},
            "comparison": _comparison(),
        },
    }
