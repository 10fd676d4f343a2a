"""The workbench command line: exit codes, outputs, results.json schema, atomic writes, bad input."""

import contextlib
import io
import json
import os
import re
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
    assert page.count("<svg") == 8 + 3  # the design's figures and one per comparison case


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


# ---------------------------------------------------------------------------------------------- issue 15, item 6

SCRIPT = Path(sys.executable).with_name("workbench")
#: the console script as installed (or ``python -m workbench``): both install the quiet Ctrl-C handling
WORKBENCH = [str(SCRIPT)] if SCRIPT.is_file() else [sys.executable, "-m", "workbench"]


def _arguments(parser):
    """``(command, action)`` of every argument and option of ``parser`` and of each sub-command."""
    import argparse
    for action in parser._actions:
        if isinstance(action, argparse._SubParsersAction):
            for name, sub in action.choices.items():
                yield from ((name, a) for a in sub._actions)
        else:
            yield "workbench", action


def test_every_argument_and_option_has_help():
    from workbench.cli import build_parser
    found = list(_arguments(build_parser()))
    assert {name for name, _ in found} >= {"workbench", "tune", "analyse", "size", "reproduce", "baseline", "report",
                                            "list"}
    missing = [(name, action.dest) for name, action in found if not (action.help or "").strip()]
    assert not missing
    assert len(found) >= 30


@pytest.mark.parametrize("command", ["tune", "analyse", "size", "reproduce", "baseline", "report", "list"])
def test_help_of_each_command_explains_every_argument(capsys, command):
    with pytest.raises(SystemExit) as caught:
        main([command, "--help"])
    assert caught.value.code == 0
    out = capsys.readouterr().out
    assert "--quiet" in out and "progress" in out
    assert out.count("\n") > 5


def test_misspelt_command_and_list_topic_get_a_suggestion(capsys):
    for argv, expected in ((["lst"], "invalid choice: 'lst'; did you mean 'list'? (choose from tune, "),
                           (["list", "spec"], "invalid choice: 'spec'; did you mean 'specs'? (choose from plants, "),
                           (["tnue", str(APPENDIX)], "did you mean 'tune'?")):
        with pytest.raises(SystemExit) as caught:
            main(argv)
        err = capsys.readouterr().err.strip().splitlines()
        assert caught.value.code == 2 and len(err) == 1 and expected in err[0], err


def test_list_shows_one_topic(capsys):
    assert main(["list", "specs"]) == 0
    out = capsys.readouterr().out
    assert "spec gain_margin" in out and "FourWayValve" not in out and "comparison controller" not in out
    assert main(["list", "controllers"]) == 0
    out = capsys.readouterr().out
    assert "PID [controller.pid]:" in out and "FourWayValve" not in out and "spec " not in out


def test_a_misspelt_reproduction_gets_a_suggestion(capsys):
    assert main(["reproduce", "rydberg_4_11", "--no-report"]) == 2
    message = _one_line_error(capsys)
    assert "no reproduction called 'rydberg_4_11'; did you mean 'rydberg_4_1_1'? (available: [" in message


@pytest.mark.parametrize("old, new, expected", [
    ('[requirements]', '[requirments]', "unknown key 'requirments'; did you mean 'requirements'?"),
    ('kind = "gain_margin"', 'kind = "gain_margins"', "specs[0].kind: 'gain_margins' is not valid; did you mean "
                                                      "'gain_margin'?"),
    ('limit = "6 dB"', 'limit = "6 deg"', "specs[0].limit: '6 deg' is not a level in dB"),
    ('supply_pressure = "21 MPa"', 'supply_pressure = 210', 'requirements.supply_pressure = 210 Pa is outside '
                                                            'physical sense'),
], ids=["section", "kind", "dB", "bare"])
def test_input_messages_through_the_command_line(tmp_path, capsys, old, new, expected):
    path = tmp_path / "design.toml"
    path.write_text(LINES.replace(old, new, 1), encoding="utf-8")
    assert main(["size", str(path)]) == 2
    message = _one_line_error(capsys)
    assert message.startswith(f"workbench: error: {path}: ") and expected in message, message


