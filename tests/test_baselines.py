"""Committed tuned results (tuning/baselines/): the shipped designs still tune to them; drift is reported."""

import json
from dataclasses import replace
from pathlib import Path

import pytest

from workbench import baselines
from workbench.cli import main
from workbench.design import load_design

ROOT = Path(__file__).parents[1]
DESIGNS = sorted((ROOT / "designs").glob("*.toml"))
FOLDER = ROOT / "tuning" / "baselines"


@pytest.mark.parametrize("path", DESIGNS, ids=lambda p: p.stem)
def test_shipped_designs_tune_to_their_committed_baselines(path):
    """Values and certified loop measures within the baseline's relative tolerances (1e-4)."""
    design = load_design(path)
    tuned = baselines.tune(design)
    assert baselines.drift(baselines.load(baselines.path_of(design, FOLDER)), tuned) == []


def test_a_moved_value_is_reported_and_fails_the_check(tmp_path, capsys):
    design = load_design(DESIGNS[0])
    tuned = baselines.tune(design)
    baselines.update(design, replace(tuned, values={**tuned.values, "pid.kp": 1.01 * tuned.values["pid.kp"]}),
                     tmp_path)
    lines = baselines.drift(baselines.load(baselines.path_of(design, tmp_path)), tuned)
    assert len(lines) == 1 and lines[0].startswith("values.pid.kp:")
    assert main(["baseline", str(DESIGNS[0]), "--folder", str(tmp_path), "--quiet"]) == 1
    assert "DRIFT" in capsys.readouterr().out


def test_update_writes_a_baseline_that_then_matches(tmp_path):
    assert main(["baseline", str(DESIGNS[0]), "--update", "--folder", str(tmp_path), "--quiet"]) == 0
    written = json.loads((tmp_path / f"{DESIGNS[0].stem}.json").read_text())
    assert written["schema"] == baselines.SCHEMA and written["values"]
    assert main(["baseline", str(DESIGNS[0]), "--folder", str(tmp_path), "--quiet"]) == 0


def test_a_missing_baseline_is_a_clear_error(tmp_path, capsys):
    assert main(["baseline", str(DESIGNS[0]), "--folder", str(tmp_path)]) == 2
    assert "no baseline" in capsys.readouterr().err
