"""The exported C, compiled with the system compiler, against the Python sampled law sample by sample.

Tolerance: 1e-12 A absolute on the current command (the commands here reach 30-80 mA). Both sides compute
the same IEEE operations: from the same start the currents agree to the last bits (about 1e-15 A at most),
from each side's own rest state to about 1e-13 A (``ServoController.initial_state`` is a least-squares
solve over states of mixed scales; ``<name>_init`` is the closed form).
"""

from __future__ import annotations

import re
import shutil
import subprocess

import numpy as np
import pytest
from export_harness import (
    ACCELERATION_FEEDBACK,
    P_CONTROL,
    PRESSURE_FEEDBACK,
    python_controller,
    python_law,
    recorded_inputs,
    results_of,
    variant,
)

from workbench.export import export_design

TOLERANCE = 1e-12  # A, absolute


@pytest.fixture(scope="module")
def compiler() -> str:
    found = shutil.which("cc") or shutil.which("gcc") or shutil.which("clang")
    if found is None:
        pytest.skip("no C compiler (cc, gcc or clang) on PATH")
    return found


def state_fields(header: str, name: str) -> list[str]:
    """The fields of ``<name>_state`` in the header, in order."""
    after_inputs = header.split(f"}} {name}_inputs;")[1]
    body = re.search(r"typedef struct \{\n(.*?)\n\} " + name + r"_state;", after_inputs, re.S).group(1)
    return re.findall(r"double (\w+);", body)


def run_c(compiler: str, files: dict[str, str], signals: tuple[str, ...], inputs: np.ndarray, folder, start=None):
    """Compile the export with a driver that reads one sample of inputs per line; the states after init and the
    currents. With ``start``, the states are set to it after init (the same start as the Python side)."""
    header_name = next(name for name in files if name.endswith(".h"))
    name = header_name.removesuffix("_controller.h")
    for file, text in files.items():
        (folder / file).write_text(text)
    fields = state_fields(files[header_name], name)[:-1]  # the last one is the current command
    scan = " ".join(["%lf"] * len(signals))
    overwrite = "" if start is None else " ".join(f"s.{f} = {float(v)!r};" for f, v in zip(fields, start))
    show = " ".join(f'printf("%.17g ", s.{f});' for f in fields)
    (folder / "driver.c").write_text(f"""#include <stdio.h>
#include "{header_name}"
int main(void)
{{
    {name}_state s;
    {name}_inputs in;
    int k = 0;
    while (scanf("{scan}", {", ".join(f"&in.{signal}" for signal in signals)}) == {len(signals)}) {{
        if (k++ == 0) {{
            {name}_init(&s, &in);
            {overwrite}
            {show}
            printf("\\n");
        }}
        printf("%.17g\\n", {name}_step(&s, &in));
    }}
    return 0;
}}
""")
    command = [compiler, "-std=c99", "-pedantic", "-Wall", "-Wextra", "-Werror", "-O2", "-ffp-contract=off",
               "driver.c", f"{name}_controller.c", "-o", "driver", "-lm"]
    built = subprocess.run(command, cwd=folder, capture_output=True, text=True)
    assert built.returncode == 0, f"the export does not compile warning-free:\n{built.stderr}"
    text = "\n".join(" ".join(repr(float(value)) for value in row) for row in inputs) + "\n"
    lines = subprocess.run([str(folder / "driver")], input=text, capture_output=True, text=True, check=True,
                           timeout=60).stdout.splitlines()
    rest = np.array([float(value) for value in lines[0].split()])
    return rest, np.array([float(value) for value in lines[1:]])


def compare(compiler, results, folder, sample_time=None) -> dict:
    """Export ``results`` as C, run it and the Python law on the recorded inputs; the differences."""
    files = export_design(results, "c", sample_time=sample_time)
    controller = python_controller(results, sample_time)
    inputs = recorded_inputs(controller)
    python, states = python_law(controller, inputs)
    c_rest, c_own = run_c(compiler, files, controller.signals, inputs, folder)
    python_from_c_rest, _ = python_law(controller, inputs, start=c_rest)
    _, c_same = run_c(compiler, files, controller.signals, inputs, folder, start=states[0])
    assert c_own.shape == python.shape == (inputs.shape[0],)
    return {"controller": controller, "files": files, "python": python, "states": states, "c": c_own,
            "c_rest": c_rest, "own_start": np.max(np.abs(c_own - python)),
            "same_start": max(np.max(np.abs(c_same - python)), np.max(np.abs(c_own - python_from_c_rest)))}


def test_pressure_feedback_design_c_matches_python(compiler, pressure_feedback_results, tmp_path):
    """The tuned Appendix-1 pressure-feedback design (continuous) exported at 1 ms."""
    run = compare(compiler, pressure_feedback_results, tmp_path, sample_time=1e-3)
    kp = next(p["value"] for p in pressure_feedback_results["controller"]["parameters"] if p["name"] == "pid.kp")
    assert f"{kp:.16e}" in run["files"]["rydberg_appendix1_pressure_feedback_controller.c"]  # the tuned gain
    assert np.ptp(run["python"]) > 0.05  # the record moves the command over 50 mA
    assert run["own_start"] <= TOLERANCE
    assert run["same_start"] <= TOLERANCE


