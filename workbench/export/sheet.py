"""The parameter sheet of a designed controller, as CSV or JSON, from the results alone.

Every controller parameter with its SI value and unit, whether it is tunable and was tuned in this run,
its bounds and the bound it ended on, plus the design's name, verdict, the SHA-256 of its design file,
the sample time and the output limits. Numbers are written so that they read back exactly.
"""

from __future__ import annotations

import csv
import io
import json

from workbench.export.source import controller_block

SCHEMA = "workbench.parameter_sheet/1"
COLUMNS = ("name", "value", "unit", "tunable", "tuned", "lower", "upper", "at_bound")


def parameter_sheet(results: dict) -> dict:
    """The sheet as a dictionary (the JSON export).

    Examples
    --------
    >>> results = {"design": {"name": "demo"}, "passed": True, "tuning": None, "controller": {
    ...     "kind": "ServoController", "structure": {"output_limits": None, "sample_time": 0.001},
    ...     "parameters": [{"name": "pid.kp", "value": 0.4, "unit": "A/m", "tunable": False}]}}
    >>> parameter_sheet(results)["parameters"][0]["tuned"]
    False
    """
    block = controller_block(results)
    structure = block.get("structure") or {}
    tuned = results.get("tuning") is not None
    limits = structure.get("output_limits")
    design = results.get("design") or {}
    parameters = []
    for p in block["parameters"]:
        tunable = bool(p.get("tunable"))
        parameters.append({"name": p["name"], "value": p["value"], "unit": p.get("unit", ""), "tunable": tunable,
                           "tuned": tunable and tuned, "lower": p.get("lower"), "upper": p.get("upper"),
                           "at_bound": p.get("at_bound")})
    return {
        "schema": SCHEMA,
        "design": {"name": design.get("name"), "title": design.get("title"), "file": design.get("file"),
                   "design_sha256": (results.get("provenance") or {}).get("design_sha256"),
                   "passed": results.get("passed")},
        "controller": {"kind": block.get("kind"), "elements": structure.get("elements"),
                       "anti_windup": structure.get("anti_windup"),
                       "sample_time": {"value": structure.get("sample_time"), "unit": "s"},
                       "output_limits": None if limits is None else {"lower": limits[0], "upper": limits[1],
                                                                     "unit": "A"}},
        "parameters": parameters,
    }


def sheet_json(results: dict) -> str:
    """The sheet as JSON text."""
    return json.dumps(parameter_sheet(results), indent=2) + "\n"


def _cell(value) -> str:
    if value is None:
        return ""
    if isinstance(value, bool):
        return "true" if value else "false"
    return repr(value) if isinstance(value, float) else str(value)


def sheet_csv(results: dict) -> str:
    """The sheet as CSV: one row per parameter (``COLUMNS``), then the design's rows (``design.name``,
    ``design.passed``, ``design.design_sha256``, ``controller.kind``, ``controller.sample_time`` in s and
    ``controller.output_limits.lower`` / ``.upper`` in A) with the value and unit columns only."""
    sheet = parameter_sheet(results)
    stream = io.StringIO()
    writer = csv.writer(stream, lineterminator="\n")
    writer.writerow(COLUMNS)
    for p in sheet["parameters"]:
        writer.writerow([_cell(p[column]) for column in COLUMNS])
    controller, limits = sheet["controller"], sheet["controller"]["output_limits"] or {}
    extra = [("design.name", sheet["design"]["name"], ""), ("design.passed", sheet["design"]["passed"], ""),
             ("design.design_sha256", sheet["design"]["design_sha256"], ""),
             ("controller.kind", controller["kind"], ""),
             ("controller.sample_time", controller["sample_time"]["value"], "s"),
             ("controller.output_limits.lower", limits.get("lower"), "A"),
             ("controller.output_limits.upper", limits.get("upper"), "A")]
    for name, value, unit in extra:
        writer.writerow([name, _cell(value), unit] + [""] * (len(COLUMNS) - 3))
    return stream.getvalue()
