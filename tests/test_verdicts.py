"""Every PASS is true: the run's verdict is the worst over scenarios, loop points and Monte Carlo draws, and the
measures behind it cannot be gamed by integral action or feed-forward (issue "Every PASS is true")."""

import copy
import json
import math
import tomllib
from pathlib import Path

import control
import numpy as np
import pytest
import tomli_w

from workbench.analysis import evaluate
from workbench.cli import main
from workbench.design import parse_design
from workbench.errors import DesignFileError
from workbench.run import run_design

DESIGNS = Path(__file__).parents[1] / "designs"


def design_data(name: str) -> dict:
    return tomllib.loads((DESIGNS / f"{name}.toml").read_text(encoding="utf-8"))


def without_published(data: dict) -> dict:
    data = copy.deepcopy(data)
    data.pop("published", None)
    data.pop("comparison", None)
    return data


@pytest.fixture(scope="module")
def pressure_feedback():
    data = without_published(design_data("rydberg_appendix1_pressure_feedback"))
    return run_design(parse_design(data, "pf.toml"), tune=True)


def test_margins_are_certified_at_every_loop_point(pressure_feedback):
    """The pressure-feedback design: the position loop (inner loop closed) holds less gain margin than the valve
    input; the verdict and the headline take the smallest and name the point."""
    margins = pressure_feedback["loop"]["margins"]
    assert set(margins) == {"valve_input", "position_feedback", "pressure_feedback"}
    smallest = min(margins, key=lambda point: margins[point]["gain_margin_db"])
    assert smallest == "position_feedback"
    assert margins["position_feedback"]["gain_margin_db"] < margins["valve_input"]["gain_margin_db"] - 3.0
    verdict = next(v for v in pressure_feedback["specs"] if v["kind"] == "gain_margin")
    assert verdict["at"] == "position_feedback" and verdict["passed"]
    assert verdict["value"] == pressure_feedback["loop"]["gain_margin_db"] >= 6.0 - 1e-6
    assert pressure_feedback["passed"]


def test_the_margin_at_the_position_feedback_equals_python_control(pressure_feedback):
    """The position loop rebuilt with python-control's interconnect from the tuned gains gives the same margin."""
    from workbench.analysis.closed_loop import _renamed, siso
    data = without_published(design_data("rydberg_appendix1_pressure_feedback"))
    design = parse_design(data, "pf.toml")
    values = {p["name"]: p["value"] for p in pressure_feedback["controller"]["parameters"]}
    controller = design.controller.with_values(values).to_statespace()
    plant = design.scenarios()[0].linear_plant()
    inputs = ["position_measured" if name == "position" else name for name in controller.input_labels]
    loop = control.interconnect([plant, _renamed(controller, inputs=inputs)], inplist=["position_measured"],
                                outlist=["position"], inputs=["position_measured"], outputs=["position"],
                                check_unused=False)
    gm, *_ = control.stability_margins(siso(loop, "position", "position_measured", sign=-1.0))
    measured = pressure_feedback["loop"]["margins"]["position_feedback"]["gain_margin_db"]
    assert measured == pytest.approx(20 * math.log10(gm), abs=1e-6)


def test_a_margin_spec_can_name_its_loop_point_and_a_wrong_name_is_refused():
    data = without_published(design_data("rydberg_appendix1_pressure_feedback"))
    data["specs"][0]["at"] = "valve_input"
    design = parse_design(data, "pf.toml")
    assert design.specs[0].at == "valve_input"
    data["specs"][0]["at"] = "velocity_feedback"
    with pytest.raises(DesignFileError, match=r"pf.toml: specs\[0\].at: 'velocity_feedback' .*pressure_feedback"):
        parse_design(data, "pf.toml")


def test_the_headline_shows_the_worst_scenario_not_the_first():
    """End of stroke first, mid-stroke second: the mid-stroke loop (lowest ωh) sits on the 6 dB limit and is the
    one the headline, the loop table and the figures show."""
    data = without_published(design_data("rydberg_appendix1"))
    data["scenarios"]["positions"] = ["0.9 m", "0.5 m"]
    results = run_design(parse_design(data, "two.toml"), tune=True)
    by_name = {s["name"]: s["loop"]["gain_margin_db"] for s in results["scenarios"]}
    assert by_name["x = 0.9 m"] > by_name["x = 0.5 m"] + 1.0
    assert results["loop"]["scenario"] == "x = 0.5 m"
    assert results["loop"]["gain_margin_db"] == pytest.approx(min(by_name.values()))
    assert results["series"]["bode"]["scenario"] == "x = 0.5 m"
    assert [s["worst"] for s in results["scenarios"]] == [False, True]


