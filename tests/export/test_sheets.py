"""Parameter sheets: every parameter of results.json read back exactly, with its unit, bounds and flags."""

from __future__ import annotations

import csv
import io
import json

import pytest

from workbench.export import export_design

NAME = "rydberg_appendix1_pressure_feedback"


def by_name(rows) -> dict:
    return {row["name"]: row for row in rows}


def test_json_sheet_round_trips_the_results(pressure_feedback_results):
    results = pressure_feedback_results
    sheet = json.loads(export_design(results, "json")[f"{NAME}_parameters.json"])
    expected = by_name(results["controller"]["parameters"])
    assert set(by_name(sheet["parameters"])) == set(expected)
    for name, row in by_name(sheet["parameters"]).items():
        original = expected[name]
        assert row["value"] == original["value"] and row["unit"] == original["unit"]
        assert (row["lower"], row["upper"], row["at_bound"]) == (original["lower"], original["upper"],
                                                                 original["at_bound"])
        assert row["tuned"] is original["tunable"]  # a tune run: every tunable parameter was tuned
    assert sheet["design"]["name"] == NAME and sheet["design"]["passed"] is results["passed"]
    assert sheet["design"]["design_sha256"] == results["provenance"]["design_sha256"]
    assert sheet["controller"]["sample_time"] == {"value": None, "unit": "s"}  # a continuous design
    assert sheet["controller"]["output_limits"] is None


def test_csv_sheet_round_trips_the_results(pressure_feedback_results):
    results = pressure_feedback_results
    rows = by_name(csv.DictReader(io.StringIO(export_design(results, "csv")[f"{NAME}_parameters.csv"])))
    for original in results["controller"]["parameters"]:
        row = rows[original["name"]]
        assert float(row["value"]) == original["value"] and row["unit"] == original["unit"]
        assert row["tunable"] == ("true" if original["tunable"] else "false")
        assert row["tuned"] == row["tunable"]
        if original["tunable"]:
            assert (float(row["lower"]), float(row["upper"])) == (original["lower"], original["upper"])
        assert row["at_bound"] == (original["at_bound"] or "")
    assert rows["design.name"]["value"] == NAME
    assert rows["design.passed"]["value"] == ("true" if results["passed"] else "false")
    assert rows["design.design_sha256"]["value"] == results["provenance"]["design_sha256"]
    assert rows["controller.sample_time"]["unit"] == "s" and rows["controller.sample_time"]["value"] == ""


def test_sheet_of_an_analysed_sampled_design_flags_nothing_as_tuned():
    results = {"design": {"name": "demo"}, "passed": False, "tuning": None, "provenance": {"design_sha256": "ab"},
               "controller": {"kind": "ServoController", "structure": {"output_limits": [-0.05, 0.05],
                                                                       "sample_time": 0.001},
                              "parameters": [{"name": "pid.kp", "value": 0.1 + 0.2, "unit": "A/m", "tunable": True,
                                              "lower": 0.3, "upper": 1.0, "at_bound": "lower"}]}}
    sheet = json.loads(export_design(results, "json")["demo_parameters.json"])
    assert sheet["parameters"][0]["tuned"] is False and sheet["parameters"][0]["at_bound"] == "lower"
    assert sheet["controller"]["output_limits"] == {"lower": -0.05, "upper": 0.05, "unit": "A"}
    rows = by_name(csv.DictReader(io.StringIO(export_design(results, "csv")["demo_parameters.csv"])))
    assert float(rows["pid.kp"]["value"]) == 0.1 + 0.2  # 0.30000000000000004: every digit kept
    assert float(rows["controller.output_limits.upper"]["value"]) == 0.05


def test_sheets_take_no_sample_time(pressure_feedback_results):
    with pytest.raises(ValueError, match="sample_time applies to the c and st exports only"):
        export_design(pressure_feedback_results, "csv", sample_time=1e-3)