@pytest.mark.parametrize("argv", [["list"], ["--help"], ["size", str(APPENDIX)]], ids=["list", "help", "size"])
@pytest.mark.parametrize("reader", ["import sys; sys.stdin.readline()", "pass"], ids=["reads-a-line", "reads-nothing"])
def test_a_closed_pipe_ends_quietly_with_exit_code_0(argv, reader):
    """``workbench list | head -1``: no traceback, no internal error; exit 0 (the reader asked for no more). The
    reader that reads nothing is gone before the first write, so the write must fail."""
    read, write = os.pipe()
    consumer = subprocess.Popen([sys.executable, "-c", reader], stdin=read)
    os.close(read)
    if reader == "pass":
        consumer.wait(timeout=60)
    writer = subprocess.Popen([*WORKBENCH, *argv], stdout=write, stderr=subprocess.PIPE, cwd=ROOT)
    os.close(write)
    _, err = writer.communicate(timeout=120)
    consumer.wait(timeout=60)
    assert writer.returncode == 0 and err.decode() == "", err.decode()


def test_a_closed_pipe_in_process_returns_0_without_a_word(monkeypatch, capsys):
    class Closed(io.StringIO):
        def write(self, text):
            raise BrokenPipeError(32, "Broken pipe")

    monkeypatch.setattr(sys, "stdout", Closed())
    assert main(["list"]) == 0
    assert capsys.readouterr().err == ""


def _interrupted_cleanly(result_code: int, err: str, output: Path) -> None:
    lines = err.strip().splitlines()
    assert result_code == 130, err
    assert lines and lines[-1] == "workbench: interrupted", err
    assert "Traceback" not in err and all(line.startswith("workbench: ") for line in lines), err
    assert not output.exists() or sorted(p.name for p in output.iterdir()) == ["index.html", "results.json"]
    assert not [p for p in output.parent.iterdir() if p.name.startswith(".")]


@pytest.mark.parametrize("module", ["numpy", "casadi", "control"])
def test_ctrl_c_while_a_command_imports_a_numerical_library(tmp_path, module):
    """SIGINT exactly when ``tune`` first imports numpy, casadi or control (an import hook sends it)."""
    output = tmp_path / "out"
    probe = (f"import os, signal, sys\n"
             f"class Interrupt:\n"
             f"    def find_spec(self, name, path=None, target=None):\n"
             f"        if name == {module!r}:\n"
             f"            os.kill(os.getpid(), signal.SIGINT)\n"
             f"sys.meta_path.insert(0, Interrupt())\n"
             f"sys.argv = ['workbench', 'tune', {str(APPENDIX)!r}, '-o', {str(output)!r}]\n"
             f"from workbench.cli import main\n"
             f"sys.exit(main())\n")
    result = subprocess.run([sys.executable, "-c", probe], capture_output=True, text=True, cwd=tmp_path, timeout=120)
    _interrupted_cleanly(result.returncode, result.stderr, output)
    assert not output.exists()


#: a probe wrapping CasADi's nlpsol so that the first NLP solve of a tune is interrupted: ``ipopt`` sends SIGINT
#: 1 ms into the solve (CasADi's IPOPT interface catches it, logs a warning and returns the iterate), ``swallowed``
#: does deterministically what such a library does (the interrupt is raised and caught just before the solve)
SOLVE_PROBE = """
import os, signal, sys, threading
import casadi
real, done = casadi.nlpsol, []
def nlpsol(*args, **options):
    solver = real(*args, **options)
    class Interrupted:
        def __getattr__(self, name):
            return getattr(solver, name)
        def __call__(self, *args, **kwargs):
            if not done:
                done.append(1)
                if MODE == "ipopt":
                    threading.Timer(1e-3, os.kill, (os.getpid(), signal.SIGINT)).start()
                else:
                    try:
                        os.kill(os.getpid(), signal.SIGINT)
                    except KeyboardInterrupt:
                        pass
            return solver(*args, **kwargs)
    return Interrupted()
casadi.nlpsol = nlpsol
sys.argv = ["workbench", "tune", DESIGN, "-o", OUTPUT]
from workbench.cli import main
sys.exit(main())
"""


