"""The workbench command line: exit codes, outputs, results.json schema, atomic writes, bad input."""

import contextlib
import io
import json
import subprocess
import sys
from pathlib import Path

import pytest

from workbench.cli import main

ROOT = Path(__file__).parents[1]
APPENDIX = ROOT / "designs" / "rydberg_appendix1.toml"
PRESSURE_VARIANT = ROOT / "designs" / "rydberg_appendix1_pressure_feedback.toml"


@pytest.fixture(scope="module")
def appendix_run(tmp_path_factory):
    folder = tmp_path_factory.mktemp("appendix")
    code = main(["tune", str(APPENDIX), "-o", str(folder), "--quiet"])
    return code, folder, json.loads((folder / "results.json").read_text())


def test_appendix1_fails_the_stiffness_spec_with_exit_code_1(appendix_run):
    code, folder, results = appendix_run
    assert code == 1
    assert (folder / "index.html").is_file()
    stiffness = next(s for s in results["specs"] if s["kind"] == "static_stiffness")
    assert not stiffness["passed"] and not results["passed"]


def test_appendix1_results_numbers(appendix_run):
    """Issue 5: omega_h ≈ 94.3, delta_h ≈ 0.127, K_v ≈ 12.0, Am ≈ 6.0 dB, stiffness ≈ 4.0e6 N/m (1 %)."""
    _, _, results = appendix_run
    characteristics, loop = results["plant"]["characteristics"], results["loop"]
    assert characteristics["omega_h"] == pytest.approx(94.3, rel=0.01)
    assert characteristics["delta_h"] == pytest.approx(0.127, rel=0.01)
    assert loop["K_v"] == pytest.approx(12.0, rel=0.01)
    assert loop["gain_margin_db"] == pytest.approx(6.0, abs=0.1)
    assert loop["static_stiffness_N_per_m"] == pytest.approx(4.0e6, rel=0.01)


SCHEMA = {
    "design": {"name": str}, "plant": {"kind": str, "parameters": dict, "characteristics": dict},
    "controller": {"kind": str, "parameters": list}, "loop": dict, "specs": list, "passed": bool,
    "tuning": {"success": bool, "iterations": int, "wall_time_s": float, "message": str},
    "reproduction": list, "provenance": {"workbench": str, "dependencies": dict, "design_sha256": str, "created": str},
}


def test_results_json_schema(appendix_run):
    _, _, results = appendix_run
    assert results["schema"] == "workbench.results/1"
    for key, expected in SCHEMA.items():
        if isinstance(expected, dict):
            for inner, kind in expected.items():
                assert isinstance(results[key][inner], kind), (key, inner)
        else:
            assert isinstance(results[key], expected), key
    for name in ("omega_h", "delta_h", "K_h", "K_ce", "K_qi"):
        assert isinstance(results["plant"]["characteristics"][name], float)
    for name in ("K_v", "gain_margin_db", "phase_margin_deg", "bandwidth_rad_s", "static_stiffness_N_per_m"):
        assert isinstance(results["loop"][name], (float, str))
    for spec in results["specs"]:
        assert set(spec) >= {"kind", "value", "limit", "unit", "hard", "passed"}
    for row in results["reproduction"]:
        assert set(row) == {"quantity", "published", "computed", "unit", "rel_error", "ok", "note"}
        assert row["ok"] or row["note"]
    assert len(results["provenance"]["design_sha256"]) == 64


def test_low_leakage_variant_passes_with_exit_code_0(tmp_path):
    assert main(["tune", str(PRESSURE_VARIANT), "-o", str(tmp_path), "--quiet"]) == 0
    results = json.loads((tmp_path / "results.json").read_text())
    assert results["passed"] and all(s["passed"] for s in results["specs"] if s["hard"])