@pytest.mark.parametrize("path", [ACCELERATION_FEEDBACK, P_CONTROL], ids=["acceleration_feedback", "p_control"])
def test_continuous_designs_exported_at_an_explicit_sample_time(compiler, path, tmp_path):
    if path == ACCELERATION_FEEDBACK:  # without its [comparison] of MPC contenders, which takes seconds
        path = variant(tmp_path, path, "acceleration_feedback", {}, {})
    run = compare(compiler, results_of(path, tune=False), tmp_path, sample_time=2e-3)
    assert run["controller"].sample_time == 2e-3
    assert run["own_start"] <= TOLERANCE and run["same_start"] <= TOLERANCE


VARIANTS = {
    # PID with derivative filter and set-point weights, clamping, Tustin, both feed-forwards, pre-filter,
    # dynamic pressure feedback
    "pid_clamping_tustin": (PRESSURE_FEEDBACK, {
        "pid": {"ki": "4 A/(m*s)", "kd": "0.004 A*s/m", "derivative_filter_time": "2 ms", "setpoint_weight": 0.8,
                "derivative_weight": 0.3},
        "controller": {"output_limits": ["-30 mA", "30 mA"], "sample_time": "1 ms", "anti_windup": "clamping"},
        "feedforward": [{"kind": "velocity", "gain": "0.03 A*s/m", "filter_bandwidth": "300 rad/s"},
                        {"kind": "acceleration", "gain": "1e-4 A*s^2/m", "filter_bandwidth": "200 rad/s"}],
        "prefilter": {"bandwidth": "40 rad/s", "damping": 0.9}}),
    # back-calculation with its tracking time, backward Euler, velocity / acceleration / static pressure feedback
    "pid_back_calculation_euler": (ACCELERATION_FEEDBACK, {
        "pid": {"ki": "5 A/(m*s)", "kd": "0.002 A*s/m", "derivative_filter_time": "5 ms"},
        "controller": {"output_limits": ["-40 mA", "50 mA"], "sample_time": "2 ms", "anti_windup": "back-calculation",
                       "tracking_time": "0.05 s", "discretization": "backward-euler"},
        "feedbacks": [{"kind": "velocity", "gain": "1e-3 A*s/m"}, {"kind": "pressure", "gain": "1e-10 A/Pa"}]}),
    # back-calculation with the default tracking time kp/ki, full derivative weight
    "pid_back_calculation_default_tracking": (PRESSURE_FEEDBACK, {
        "pid": {"ki": "3 A/(m*s)", "kd": "0.003 A*s/m", "derivative_filter_time": "1 ms", "setpoint_weight": 0.5,
                "derivative_weight": 1.0},
        "controller": {"output_limits": ["-50 mA", "50 mA"], "sample_time": "0.5 ms",
                       "anti_windup": "back-calculation"}}),
}


@pytest.mark.parametrize("case", sorted(VARIANTS))
def test_sampled_pid_designs_c_matches_python(compiler, case, tmp_path):
    """Sampled PID designs whose record saturates the output: the anti-windup path runs."""
    base, keys = VARIANTS[case]
    path = variant(tmp_path, base, case, keys["pid"], keys["controller"], keys.get("feedforward"),
                   keys.get("feedbacks"), keys.get("prefilter"))
    run = compare(compiler, results_of(path, tune=False), tmp_path)
    lower, upper = run["controller"].output_limits
    saturated = (run["python"] <= lower) | (run["python"] >= upper)
    assert 10 <= saturated.sum() <= saturated.size - 10  # into the limit and out again
    integral = run["states"][:, -1]
    assert np.ptp(integral) > 1e-3  # A: the integral acts
    assert run["own_start"] <= TOLERANCE
    assert run["same_start"] <= TOLERANCE


def test_clamping_freezes_the_integral_while_saturated(compiler, tmp_path):
    """In the clamping case the record holds the integral while the error pushes the output into its limit."""
    base, keys = VARIANTS["pid_clamping_tustin"]
    path = variant(tmp_path, base, "clamping", keys["pid"], keys["controller"], keys["feedforward"], None,
                   keys["prefilter"])
    run = compare(compiler, results_of(path, tune=False), tmp_path)
    frozen = np.diff(run["states"][:, -1]) == 0
    lower, upper = run["controller"].output_limits
    at_limit = (run["python"][:-1] >= upper) | (run["python"][:-1] <= lower)
    assert at_limit.sum() >= 10 and frozen[at_limit].mean() > 0.5
    assert not frozen[1:][~at_limit[1:]].any()  # after the first sample, whose error is zero
    assert run["own_start"] <= TOLERANCE


def test_c_rest_state_is_the_python_initial_state(compiler, tmp_path):
    """``<name>_init`` charges the filters as ``ServoController.initial_state`` does (lstsq there: 1e-9 relative)."""
    base, keys = VARIANTS["pid_clamping_tustin"]
    path = variant(tmp_path, base, "rest", keys["pid"], keys["controller"], keys["feedforward"], None,
                   keys["prefilter"])
    run = compare(compiler, results_of(path, tune=False), tmp_path)
    scale = np.maximum(np.abs(run["states"][0]), 1.0)
    np.testing.assert_allclose(run["c_rest"] / scale, run["states"][0] / scale, rtol=0, atol=1e-9)