@pytest.mark.parametrize("mode", ["swallowed", "ipopt"])
def test_ctrl_c_that_a_solver_catches_still_ends_the_run(tmp_path, mode):
    """An interrupt that CasADi's IPOPT interface (or any library) catches and carries on from is raised again: the
    tune stops with 130 instead of finishing, and the library's own warning line is not shown."""
    output = tmp_path / "out"
    probe = f"MODE, DESIGN, OUTPUT = {mode!r}, {str(APPENDIX)!r}, {str(output)!r}\n" + SOLVE_PROBE
    result = subprocess.run([sys.executable, "-c", probe], capture_output=True, text=True, cwd=tmp_path, timeout=120)
    _interrupted_cleanly(result.returncode, result.stderr, output)


@pytest.mark.parametrize("delay", [0.5, 2.0], ids=["importing", "tuning"])
def test_ctrl_c_during_tune_exits_130_without_a_traceback(tmp_path, delay):
    """SIGINT to ``workbench tune`` while it loads its libraries (0.5 s) or while IPOPT solves (2 s: CasADi catches
    the interrupt there and would carry on); no report folder is left half written."""
    import signal
    import time
    output = tmp_path / "out"
    process = subprocess.Popen([*WORKBENCH, "tune", "designs/rydberg_appendix1.toml", "-o", str(output)],
                               stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, cwd=ROOT)
    time.sleep(delay)
    process.send_signal(signal.SIGINT)
    _, err = process.communicate(timeout=120)
    _interrupted_cleanly(process.returncode, err, output)


BAD_EXAMPLE = '''"""A made-up reproduction: one row agrees, one differs with its reason, one differs unexplained.

It checks :class:`~workbench.reproduction.Comparison` rows with ``tolerance = 0.01``; see
:func:`workbench.reproduction.run_example` and **no** other source.
"""

from workbench.reproduction import Comparison


def comparisons():
    return [Comparison("agrees", 1.0, 1.0), Comparison("``x`` rounded", 1.0, 1.2, note="the :mod:`book` rounds"),
            Comparison("unexplained", 1.0, 1.5)]
'''


@pytest.fixture
def made_up_reproduction(tmp_path, monkeypatch):
    """A working folder whose designs/examples/ holds one made-up reproduction, ``made_up``."""
    examples = tmp_path / "designs" / "examples"
    examples.mkdir(parents=True)
    (examples / "made_up.py").write_text(BAD_EXAMPLE, encoding="utf-8")
    monkeypatch.chdir(tmp_path)
    return tmp_path


def test_reproduce_prints_a_summary_line_and_fails_on_an_unexplained_row(made_up_reproduction, capsys):
    output = made_up_reproduction / "out"
    assert main(["reproduce", "-o", str(output), "--quiet"]) == 1
    out = capsys.readouterr().out.strip().splitlines()
    assert out[-1] == "1 reproduction run: 3 rows, 1 ok, 1 explained discrepancy, 1 failed (in made_up)"
    page = (output / "index.html").read_text(encoding="utf-8")
    assert '<a href="made_up/index.html"><code>made_up</code></a>' in page and "FAILED" in page
    assert "1 / 3 agree" in page and (output / "made_up" / "index.html").is_file()


def test_reproduce_json_keeps_stdout_json_and_the_summary_on_stderr(made_up_reproduction, capsys):
    assert main(["reproduce", "made_up", "--json", "--no-report"]) == 1
    captured = capsys.readouterr()
    assert list(json.loads(captured.out)) == ["made_up"]
    assert captured.err.strip().splitlines()[-1] == ("workbench: 1 reproduction run: 3 rows, 1 ok, 1 explained "
                                                     "discrepancy, 1 failed (in made_up)")