def test_a_comparison_reaches_the_results_and_the_report(reproduced_all):
    """The acceleration-feedback design compares its tuned gains with BSMC, linear and nonlinear MPC on the
    nonlinear plant; the nonlinear MPC's current and pressures stay inside their limits. (Its run is the one
    ``reproduce --all`` makes, which tunes the design as ``workbench tune`` does.)"""
    folder = reproduced_all[1] / "rydberg_appendix1_acceleration_feedback"
    results = json.loads((folder / "results.json").read_text())
    assert results["passed"]  # `workbench tune` exits 0
    comparison = results["comparison"]
    nominal = [c["name"] for c in comparison["cases"] if not c["model_errors"]]
    assert nominal == ["sine", "trapezoid", "load_step"] and len(comparison["cases"]) == 3 + 4  # ±30 % plants
    assert len(comparison["outcomes"]) == len(comparison["cases"]) * len(comparison["controllers"])
    assert all(ratio > 10 for case, ratios in comparison["ratios"].items() if case != "load_step"
               for name, ratio in ratios.items() if name == "backstepping sliding mode")
    for row in (r for r in comparison["outcomes"] if r["controller"].startswith("nonlinear MPC")):
        assert row["peak_current_A"] <= 0.05 + 1e-9 and 0 < row["min_pressure_Pa"] < row["max_pressure_Pa"] < 21e6
    page = (folder / "index.html").read_text()
    assert "Controllers compared on the nonlinear plant" in page and "linear MPC (active-set QP, reference preview)" in page
    assert page.count("<svg") == 7 + 3  # the design's figures and one per comparison case


def test_json_flag_prints_the_results(tmp_path, capsys):
    main(["tune", str(APPENDIX), "-o", str(tmp_path), "--json", "--quiet"])
    printed = json.loads(capsys.readouterr().out)
    assert printed["design"]["name"] == "rydberg_appendix1"


def test_analyse_uses_the_given_gains(tmp_path):
    code = main(["analyse", str(APPENDIX), "-o", str(tmp_path), "--quiet"])
    results = json.loads((tmp_path / "results.json").read_text())
    assert results["tuning"] is None
    assert next(p for p in results["controller"]["parameters"] if p["name"] == "pid.kp")["value"] == 0.2
    assert code == 1  # kp = 0.2 A/m is stable but far from the stiffness requirement


def test_size_prints_the_derivation(capsys):
    assert main(["size", str(APPENDIX)]) == 0
    out = capsys.readouterr().out
    assert "A_p" in out and "K_sa" in out and "App. 1" in out


@pytest.fixture(scope="module")
def reproduced_all(tmp_path_factory):
    """``workbench reproduce --all --json`` run once (the slowest command: every example and shipped design):
    its exit code, output folder and printed rows."""
    folder = tmp_path_factory.mktemp("reproductions")
    printed = io.StringIO()
    with contextlib.redirect_stdout(printed):
        code = main(["reproduce", "--all", "--json", "--quiet", "-o", str(folder)])
    return code, folder, printed.getvalue()


def test_reproduce_all_json_rows_and_reports(reproduced_all):
    """Every reproduction prints its rows and writes its report (design files and example scripts alike)."""
    code, tmp_path, printed = reproduced_all
    assert code == 0
    rows = json.loads(printed)
    assert {"rydberg_appendix1", "rydberg_appendix1_pressure_feedback", "rydberg_4_1_1"} <= set(rows)
    assert all(row["ok"] or row["note"] for table in rows.values() for row in table)
    assert sum(len(table) for table in rows.values()) >= 40
    for name in rows:
        page = (tmp_path / name / "index.html").read_text()
        assert "Published vs computed" in page and (tmp_path / name / "results.json").is_file()


def test_reproduce_without_reports_writes_nothing(capsys, tmp_path):
    assert main(["reproduce", "rydberg_4_1_1", "--no-report", "-o", str(tmp_path), "--quiet"]) == 0
    assert "k = 0.05: K_h,min" in capsys.readouterr().out
    assert not list(tmp_path.iterdir())


