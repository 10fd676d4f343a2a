"""What the exporter refuses, and write_export's files."""

from __future__ import annotations

import copy
import json
import shutil

import pytest
from export_harness import PRESSURE_FEEDBACK, as_json, results_of, variant

from workbench.errors import OutputPathError, WorkbenchError
from workbench.export import ExportError, export_design, write_export


@pytest.mark.parametrize("kind", ["LinearMPC", "NonlinearMPC", "BacksteppingSlidingMode", "StateFeedbackController"])
@pytest.mark.parametrize("fmt", ["c", "st"])
def test_unsupported_controllers_are_refused_by_kind(pressure_feedback_results, kind, fmt):
    results = copy.deepcopy(pressure_feedback_results)
    results["controller"]["kind"] = kind
    with pytest.raises(ExportError, match=f"cannot export the law of a {kind} controller as {fmt}: the exporter "
                                          "writes the ServoController law only"):
        export_design(results, fmt, sample_time=1e-3)


def test_a_continuous_design_needs_a_sample_time(pressure_feedback_results):
    with pytest.raises(ExportError, match=r"continuous: give sample_time \(s, e.g. --sample-time 1ms\)") as error:
        export_design(pressure_feedback_results, "c")
    assert isinstance(error.value, ValueError) and isinstance(error.value, WorkbenchError)
    with pytest.raises(ExportError, match="sample_time = -0.001 is invalid"):
        export_design(pressure_feedback_results, "st", sample_time=-1e-3)


def test_a_sampled_design_keeps_its_own_sample_time(tmp_path):
    path = variant(tmp_path, PRESSURE_FEEDBACK, "sampled", {}, {"sample_time": "1 ms"})
    results = results_of(path, tune=False)
    assert "SAMPLE_TIME 0.001" in export_design(results, "c")["sampled_controller.h"]
    assert export_design(results, "c", sample_time=1e-3) == export_design(results, "c")
    with pytest.raises(ExportError, match="sampled at 0.001 s; a sample_time of 0.002 s would export a law"):
        export_design(results, "c", sample_time=2e-3)


def test_unknown_format_is_refused(pressure_feedback_results):
    with pytest.raises(ExportError, match="export format 'xml' is unknown: one of csv, json, c, st"):
        export_design(pressure_feedback_results, "xml")


def test_a_changed_design_file_is_refused(tmp_path):
    path = tmp_path / "design.toml"
    shutil.copy(PRESSURE_FEEDBACK, path)
    results = as_json(results_of(path, tune=False))
    assert export_design(results, "c", sample_time=1e-3)
    path.write_text(path.read_text().replace('high_pass_time = "0.05 s"', 'high_pass_time = "0.08 s"'))
    with pytest.raises(ExportError, match="the design file has changed since these results were computed"):
        export_design(results, "c", sample_time=1e-3)
    path.unlink()
    with pytest.raises(ExportError, match="the design file of these results is not found"):
        export_design(results, "st", sample_time=1e-3)
    assert export_design(results, "json")  # the sheet needs the results only


def test_write_export_writes_the_files_and_returns_their_paths(pressure_feedback_results, tmp_path):
    results_path = tmp_path / "results.json"
    results_path.write_text(json.dumps(pressure_feedback_results))
    written = write_export(results_path, "c", tmp_path / "out", sample_time=1e-3)
    assert [path.name for path in written] == ["rydberg_appendix1_pressure_feedback_controller.h",
                                               "rydberg_appendix1_pressure_feedback_controller.c"]
    assert all(path.read_text().startswith("/* rydberg_appendix1_pressure_feedback_controller") for path in written)
    assert sorted(p.name for p in (tmp_path / "out").iterdir()) == sorted(p.name for p in written)  # no temporaries
    (tmp_path / "file").write_text("")
    with pytest.raises(OutputPathError, match="is a file, not a folder"):
        write_export(results_path, "json", tmp_path / "file")
    with pytest.raises(ExportError, match="no such results file"):
        write_export(tmp_path / "missing.json", "json", tmp_path / "out")
    (tmp_path / "bad.json").write_text("{")
    with pytest.raises(ExportError, match="not a results.json file"):
        write_export(tmp_path / "bad.json", "json", tmp_path / "out")


def test_a_controller_given_directly_is_exported_and_other_kinds_refused(pressure_feedback_results):
    """A design script's controller needs no design file; one of another kind is refused by name."""
    from workbench.controllers import PID, ServoController
    results = {**pressure_feedback_results, "design": {"name": "script"}}
    controller = ServoController(pid=PID(kp=0.3125, ki=1.5), output_limits=(-0.05, 0.05), sample_time=1e-3)
    source = export_design(results, "c", controller=controller)["script_controller.c"]
    assert "static const double PID_KP = 3.1250000000000000e-01; /* A/m" in source
    assert "fmin(fmax(clamped_candidate, OUTPUT_LOWER), OUTPUT_UPPER)" in source

    class LinearMPC:
        pass

    with pytest.raises(ExportError, match="cannot export the law of a LinearMPC controller as st"):
        export_design(results, "st", controller=LinearMPC())