def test_reproduction_pages_render_rest_markup_as_code(made_up_reproduction, capsys):
    output = made_up_reproduction / "out"
    main(["reproduce", "made_up", "-o", str(output), "--quiet"])
    page = (output / "made_up" / "index.html").read_text(encoding="utf-8")
    assert "<code>Comparison</code> rows with <code>tolerance = 0.01</code>" in page
    assert "<code>workbench.reproduction.run_example</code> and <strong>no</strong> other" in page
    assert "<code>x</code> rounded" in page and "the <code>book</code> rounds" in page
    assert not RAW_REST.search(page) and "``" not in page
    assert "<title>A made-up reproduction" in page


def test_reproduce_summary_of_two_shipped_examples(tmp_path, capsys):
    assert main(["reproduce", "rydberg_4_1_1", "rydberg_ch3_valves", "-o", str(tmp_path), "--quiet"]) == 0
    out = capsys.readouterr().out.strip().splitlines()
    rows = [row for name in ("rydberg_4_1_1", "rydberg_ch3_valves")
            for row in json.loads((tmp_path / name / "results.json").read_text())["rows"]]
    ok = sum(row["ok"] for row in rows)
    discrepancies = "discrepancy" if len(rows) - ok == 1 else "discrepancies"
    assert out[-1] == (f"2 reproductions run: {len(rows)} rows, {ok} ok, {len(rows) - ok} explained {discrepancies}, "
                       "0 failed")
    page = (tmp_path / "index.html").read_text(encoding="utf-8")
    assert page.count('<a href="') == 2


RAW_REST = re.compile(r":(?:[a-z]+:)?[a-z]+:`")


def test_reproduce_all_writes_an_index_linking_every_page_with_its_status(reproduced_all):
    _, folder, printed = reproduced_all
    rows = json.loads(printed)
    page = (folder / "index.html").read_text(encoding="utf-8")
    assert page.startswith("<!DOCTYPE html>") and "<script" not in page
    for name in rows:
        assert f'<a href="{name}/index.html"><code>{name}</code></a>' in page, name
        assert (folder / name / "index.html").is_file()
    total, ok = sum(len(t) for t in rows.values()), sum(row["ok"] for t in rows.values() for row in t)
    assert f"{ok} / {total} agree" in page and "0 failed" in page
    assert page.count('class="verdict explained"') == sum(any(not row["ok"] for row in t) for t in rows.values())
    assert page.count('class="verdict pass"') == sum(all(row["ok"] for row in t) for t in rows.values())
    assert not list(folder.glob(".*"))


def test_reproduction_pages_show_no_raw_rest_markup(reproduced_all):
    """The example scripts' docstrings use :class:, :func:, :mod: and ``literals``: the pages show code text."""
    _, folder, printed = reproduced_all
    for name in json.loads(printed):
        page = (folder / name / "index.html").read_text(encoding="utf-8")
        assert not RAW_REST.search(page) and "``" not in page, name
    page = (folder / "manipulator_joint" / "index.html").read_text(encoding="utf-8")
    assert "<code>RolloutTuner</code>" in page and "<strong>no numbers at all</strong>" in page


def test_a_failing_design_gets_its_ways_forward_unless_asked_not_to(tmp_path, capsys):
    design = ROOT / "designs" / "rydberg_appendix1.toml"
    assert main(["analyse", str(design), "-o", str(tmp_path / "advised")]) == 1
    printed = capsys.readouterr().out
    assert "ways forward" in printed and "would pass       add dynamic pressure feedback" in printed
    advice = json.loads((tmp_path / "advised" / "results.json").read_text())["advice"]
    assert any(remedy["passed"] for remedy in advice["remedies"])
    assert main(["analyse", str(design), "-o", str(tmp_path / "plain"), "--no-advice", "--quiet"]) == 1
    assert json.loads((tmp_path / "plain" / "results.json").read_text())["advice"] is None
    assert "ways forward" not in capsys.readouterr().out