def test_report_re_renders_from_results(appendix_run, tmp_path):
    _, folder, _ = appendix_run
    assert main(["report", str(folder / "results.json"), "-o", str(tmp_path), "--quiet"]) == 1
    assert "rydberg_appendix1" in (tmp_path / "index.html").read_text()


def test_list_shows_specs_and_units(capsys):
    assert main(["list"]) == 0
    out = capsys.readouterr().out
    assert "rated_flow (required) [m^3/s]" in out and "spec gain_margin [dB, min]" in out
    assert "comparison controller backstepping_sliding_mode: k1 [1/s]" in out and "linear_mpc" in out


def test_interrupted_run_keeps_the_previous_report(tmp_path, monkeypatch):
    """An interruption while the report pair is swapped in leaves the previous pair and no staging folder."""
    from workbench.report import folder
    assert main(["tune", str(APPENDIX), "-o", str(tmp_path), "--quiet"]) == 1
    before = {p.name: p.read_bytes() for p in tmp_path.iterdir()}

    def interrupted(first, second):
        raise KeyboardInterrupt

    monkeypatch.setattr(folder, "exchange", interrupted)
    assert main(["tune", str(PRESSURE_VARIANT), "-o", str(tmp_path), "--quiet"]) == 130
    assert {p.name: p.read_bytes() for p in tmp_path.iterdir()} == before
    assert not [p for p in tmp_path.parent.iterdir() if p.name.startswith(f".{tmp_path.name}.")]


LINES = APPENDIX.read_text(encoding="utf-8")
MUTATIONS = [
    ('supply_pressure = "21 MPa"', 'supply_pressure = "21 kg"'),
    ('supply_pressure = "21 MPa"', 'supply_pressure = "21 zorkmids"'),
    ('supply_pressure = "21 MPa"', 'supply_pressure = "-21 MPa"'),
    ('supply_pressure = "21 MPa"', 'supply_pressure = true'),
    ('supply_pressure = "21 MPa"', 'supply_pressure = [21]'),
    ('supply_pressure = "21 MPa"', 'supply_pressure = "nan MPa"'),
    ('supply_pressure = "21 MPa"', ''),
    ('moving_mass = "900 kg"', 'moving_mass = "0 kg"'),
    ('moving_mass = "900 kg"', 'moving_mass = "900 m"'),
    ('moving_mass = "900 kg"', 'mass = "900 kg"'),
    ('stroke = "1 m"', 'stroke = "1 s"'),
    ('bulk_modulus = "1000 MPa"', 'bulk_modulus = "-1000 MPa"'),
    ('rated_valve_drop = "70 bar"', 'rated_valve_drop = "700 bar"'),
    ('rated_current = "50 mA"', 'rated_current = "50 mV"'),
    ('name = "rydberg_appendix1"', 'name = "../../etc"'),
    ('name = "rydberg_appendix1"', 'name = 7'),
    ('name = "rydberg_appendix1"', ''),
    ('[requirements]', '[requirement]'),
    ('[controller.pid]', '[controller.pd]'),
    ('kp = { value = "0.2 A/m", bounds = ["0.01 A/m", "10 A/m"] }', 'kp = { value = "0.2 A/m", bounds = ["10 A/m", "0.01 A/m"] }'),
    ('kp = { value = "0.2 A/m", bounds = ["0.01 A/m", "10 A/m"] }', 'kp = { value = "20 A/m", bounds = ["0.01 A/m", "10 A/m"] }'),
    ('kp = { value = "0.2 A/m", bounds = ["0.01 A/m", "10 A/m"] }', 'kp = "0.2 A/m"'),
    ('kp = { value = "0.2 A/m", bounds = ["0.01 A/m", "10 A/m"] }', 'kp = { value = "0.2 N", bounds = ["0.01 A/m", "10 A/m"] }'),
    ('kind = "gain_margin"', 'kind = "gain_margins"'),
    ('limit = "6 dB"', 'limit = "-6 dB"'),
    ('limit = "6 dB"', 'limit = "6 furlongs"'),
    ('limit = "12 rad/s"', 'limit = "12 kg"'),
    ('hard = false', 'hard = "false"'),
    ('positions = ["0.5 m"]', 'positions = ["1.5 m"]'),
    ('positions = ["0.5 m"]', 'positions = "0.5 m"'),
    ('positions = ["0.5 m"]', 'positions = ["0 m"]'),
    ('objective = "loop_gain"', 'objective = "fun"'),
    ('[tuner]', '[tuner]\ncolour = "blue"'),
    ('quantity = "A_p"\nvalue = "0.002 m^2"', 'quantity = "A_p"\nvalue = "0.002 kg"'),
    ('[design]', '[design'),
]


