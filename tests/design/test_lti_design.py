"""Any LTI system as the plant: `[plant] kind = "lti"` in a design file, and control systems in Python."""

import json
from pathlib import Path

import control
import numpy as np
import pytest

from workbench.cli import main
from workbench.controllers import PID, ServoController
from workbench.design import parse_design
from workbench.tuning.problem import Scenario

ROOT = Path(__file__).parents[2]
LAG = ROOT / "designs" / "lti_third_order_lag.toml"


def _design(plant: dict, **extra) -> dict:
    return {"design": {"name": "lti"}, "plant": {"kind": "lti", **plant},
            "controller": {"pid": {"kp": {"value": 0.5, "bounds": [0.01, 10.0]}}},
            "specs": [{"kind": "gain_margin", "limit": 6.0}], **extra}


@pytest.fixture(scope="module")
def tuned(tmp_path_factory):
    folder = tmp_path_factory.mktemp("lti")
    assert main(["tune", str(LAG), "-o", str(folder), "--quiet"]) == 0
    return json.loads((folder / "results.json").read_text()), (folder / "index.html").read_text()


def test_a_third_order_lag_tunes_and_certifies_through_the_cli(tuned):
    results, page = tuned
    assert results["passed"] and results["plant"]["kind"] == "lti"
    assert results["plant"]["parameters"]["numerator"] == pytest.approx([1.0])
    assert results["plant"]["parameters"]["denominator"] == pytest.approx([1.0, 3.0, 3.0, 1.0])
    assert results["loop"]["static_stiffness_N_per_m"] is None  # no load input: not defined
    assert "An LTI plant" in page and page.count("<svg") == 6


def test_the_tuned_pi_meets_the_margins_by_python_control(tuned):
    """Independent check: L = (kp + ki/s)·1/(s + 1)³ by control.stability_margins."""
    values = {p["name"]: p["value"] for p in tuned[0]["controller"]["parameters"]}
    loop = control.tf([values["pid.kp"], values["pid.ki"]], [1.0, 0.0]) * control.tf([1.0], [1.0, 3.0, 3.0, 1.0])
    gain, phase = control.stability_margins(loop)[:2]
    assert 20 * np.log10(gain) >= 6.0 - 1e-6 and phase == pytest.approx(45.0, abs=1e-3)


@pytest.mark.parametrize("form", [
    {"zeros": [], "poles": [-1.0, -1.0, -1.0], "gain": 1.0},
    {"A": [[0.0, 1.0, 0.0], [0.0, 0.0, 1.0], [-1.0, -3.0, -3.0]], "B": [[0.0], [0.0], [1.0]],
     "C": [[1.0, 0.0, 0.0]], "D": [[0.0]]},
])
def test_every_form_gives_the_same_plant(form):
    reference = parse_design(_design({"numerator": [1.0], "denominator": [1.0, 3.0, 3.0, 1.0]})).lti
    other = parse_design(_design(form)).lti
    omega = np.logspace(-2, 2, 50)
    np.testing.assert_allclose(other(1j * omega), reference(1j * omega), rtol=1e-9)


def test_complex_poles_as_pairs():
    plant = parse_design(_design({"zeros": [], "poles": [[-1.0, 2.0], [-1.0, -2.0]], "gain": 5.0})).lti
    assert complex(plant(0.0)) == pytest.approx(1.0)


@pytest.mark.parametrize("plant, extra, message", [
    ({"numerator": [1.0, 0.0, 0.0], "denominator": [1.0, 1.0]}, {}, "plant.denominator: must have a non-zero"),
    ({"zeros": [], "poles": [[-1.0, 2.0]], "gain": 1.0}, {}, "plant.poles: complex values must come in conjugate"),
    ({"numerator": [1.0]}, {}, "plant.denominator: is required"),
    ({"numerator": [1.0], "denominator": [1.0, 1.0], "poles": [-1.0]}, {}, "exactly one of"),
    ({"numerator": [1.0], "denominator": [1.0, float("nan")]}, {}, "plant.denominator[1]: must be a finite number"),
    ({"numerator": [1.0], "denominator": [1.0, 1.0]}, {"scenarios": {"positions": [0.5]}},
     "scenarios.positions: an LTI plant has no operating positions"),
    ({"numerator": [1.0], "denominator": [1.0, 1.0]}, {"monte_carlo": {"draws": 3}}, "[monte_carlo]"),
])
def test_bad_lti_plants_are_refused_by_key(plant, extra, message):
    with pytest.raises(Exception, match=message.replace("[", r"\[").replace("]", r"\]")):
        parse_design(_design(plant, **extra))


def test_a_controller_that_measures_what_the_plant_lacks_is_refused():
    data = _design({"numerator": [1.0], "denominator": [1.0, 1.0, 0.0]})
    data["controller"]["feedbacks"] = [{"kind": "velocity", "gain": 0.1}]
    with pytest.raises(Exception, match=r"controller: reads \['velocity'\]"):
        parse_design(data)