def test_export_writes_the_controller_code_from_a_results_file(tmp_path, capsys):
    design = ROOT / "designs" / "rydberg_appendix1_pressure_feedback.toml"
    assert main(["analyse", str(design), "-o", str(tmp_path / "report"), "--quiet"]) in (0, 1)
    results = str(tmp_path / "report" / "results.json")
    assert main(["export", results, "--format", "c", "-o", str(tmp_path / "code"), "--sample-time", "1 ms"]) == 0
    assert sorted(p.suffix for p in (tmp_path / "code").iterdir()) == [".c", ".h"]
    assert main(["export", results, "--format", "csv", "-o", str(tmp_path / "sheet"), "--quiet"]) == 0
    assert main(["export", results, "--format", "st", "-o", str(tmp_path / "st"), "--quiet"]) == 2
    assert "sample_time" in capsys.readouterr().err


def test_list_names_the_design_file_kinds_and_prints_json(capsys):
    """`list` says where a design file writes each model and by which kind (FourWayValve is `four_way`)."""
    assert main(["list", "plants"]) == 0
    assert 'FourWayValve [plant.valve] kind = "four_way":' in capsys.readouterr().out
    assert main(["list", "--json"]) == 0
    listing = json.loads(capsys.readouterr().out)
    entries = {entry["class"]: entry for entry in listing["models"]}
    assert (entries["FourWayValve"]["table"], entries["FourWayValve"]["kind"]) == ("plant.valve", "four_way")
    assert all(entry["table"] for entry in listing["models"])
    rated = next(p for p in entries["FourWayValve"]["parameters"] if p["name"] == "rated_flow")
    assert rated == {"name": "rated_flow", "required": True, "default": None, "unit": "m^3/s", "tunable": False}
    assert {"gain_margin", "phase_margin", "static_stiffness"} <= {spec["kind"] for spec in listing["specs"]}


def test_the_design_script_writes_the_report_pair(tmp_path, capsys):
    """`python designs/rydberg_appendix1.py FOLDER` writes index.html and results.json as `workbench tune` does."""
    from workbench.reproduction import load_example
    script = load_example(ROOT / "designs" / "rydberg_appendix1.py")
    results = script.main(str(tmp_path / "scripted"))
    written = json.loads((tmp_path / "scripted" / "results.json").read_text())
    assert written["loop"]["K_v"] == pytest.approx(results["loop"]["K_v"]) and not written["passed"]
    page = (tmp_path / "scripted" / "index.html").read_text()
    assert page.startswith("<!DOCTYPE html>") and "Ways forward" in page


def test_the_tradeoff_front_passes_through_the_books_design(capsys):
    """Appendix 1, P control: static stiffness against gain margin. The front passes through the book's design
    (6 dB, 4.0e6 N/m) and shows that 5e6 N/m needs the margin cut to about 4 dB (S = K_v·A_p²/K_ce)."""
    assert main(["tradeoff", str(APPENDIX), "--spec", "gain_margin", "--limits", "4", "5", "6 dB", "8",
                 "--measure", "static_stiffness", "--json", "--quiet"]) == 0
    rows = json.loads(capsys.readouterr().out)
    stiffness = [row["measured"]["static_stiffness"] for row in rows]
    assert [row["limit"] for row in rows] == [4.0, 5.0, 6.0, 8.0] and all(row["success"] for row in rows)
    assert stiffness[2] == pytest.approx(4.0e6, rel=0.01) and stiffness[0] > 5e6 > stiffness[1]
    assert all(a > b for a, b in zip(stiffness, stiffness[1:]))  # more margin, less stiffness
    assert [row["measured"]["gain_margin"] for row in rows] == pytest.approx([4.0, 5.0, 6.0, 8.0], abs=1e-3)


def test_a_tradeoff_of_an_unknown_spec_is_refused(capsys):
    assert main(["tradeoff", str(APPENDIX), "--spec", "gain_margn", "--limits", "6"]) == 2
    assert "did you mean 'gain_margin'" in capsys.readouterr().err
    assert main(["tradeoff", str(APPENDIX), "--spec", "phase_margin", "--limits", "45"]) == 2
    assert "one of the design's specs" in capsys.readouterr().err