def _one_line_error(capsys):
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and err[0].startswith("workbench: error: "), err
    assert "Traceback" not in err[0]
    return err[0]


@pytest.mark.parametrize("old, new", MUTATIONS, ids=[f"{i:02d}" for i in range(len(MUTATIONS))])
def test_malformed_design_files_exit_2_with_one_line(tmp_path, capsys, old, new):
    assert old in LINES
    path = tmp_path / "design.toml"
    path.write_text(LINES.replace(old, new, 1), encoding="utf-8")
    assert main(["tune", str(path), "-o", str(tmp_path / "out"), "--quiet"]) == 2
    message = _one_line_error(capsys)
    assert str(path) in message


@pytest.mark.parametrize("make", [
    lambda p: p.write_bytes(b""), lambda p: p.write_bytes(bytes(range(256))), lambda p: p.mkdir(), lambda p: None,
], ids=["empty", "binary", "directory", "missing"])
def test_unreadable_design_paths_exit_2(tmp_path, capsys, make):
    path = tmp_path / "design.toml"
    make(path)
    assert main(["tune", str(path), "--quiet"]) == 2
    _one_line_error(capsys)


def test_module_entry_point_runs():
    result = subprocess.run([sys.executable, "-m", "workbench", "--version"], capture_output=True, text=True)
    assert result.returncode == 0
    assert result.stdout.startswith("workbench ")


def test_design_script_gives_the_same_result_as_the_design_file(appendix_run):
    """designs/rydberg_appendix1.py builds the same design with the API (issue 5, item 1)."""
    from workbench.reproduction import load_example
    from workbench.run import run_design
    script = load_example(ROOT / "designs" / "rydberg_appendix1.py")
    scripted = run_design(script.design(), tune=True)
    _, _, from_file = appendix_run
    for key in ("K_v", "gain_margin_db", "static_stiffness_N_per_m", "bandwidth_rad_s"):
        assert scripted["loop"][key] == pytest.approx(from_file["loop"][key], rel=1e-6), key
    assert scripted["passed"] == from_file["passed"]


@pytest.mark.parametrize("content", ['{"schema": "other/1"}', "[1, 2]", "not json"], ids=["schema", "array", "text"])
def test_report_rejects_files_that_are_not_results(tmp_path, capsys, content):
    path = tmp_path / "results.json"
    path.write_text(content, encoding="utf-8")
    assert main(["report", str(path), "--quiet"]) == 2
    assert str(path) in _one_line_error(capsys)


def test_help_and_version_import_no_numerical_library():
    """``workbench --help`` and ``--version`` stay light: control, scipy, casadi and matplotlib load on demand."""
    probe = ("import sys\nfrom workbench.cli import main\n"
             "for argv in (['--version'], ['--help']):\n"
             "    try:\n        main(argv)\n    except SystemExit:\n        pass\n"
             "print(sorted({m.split('.')[0] for m in sys.modules} & {'control', 'scipy', 'casadi', 'matplotlib'}))")
    output = subprocess.run([sys.executable, "-c", probe], capture_output=True, text=True, check=True).stdout
    assert output.strip().splitlines()[-1] == "[]"