@pytest.mark.parametrize("plant", [control.tf([1.0], [1.0, 3.0, 3.0, 1.0]),
                                   control.ss(control.tf([1.0], [1.0, 3.0, 3.0, 1.0]))],
                         ids=["TransferFunction", "unnamed StateSpace"])
def test_python_control_systems_are_plants(plant):
    """The issue's two crashes: a TransferFunction (no attribute 'A') and an unnamed ss ('current' not in list)."""
    analysis = Scenario(name="lag", plant=plant).analyse(ServoController(pid=PID(kp=0.5)))
    assert analysis.gain_margin.value_db == pytest.approx(20 * np.log10(8.0 / 0.5), rel=1e-9)  # critical gain 8


def _tuned_variant(tmp_path, old: str, new: str) -> tuple[dict, dict]:
    """The lag's design file with ``old`` replaced by ``new``, tuned through the CLI (it must pass): its results and
    its tuned parameter values."""
    design = tmp_path / "variant.toml"
    design.write_text(LAG.read_text(encoding="utf-8").replace(old, new), encoding="utf-8")
    assert main(["tune", str(design), "-o", str(tmp_path / "out"), "--quiet", "--no-advice"]) == 0
    results = json.loads((tmp_path / "out" / "results.json").read_text())
    return results, {p["name"]: p["value"] for p in results["controller"]["parameters"]}


def test_time_domain_specs_on_an_lti_plant_tune_to_a_certified_pass(tmp_path):
    """Overshoot ≤ 20 % and settling ≤ 20 s beside the margins: certified on the exact linear step, and the tuner
    finds a design (the margin-limited gain ray overshoots; it then tunes from the given start too). Independent
    check by python-control's step_info on the same closed loop."""
    _, values = _tuned_variant(tmp_path, "[scenarios]", '[[specs]]\nkind = "overshoot"\nlimit = 0.2\n\n'
                               '[[specs]]\nkind = "settling_time"\nlimit = "20 s"\n\n[scenarios]')
    closed = control.feedback(control.tf([values["pid.kp"], values["pid.ki"]], [1.0, 0.0])
                              * control.tf([1.0], [1.0, 3.0, 3.0, 1.0]))
    info = control.step_info(closed, T=np.linspace(0.0, 30.0, 6001), SettlingTimeThreshold=0.02)
    assert info["Overshoot"] <= 20.0 + 1e-6 and info["SettlingTime"] <= 20.0


def test_a_sampled_controller_on_an_lti_plant_is_certified_on_the_sampled_loop(tmp_path, tuned):
    """Ts = 0.5 s (a quarter of the lag's time constant sum): the margins are the ZOH loop's, as python-control's
    stability_margins on c2d(G, zoh) with the Tustin PI computes them, and sampling costs loop gain."""
    results, values = _tuned_variant(tmp_path, "[controller.pid]", '[controller]\nsample_time = "0.5 s"\n\n'
                                     "[controller.pid]")
    ts = 0.5
    pi = control.tf([values["pid.kp"]], [1.0], ts) + control.tf([values["pid.ki"] * ts / 2] * 2, [1.0, -1.0], ts)
    gain, phase = control.stability_margins(pi * control.c2d(control.tf([1.0], [1.0, 3.0, 3.0, 1.0]), ts, "zoh"))[:2]
    assert results["loop"]["gain_margin_db"] == pytest.approx(20 * np.log10(gain), rel=1e-9)
    assert results["loop"]["phase_margin_deg"] == pytest.approx(phase, rel=1e-9)
    assert results["loop"]["K_v"] < tuned[0]["loop"]["K_v"]  # the continuous design's


@pytest.mark.parametrize("spec", [{"kind": "static_stiffness", "limit": "1e6 N/m"},
                                  {"kind": "dynamic_compliance", "limit": "1e-6 m/N", "band": ["1 rad/s", "10 rad/s"]}])
def test_stiffness_specs_cannot_pass_on_a_plant_without_a_load_input(spec):
    """The design file refuses them by key; through the Python API the stiffness is NaN (not defined), so the
    spec fails rather than passing on an infinite stiffness nobody measured."""
    data = _design({"numerator": [1.0], "denominator": [1.0, 3.0, 3.0, 1.0]})
    with pytest.raises(Exception, match="specs\\[1\\].kind: .* needs a load-force input"):
        parse_design({**data, "specs": [*data["specs"], spec]})
    from workbench import specs
    from workbench.tuning.problem import TuningProblem
    cls = specs.SPECS[spec["kind"]]
    built = (cls(limit=1e6) if spec["kind"] == "static_stiffness" else cls(limit=1e-6, band=(1.0, 10.0)))
    problem = TuningProblem(controller=ServoController(pid=PID(kp=0.5, ki=0.1)), specs=(built,),
                            scenarios=(Scenario(name="lag", plant=control.tf([1.0], [1.0, 3.0, 3.0, 1.0])),))
    verdict = next(v for v in problem.certify(problem.controller) if v.kind == spec["kind"])
    assert not verdict.passed and np.isnan(verdict.value)
