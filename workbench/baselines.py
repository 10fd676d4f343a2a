"""Committed tuned results: what the tuner found for each shipped design, and a check that it still does.

A baseline (``tuning/baselines/<design>.json``, schema ``"workbench.baseline/1"``) records the tuned
parameter values and the certified loop measures of the nominal scenario, with the relative
tolerances they are compared at. :func:`drift` re-tunes a design and lists every value that moved
beyond its tolerance, so a change to the tuner, the specs or the models that alters a shipped
result is seen, not silently accepted; ``workbench baseline --update`` rewrites the file when the
change is intended.
"""

from __future__ import annotations

import json
import math
from dataclasses import dataclass
from pathlib import Path

from workbench.design import Design
from workbench.errors import DesignFileError
from workbench.files import write_atomic
from workbench.results import loop_summary, provenance
from workbench.serialization import finite_json, restore_json
from workbench.tuning.casadi_tuner import CasadiTuner

SCHEMA = "workbench.baseline/1"

#: relative tolerances: the tuner converges to 1e-9, but IPOPT and MUMPS round differently across machines
TOLERANCES = {"values": 1e-4, "loop": 1e-4}


@dataclass(frozen=True)
class Tuned:
    """A design tuned afresh: its parameter values and the certified measures of its nominal scenario."""

    values: dict
    loop: dict
    success: bool


def tune(design: Design) -> Tuned:
    """Tune ``design`` as ``workbench tune`` does (no report, no comparison) and analyse the nominal scenario."""
    problem = design.problem()
    result = CasadiTuner(max_retries=design.tuner.max_retries).tune(problem)
    controller = design.controller.with_values(result.values)
    analysis = problem.scenarios[0].evidence(controller, simulate_step=False).analysis
    return Tuned(dict(result.values), loop_summary(analysis), result.success)


def record(design: Design, tuned: Tuned) -> dict:
    """The baseline dictionary of ``tuned``."""
    return finite_json({"schema": SCHEMA, "design": design.name, "success": tuned.success, "values": tuned.values,
                        "loop": tuned.loop, "tolerances": TOLERANCES, "provenance": provenance(design.sha256)})


def path_of(design: Design, folder: Path) -> Path:
    return Path(folder) / f"{design.name}.json"


def load(path: Path) -> dict:
    """A baseline file; a missing or foreign file is a clear error."""
    if not path.is_file():
        raise DesignFileError(f"{path}: no baseline; write it with `workbench baseline DESIGN --update`")
    try:
        data = json.loads(path.read_text(encoding="utf-8"))
    except json.JSONDecodeError as error:
        raise DesignFileError(f"{path}: not a baseline file ({error})") from error
    if not isinstance(data, dict) or data.get("schema") != SCHEMA:
        raise DesignFileError(f"{path}: not a {SCHEMA!r} baseline")
    return data


def _moved(old, new, tolerance: float) -> bool:
    numbers = all(isinstance(v, (int, float)) and not isinstance(v, bool) for v in (old, new))
    if numbers and math.isnan(old) and math.isnan(new):
        return False
    if not numbers or not (math.isfinite(old) and math.isfinite(new)):
        return old != new
    return abs(new - old) > tolerance * max(abs(old), 1e-12)


def _flat(block: dict, prefix: str = "") -> dict:
    """``block`` with nested dictionaries (the margins per loop point) spread into dotted keys."""
    flat = {}
    for key, value in block.items():
        if isinstance(value, dict):
            flat.update(_flat(value, f"{prefix}{key}."))
        else:
            flat[f"{prefix}{key}"] = value
    return flat


def drift(baseline: dict, tuned: Tuned) -> list[str]:
    """Every value of ``tuned`` that differs from ``baseline`` beyond its tolerance, as readable lines."""
    old = restore_json(baseline)
    lines = [] if old.get("success") == tuned.success else [f"success: {old.get('success')} -> {tuned.success}"]
    for block, new_block in (("values", tuned.values), ("loop", tuned.loop)):
        tolerance = float(old.get("tolerances", TOLERANCES)[block])
        old_block, new_block = _flat(old.get(block, {})), _flat(new_block)
        for key in sorted(set(old_block) | set(new_block)):
            if _moved(old_block.get(key), new_block.get(key), tolerance):
                lines.append(f"{block}.{key}: {old_block.get(key)} -> {new_block.get(key)} "
                             f"(tolerance {tolerance:g} relative)")
    return lines


def update(design: Design, tuned: Tuned, folder: Path) -> Path:
    """Write the baseline of ``tuned`` atomically; returns its path."""
    return write_atomic(path_of(design, folder), json.dumps(record(design, tuned), indent=1, ensure_ascii=False))
