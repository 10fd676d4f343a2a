"""Export of a designed controller: its parameter sheet (CSV, JSON) or its sampled law (C99, Structured Text).

The C and Structured Text are the law the sampled :class:`~workbench.controllers.ServoController`
computes, statement by statement (:mod:`workbench.export.law`); a continuous design is discretized at
an explicit sample time the way the sampled controller would be.

Examples
--------
>>> export_design({"design": {"name": "demo"}, "controller": {"kind": "LinearMPC", "parameters": []}},
...               "c")  # doctest: +ELLIPSIS
Traceback (most recent call last):
...
workbench.export.errors.ExportError: cannot export the law of a LinearMPC controller as c: ...
"""

from __future__ import annotations

import json
from collections.abc import Iterable
from pathlib import Path

from workbench.errors import OutputPathError
from workbench.export.c_code import c_files
from workbench.export.errors import ExportError
from workbench.export.law import sampled_law
from workbench.export.naming import identifier
from workbench.export.sheet import sheet_csv, sheet_json
from workbench.export.source import EXPORTABLE, designed_controller, require_exportable, sampled_at
from workbench.export.structured_text import st_files
from workbench.files import write_atomic

FORMATS = ("csv", "json", "c", "st")

__all__ = ["FORMATS", "ExportError", "export_design", "write_export"]


def _notes(results: dict, controller, continuous: bool) -> tuple[str, ...]:
    """Header lines of the generated code: the design, its verdict and provenance, the sampling."""
    design = results.get("design") or {}
    passed = results.get("passed")
    verdict = {True: "passed (every hard spec certified met)",
               False: "FAILED (a hard spec or the Monte Carlo check is not met; see the report)"}.get(passed, "unknown")
    limits = controller.output_limits
    lines = [f"design {design.get('name')!r}: {design.get('title') or ''}".rstrip(": "),
             f"verdict: {verdict}; gains {'tuned' if results.get('tuning') is not None else 'as given (not tuned)'}",
             f"design file {design.get('file')}, sha256 {(results.get('provenance') or {}).get('design_sha256')}",
             f"sample time {controller.sample_time:g} s, {controller.discretization} discretization; output limits "
             + ("none" if limits is None else f"[{limits[0]:g}, {limits[1]:g}] A")
             + (f"; anti-windup {controller.anti_windup}" if controller.pid.has_integral else "")]
    if continuous:
        lines += ["The design's controller is continuous and was certified so; this is its "
                  f"{controller.discretization} discretization",
                  f"at the export's sample time {controller.sample_time:g} s, not certified sampled: set "
                  "controller.sample_time", "in the design file to certify the sampled loop."]
    return tuple(lines)


def export_design(results: dict, fmt: str, *, sample_time: float | None = None, controller=None,
                  search: Iterable[Path] = ()) -> dict[str, str]:
    """The export of a designed controller as ``{file name: text}``.

    Parameters
    ----------
    results : dict
        A results dictionary (results.json).
    fmt : {"csv", "json", "c", "st"}
        ``csv`` / ``json``: the parameter sheet ``<name>_parameters.*``; ``c``: ``<name>_controller.h`` and
        ``.c``; ``st``: ``<name>_controller.st`` (``<name>`` the design name as an identifier).
    sample_time : float, optional
        Ts in s for ``c`` / ``st`` of a continuous controller (required then; refused for a sampled one
        unless equal to its own, and for the sheets).
    controller : ServoController, optional
        The results' controller, when it comes from a design script; by default it is rebuilt from the
        design file the results name (:func:`~workbench.export.source.designed_controller`).
    search : iterable of Path
        Folders to look for a relative design file in, after the working folder.

    Raises
    ------
    ExportError
        Unknown format, a controller kind the exporter cannot write, a missing or wrong sample time, a
        design file that is missing or changed.
    """
    if fmt not in FORMATS:
        raise ExportError(f"export format {fmt!r} is unknown: one of {', '.join(FORMATS)}")
    name = identifier(str((results.get("design") or {}).get("name") or "design"))
    if fmt in ("csv", "json"):
        if sample_time is not None:
            raise ExportError("sample_time applies to the c and st exports only; a parameter sheet records the "
                              "design's own sample time")
        return {f"{name}_parameters.{fmt}": (sheet_csv if fmt == "csv" else sheet_json)(results)}
    require_exportable(results, fmt)
    if controller is None:
        controller = designed_controller(results, search)
    elif type(controller).__name__ not in EXPORTABLE:
        raise ExportError(f"cannot export the law of a {type(controller).__name__} controller as {fmt}: the "
                          "exporter writes the ServoController law only")
    sampled = sampled_at(controller, sample_time, fmt)
    law = sampled_law(sampled, name, tuned=results.get("tuning") is not None,
                      notes=_notes(results, sampled, continuous=not controller.sampled))
    return c_files(law) if fmt == "c" else st_files(law)


def write_export(results_path: Path, fmt: str, output: Path, sample_time: float | None = None) -> list[Path]:
    """Read ``results_path`` (results.json), export it as ``fmt`` into the folder ``output``; the paths written.

    Each file is written atomically (:func:`workbench.files.write_atomic`). A relative design file is
    looked up from the working folder, then from the results' folder and its parents.

    Raises
    ------
    ExportError
        The results file is missing or not results.json, or :func:`export_design` refuses.
    OutputPathError
        ``output`` is a file or cannot be written.
    """
    path = Path(results_path)
    if not path.is_file():
        raise ExportError(f"{path}: no such results file")
    try:
        results = json.loads(path.read_text(encoding="utf-8"))
    except (OSError, UnicodeDecodeError, json.JSONDecodeError) as error:
        raise ExportError(f"{path}: not a results.json file ({error})") from error
    if not isinstance(results, dict):
        raise ExportError(f"{path}: not a workbench results file (a JSON object is expected)")
    files = export_design(results, fmt, sample_time=sample_time, search=[path.parent, *path.resolve().parent.parents])
    folder = Path(output)
    if folder.exists() and not folder.is_dir():
        raise OutputPathError(f"{folder}: is a file, not a folder for the export")
    try:
        return [write_atomic(folder / name, text) for name, text in files.items()]
    except OSError as error:
        raise OutputPathError(f"{folder}: cannot write the export ({error.strerror or error})") from error
