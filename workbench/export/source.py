"""The designed controller behind a results dictionary, for the code exporters.

results.json records the controller's kind, its elements, limits, anti-windup, sample time and every
parameter value, but not the structural values the law also needs (filter times, set-point weights,
filter bandwidths, discretization, tracking time). Those are read from the design file the results
name, which must be the file the results were computed from (its SHA-256 as the results record it);
the parameter values then come from the results.
"""

from __future__ import annotations

import dataclasses
import hashlib
import math
from collections.abc import Iterable
from pathlib import Path

from workbench.controllers import ServoController
from workbench.errors import WorkbenchError
from workbench.export.errors import ExportError

#: controller kinds whose law the C and Structured Text exporters write
EXPORTABLE = ("ServoController",)


def controller_block(results: dict) -> dict:
    """``results["controller"]``, checked to hold a kind and a list of parameters."""
    block = results.get("controller") if isinstance(results, dict) else None
    if not isinstance(block, dict) or not isinstance(block.get("parameters"), list):
        raise ExportError("these results hold no controller block with parameters (results.json 'controller')")
    return block


def require_exportable(results: dict, fmt: str) -> None:
    """Refuse, naming the kind, a controller whose law the exporters cannot write."""
    kind = controller_block(results).get("kind")
    if kind not in EXPORTABLE:
        raise ExportError(f"cannot export the law of a {kind} controller as {fmt}: the exporter writes the "
                          f"ServoController law only (PID, feed-forward, pre-filter, velocity / acceleration / "
                          f"pressure feedback); export its parameter sheet with csv or json")


def _sha256(path: Path) -> str:
    return hashlib.sha256(path.read_bytes()).hexdigest()


def design_file(results: dict, search: Iterable[Path] = ()) -> Path:
    """The design file the results were computed from.

    A relative path is looked up from the working folder, then from each folder of ``search``; with a
    SHA-256 in the results' provenance, only a file with that digest is accepted.
    """
    recorded = (results.get("design") or {}).get("file")
    digest = (results.get("provenance") or {}).get("design_sha256") or ""
    if not recorded:
        raise ExportError("these results name no design file (design.file); the C and Structured Text exports "
                          "read the controller's filter times and discretization from it")
    path = Path(recorded)
    candidates = [path] if path.is_absolute() else [Path.cwd() / path, *(Path(folder) / path for folder in search)]
    found = [candidate for candidate in candidates if candidate.is_file()]
    for candidate in found:
        if not digest or _sha256(candidate) == digest:
            return candidate
    if found:
        raise ExportError(f"{recorded}: the design file has changed since these results were computed (its SHA-256 "
                          f"is not {digest[:12]}...); re-run the design and export the new results")
    raise ExportError(f"{recorded}: the design file of these results is not found; the C and Structured Text exports "
                      "read the controller's filter times, weights and discretization from it (results.json holds "
                      "the gains only)")


def designed_controller(results: dict, search: Iterable[Path] = ()) -> ServoController:
    """The results' ServoController: the design file's structure with the results' parameter values.

    Raises
    ------
    ExportError
        The design file is missing or changed, or its controller does not match the results.
    """
    from workbench.design import load_design
    path = design_file(results, search)
    try:
        controller = load_design(path).controller
    except WorkbenchError as error:
        raise ExportError(f"{path}: the design file cannot be read to export its controller ({error})") from error
    block = controller_block(results)
    values = {p["name"]: float(p["value"]) for p in block["parameters"]}
    units = {p["name"]: p.get("unit") for p in block["parameters"]}
    expected = {p.name: p.unit for p in controller.parameters}
    structure = block.get("structure") or {}
    elements = [type(element).__name__ for element in controller.elements]
    if units != expected or structure.get("elements", elements) != elements:
        raise ExportError(f"{path}: its controller ({', '.join(elements)}; parameters {sorted(expected)}) is not the "
                          f"one of these results ({', '.join(structure.get('elements', []))}; parameters "
                          f"{sorted(units)})")
    controller = controller.with_values(values)
    _check_setting(path, "output_limits", structure, controller.output_limits)
    _check_setting(path, "anti_windup", structure, controller.anti_windup)
    _check_setting(path, "sample_time", structure, controller.sample_time)
    return controller


def _check_setting(path: Path, key: str, structure: dict, value) -> None:
    recorded = structure.get(key, value)
    if (tuple(recorded) if isinstance(recorded, list) else recorded) != value:
        raise ExportError(f"{path}: controller.{key} is {value!r} but the results record {recorded!r}")


def sampled_at(controller: ServoController, sample_time: float | None, fmt: str) -> ServoController:
    """``controller`` sampled: its own sample time, or ``sample_time`` (s) for a continuous one."""
    if controller.sampled:
        if sample_time is not None and sample_time != controller.sample_time:
            raise ExportError(f"the design's controller is sampled at {controller.sample_time:g} s; a sample_time of "
                              f"{sample_time:g} s would export a law other than the certified one (omit sample_time)")
        return controller
    if sample_time is None:
        raise ExportError(f"the design's controller is continuous: give sample_time (s, e.g. --sample-time 1ms) to "
                          f"export its sampled law as {fmt}")
    if not (isinstance(sample_time, (int, float)) and math.isfinite(sample_time) and sample_time > 0):
        raise ExportError(f"sample_time = {sample_time!r} is invalid: must be a finite number > 0 s")
    return dataclasses.replace(controller, sample_time=float(sample_time))