def test_monte_carlo_failures_fail_the_run_and_reach_the_terminal(tmp_path, capsys):
    """A design passing every nominal spec but few random plants exits 1 and says so; a lower required
    pass rate is honoured."""
    data = without_published(design_data("rydberg_appendix1_pressure_feedback"))
    data["monte_carlo"] = {"draws": 12, "seed": 3, "bulk_modulus": ["0.6 GPa", "1.0 GPa"], "mass": ["900 kg", "1200 kg"]}
    path = tmp_path / "mc.toml"
    path.write_text(tomli_w.dumps(data), encoding="utf-8")
    code = main(["tune", str(path), "-o", str(tmp_path / "out"), "--quiet"])
    out = capsys.readouterr().out
    assert code == 1 and ": FAIL" in out
    assert "FAIL monte_carlo" in out and "worst draw" in out
    results = _read(tmp_path / "out")
    study = results["monte_carlo"]
    assert results["specs_met"] and not results["passed"]
    assert study["passed"] < study["draws"] and not study["meets_requirement"]
    assert study["worst_draw"]["failed"]
    low, high = study["confidence_interval"]
    assert low <= study["pass_rate"] <= high

    data["monte_carlo"]["required_pass_rate"] = max(study["pass_rate"] - 0.01, 0.01)
    path.write_text(tomli_w.dumps(data), encoding="utf-8")
    assert main(["tune", str(path), "-o", str(tmp_path / "out"), "--quiet"]) == 0


def test_robust_tuning_raises_the_pass_rate_on_fresh_draws():
    """±10 % bulk modulus and mass: the nominal P design sits on its 6 dB limit and fails part of the draws;
    designed against the failing training draws it passes the study's fresh draws."""
    data = without_published(design_data("rydberg_appendix1"))
    data["specs"] = [spec for spec in data["specs"] if spec["kind"] == "gain_margin"]
    data["monte_carlo"] = {"draws": 20, "seed": 5, "bulk_modulus": ["0.9 GPa", "1.1 GPa"],
                           "mass": ["810 kg", "990 kg"], "robust": True, "training_draws": 20}
    results = run_design(parse_design(data, "robust.toml"), tune=True)
    study = results["monte_carlo"]
    assert study["robust"]["before_pass_rate"] < 0.8
    assert study["pass_rate"] == 1.0 and results["passed"]
    assert study["robust"]["added"]
    assert results["loop"]["gain_margin_db"] > 6.0  # the nominal plant now keeps a reserve


def test_stiffness_with_integral_action_is_measured_at_the_lowest_frequency():
    """A PI design: the static stiffness is infinite, the spec measures |F/X|(j·0.1 rad/s) instead and can fail."""
    data = without_published(design_data("rydberg_appendix1"))
    data["controller"]["pid"]["ki"] = "0.02 A/(m*s)"
    data["tuner"] = {"enabled": False}
    design = parse_design(data, "pi.toml")
    results = run_design(design, tune=False)
    stiffness = next(v for v in results["specs"] if v["kind"] == "static_stiffness")
    assert results["loop"]["static_stiffness_N_per_m"] == math.inf
    scenario = design.scenarios()[0]
    compliance = scenario.analyse(design.controller).loop.channel("position", "load_force")
    expected = 1.0 / abs(evaluate(compliance, 0.1)[0])
    assert stiffness["value"] == pytest.approx(expected, rel=1e-9)
    assert stiffness["at"] == "0.1 rad/s" and not stiffness["passed"]


def test_a_stiffness_band_takes_the_smallest_dynamic_stiffness():
    data = without_published(design_data("rydberg_appendix1"))
    data["specs"] = [{"kind": "static_stiffness", "limit": "1e5 N/m", "omega_max": "200 rad/s"}]
    data["controller"]["pid"]["kp"] = "0.46 A/m"
    data["tuner"] = {"enabled": False}
    design = parse_design(data, "band.toml")
    compliance = design.scenarios()[0].analyse(design.controller).loop.channel("position", "load_force")
    omega = np.logspace(-4, math.log10(200.0), 20001)
    expected = np.min(1.0 / np.abs(evaluate(compliance, omega)))
    stiffness = next(v for v in run_design(design, tune=False)["specs"] if v["kind"] == "static_stiffness")
    # the refined minimum is at or below the dense grid's (which steps 7e-4 decades past it)
    assert expected * (1 - 1e-4) <= stiffness["value"] <= expected * (1 + 1e-12)
    assert stiffness["value"] < 0.3 * 4.0e6  # near the hydraulic resonance, far below the static 4e6 N/m


def test_feed_forward_cannot_meet_a_feedback_bandwidth():
    """A tiny P gain with a large velocity feed-forward tracks fast, but its feedback loop is slow: the default
    (feedback) bandwidth spec fails while the reference channel passes."""
    data = without_published(design_data("rydberg_appendix1"))
    data["controller"]["pid"]["kp"] = "0.005 A/m"
    data["controller"]["feedforward"] = [{"kind": "velocity", "gain": "0.0333 A*s/m"}]
    data["specs"] = [{"kind": "bandwidth_min", "limit": "12 rad/s"},
                     {"kind": "bandwidth_min", "limit": "12 rad/s", "channel": "reference"}]
    data["tuner"] = {"enabled": False}
    results = run_design(parse_design(data, "ff.toml"), tune=False)
    feedback, reference = (v for v in results["specs"] if v["kind"] == "bandwidth_min")
    assert (feedback["at"], feedback["passed"]) == ("feedback", False)
    assert (reference["at"], reference["passed"]) == ("reference", True)
    assert results["loop"]["feedback_bandwidth_rad_s"] < 1.0 < 12.0 < results["loop"]["bandwidth_rad_s"]


def test_an_unstable_loop_is_shown_failed_on_the_terminal(tmp_path, capsys):
    data = without_published(design_data("rydberg_appendix1"))
    data["controller"]["pid"]["kp"] = "5 A/m"
    data["tuner"] = {"enabled": False}
    path = tmp_path / "unstable.toml"
    path.write_text(tomli_w.dumps(data), encoding="utf-8")
    assert main(["analyse", str(path), "-o", str(tmp_path / "out"), "--quiet"]) == 1
    out = capsys.readouterr().out
    assert "FAIL closed_loop_stable" in out and "UNSTABLE" in out


def test_a_tuned_parameter_at_its_bound_is_flagged(tmp_path, capsys):
    data = without_published(design_data("rydberg_appendix1"))
    data["controller"]["pid"]["kp"] = {"value": "0.2 A/m", "bounds": ["0.01 A/m", "0.3 A/m"]}
    results = run_design(parse_design(data, "bound.toml"), tune=True)
    assert results["tuning"]["at_bounds"] == ["pid.kp (upper)"]
    assert next(p for p in results["controller"]["parameters"] if p["name"] == "pid.kp")["at_bound"] == "upper"


def _read(directory: Path) -> dict:
    return json.loads((directory / "results.json").read_text(encoding="utf-8"))


def _plant_design(centre_leakage: str, friction: str | None = None) -> dict:
    """Appendix 1 with the servo given as a ``[plant]``: 90 L/min valve of ``centre_leakage``, 900 kg load."""
    data = without_published(design_data("rydberg_appendix1"))
    del data["requirements"]
    data["plant"] = {
        "supply_pressure": "210 bar", "transducer_gain": "10 V/m",
        "valve": {"kind": "four_way", "rated_flow": "90 L/min", "rated_current": "50 mA",
                  "centre_leakage": centre_leakage},
        "actuator": {"kind": "symmetric_cylinder", "piston_area": "20 cm^2", "stroke": "1 m"},
        "load": {"mass": "900 kg", **({"viscous_friction": friction} if friction else {})},
        "fluid": {"bulk_modulus": "1000 MPa"},
    }
    data["controller"]["pid"]["kp"] = "0.46 A/m"
    data["tuner"] = {"enabled": False}
    return data


def test_a_plant_without_any_damping_is_refused_by_name(tmp_path, capsys):
    """Kc0 = 0 and no friction: δh = 0, the loop is marginal at any gain; the CLI says why (exit 2), not "ok"."""
    path = tmp_path / "kc0.toml"
    path.write_text(tomli_w.dumps(_plant_design("0 m^5/(N*s)")), encoding="utf-8")
    assert main(["analyse", str(path), "-o", str(tmp_path / "out"), "--quiet"]) == 2
    error = capsys.readouterr().err
    assert error.count("\n") == 1 and str(path) in error and "delta_h" in error and "centre_leakage" in error
    assert not (tmp_path / "out").exists()


def test_a_barely_damped_plant_fails_on_its_stability_row(tmp_path, capsys):
    """Kc0 = 1e-14: the textbook gain closes an unstable loop; closed_loop_stable is printed as UNSTABLE and the
    margins read below their limits, not "ok"."""
    path = tmp_path / "kc0_small.toml"
    path.write_text(tomli_w.dumps(_plant_design("1e-14 m^5/(N*s)")), encoding="utf-8")
    code = main(["analyse", str(path), "-o", str(tmp_path / "out"), "--quiet"])
    captured = capsys.readouterr()
    results = _read(tmp_path / "out")
    stable = next(v for v in results["specs"] if v["kind"] == "closed_loop_stable")
    assert code == 1 and not stable["passed"] and "FAIL closed_loop_stable" in captured.out
    margin = next(v for v in results["specs"] if v["kind"] == "gain_margin")
    assert not margin["passed"] and margin["value"] < 0.0
