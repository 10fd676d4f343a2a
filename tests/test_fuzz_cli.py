"""Targeted mutants of the shipped designs through ``workbench.cli.main`` (issue 11, item 7).

Every mutant must keep the invariants of :func:`fuzzing.problems`: exit 2 with one line naming the
file and a key, or exit 0/1 with finite claimed numbers in results.json; no exit 3, no traceback,
no temporary files left. Each case also states its own outcome: the key (or whole-file reason) its
error names, or :data:`RUNS` for a design that must be analysed. ``benchmarks/fuzz_campaign.py``
runs the random ones.
"""

import datetime
import json
import math

import pytest
from fuzzing import (
    DELETE,
    Mutant,
    Mutator,
    bases,
    deep,
    dump,
    long_string,
    nonfinite_claims,
    problems,
    random_mutant,
    repeated,
    targeted,
)

from workbench import design as limits
from workbench.cli import main

RUNS = object()
MONTE_CARLO = {"bulk_modulus": ["800 MPa", "1200 MPa"], "draws": 3}
CONTENDERS = bases()["acceleration"]["comparison"]["controllers"]

CASES = [
    # deleted keys
    ("appendix", ("requirements", "supply_pressure"), DELETE, "requirements.supply_pressure: is required"),
    ("appendix", ("design",), DELETE, "design: is required"),
    ("appendix", ("specs", 0, "limit"), DELETE, "specs[0].limit: is required"),
    ("appendix", ("controller", "pid", "kp", "value"), DELETE, "controller.pid.kp.value: is required"),
    ("acceleration", ("comparison", "sine", "frequency"), DELETE, "comparison.sine.frequency: is required"),
    ("acceleration", ("comparison", "controllers", 0, "kind"), DELETE, "comparison.controllers[0].kind"),
    ("acceleration", ("comparison", "controllers", 0, "boundary_layer"), DELETE,
     "comparison.controllers[0].boundary_layer: is required"),
    # wrong types
    ("appendix", ("requirements", "moving_mass"), True, "requirements.moving_mass"),
    ("appendix", ("controller", "pid", "kp"), [1, 2], "controller.pid.kp"),
    ("appendix", ("design", "name"), datetime.date(1979, 5, 27), "design.name"),
    ("pressure", ("tuner", "objective"), 7, "tuner.objective"),
    ("acceleration", ("comparison", "controllers", 1, "preview"), "yes", "comparison.controllers[1].preview"),
    ("appendix", ("scenarios", "positions"), {"a": 1}, "scenarios.positions"),
    ("appendix", ("specs", 1, "hard"), 1, "specs[1].hard"),
    ("appendix", ("controller", "pid", "kp", "bounds"), "0.01 A/m", "controller.pid.kp.bounds"),
    # extreme and non-finite numbers, bare and with units
    ("appendix", ("requirements", "supply_pressure"), 1e308, "requirements.supply_pressure"),
    ("appendix", ("requirements", "supply_pressure"), -1e308, "requirements.supply_pressure"),
    ("appendix", ("requirements", "moving_mass"), 1e-320, "omega_h at scenarios.positions[0] = inf rad/s"),
    ("appendix", ("requirements", "bulk_modulus"), math.nan, "requirements.bulk_modulus"),
    ("appendix", ("requirements", "stroke"), math.inf, "requirements.stroke"),
    ("appendix", ("requirements", "supply_pressure"), "10^400 Pa", "requirements.supply_pressure"),
    ("appendix", ("requirements", "supply_pressure"), "9**9**9 Pa", "requirements.supply_pressure"),
    ("appendix", ("published", 8, "unit"), "9**9**9 Pa", "published[8].unit: '9**9**9 Pa': an exponent"),
    # the LTI plant: coefficients that overflow, servo-only specs, time-domain specs on the exact linear step
    ("lti", ("plant", "denominator", 0), -1e-320, "plant.denominator: lti_plant.plant"),
    ("lti", ("plant", "denominator", 1), 1e308, "plant.denominator: gives poles or zeros beyond"),
    ("lti", ("specs", 1), {"kind": "cavitation", "limit": "1 bar"}, "specs[1].kind: cavitation reads the chamber"),
    ("lti", ("specs", 1), {"kind": "overshoot", "limit": 0.3}, RUNS),
    ("lti", ("monte_carlo",), {"draws": 3, "mass": ["1 kg", "2 kg"]}, "monte_carlo: [monte_carlo] varies"),
    ("appendix", ("published", 8, "unit"), "blorps/s", "published[8].unit: cannot read"),
    ("appendix", ("requirements", "supply_pressure"), "1e999 bar", "requirements.supply_pressure"),
    ("appendix", ("requirements", "max_load_force"), 10**400, "requirements.max_load_force"),
    ("pressure", ("controller", "feedbacks", 0, "gain", "value"), "1e308 A/Pa", "controller.feedbacks[0]"),
    ("appendix", ("specs", 0, "limit"), "inf dB", "specs[0].limit"),
    ("appendix", ("scenarios", "duration"), "-0 s", "scenarios.duration"),
    ("acceleration", ("comparison", "sine", "amplitude"), 1e308, "comparison.sine.amplitude"),
    # physically absurd but well-formed numbers
    ("appendix", ("requirements", "bulk_modulus"), "1e-3 MPa", "requirements.bulk_modulus"),
    ("appendix", ("requirements", "moving_mass"), "9e-9 kg", "omega_h at scenarios.positions[0]"),
    ("acceleration", ("requirements", "valve_dynamics", "bandwidth"), "2e12 rad/s",
     "requirements.valve_dynamics.bandwidth"),
    ("pressure", ("requirements", "max_velocity"), "7.5e-31 m/s", "requirements.max_velocity: the rated flow"),
    # bad units
    ("appendix", ("requirements", "supply_pressure"), "21 MPa^99", "requirements.supply_pressure"),
    ("appendix", ("requirements", "supply_pressure"), "21 MPa**2**2", "requirements.supply_pressure"),
    ("appendix", ("requirements", "supply_pressure"), "21 ((((((MPa))))))", "requirements.supply_pressure"),
    ("appendix", ("requirements", "supply_pressure"), "21 MPa; rm -rf /", "requirements.supply_pressure"),
    ("appendix", ("requirements", "supply_pressure"), "21 degC", "requirements.supply_pressure"),
    ("appendix", ("requirements", "bandwidth"), "12 kg", "requirements.bandwidth"),
    ("appendix", ("scenarios", "positions", 0), "0.5 m^(1/0)", "scenarios.positions[0]"),
    # deep nesting
    ("appendix", ("controller", "pid", "kp"), deep(11), "nests"),
    ("appendix", ("controller", "pid", "kp"), deep(5000), "nest too deeply"),
    ("appendix", ("tuner", "extra"), deep(50, table=True), "nests"),
    ("appendix", ("scenarios", "positions"), deep(6), "scenarios.positions"),
    # huge arrays
    ("appendix", ("scenarios", "positions"), ["0.5 m"] * (limits.MAX_POSITIONS + 1), "scenarios.positions"),
    ("appendix", ("controller", "output_limits"), repeated(0.05, 100_000), "controller.output_limits"),
    ("appendix", ("scenarios", "positions"), repeated("0.5 m", 400_000), "larger than"),
    ("acceleration", ("comparison", "model_errors"), [[1.3, 0.7]] * (limits.MAX_MODEL_ERRORS + 1),
     "comparison.model_errors"),
    # huge strings
    ("appendix", ("design", "name"), "x" * (limits.MAX_NAME + 1), "design.name"),
    ("appendix", ("design", "description"), "x" * (limits.MAX_TEXT + 1), "design.description"),
    ("appendix", ("requirements", "supply_pressure"), "9" * 1000 + " Pa", "requirements.supply_pressure"),
    ("appendix", ("published", 0, "note"), long_string("x", 200_000), "published[0].note"),
    # counts beyond their limits
    ("appendix", ("tuner", "multistart"), limits.MAX_MULTISTART + 1, "tuner.multistart"),
    ("appendix", ("tuner", "multistart"), 1.5, "tuner.multistart"),
    ("appendix", ("tuner", "max_retries"), limits.MAX_RETRIES + 1, "tuner.max_retries"),
    ("appendix", ("tuner", "max_retries"), -1, "tuner.max_retries"),
    ("appendix", ("tuner", "seed"), 2**63 - 1, "tuner.seed"),
    ("appendix", ("monte_carlo",), {**MONTE_CARLO, "draws": limits.MonteCarloSettings.MAX_DRAWS + 1},
     "monte_carlo.draws"),
    ("appendix", ("monte_carlo",), {**MONTE_CARLO, "training_draws": limits.MonteCarloSettings.MAX_TRAINING_DRAWS + 1},
     "monte_carlo.training_draws"),
    ("acceleration", ("comparison", "controllers", 1, "horizon"), limits.MAX_HORIZON + 1,
     "comparison.controllers[1].horizon"),
    ("acceleration", ("comparison", "controllers", 2, "substeps"), limits.MAX_SUBSTEPS + 1,
     "comparison.controllers[2].substeps"),
    ("acceleration", ("comparison", "sine", "duration"), f"{limits.MAX_DURATION * 2:g} s", "comparison.sine.duration"),
    # counts each inside its limit whose product is a run of minutes (the work budgets)
    ("appendix", ("tuner", "multistart"), 30, "tuner.multistart = 30, tuner.max_retries = 4 over 1 position(s)"),
    ("appendix", ("monte_carlo",), {**MONTE_CARLO, "draws": 100, "robust": True}, "monte_carlo.draws = 100"),
    ("acceleration", ("comparison", "controllers", 2), {**CONTENDERS[2], "horizon": limits.MAX_HORIZON,
                                                         "substeps": limits.MAX_SUBSTEPS},
     "comparison.controllers[2]: 80 MPC steps"),
    ("acceleration", ("comparison", "controllers", 1), {**CONTENDERS[1], "horizon": limits.MAX_HORIZON,
                                                         "sample_time": "0.2 ms"}, "comparison.controllers[1]: 2000"),
    ("appendix", ("scenarios", "duration"), f"{limits.MAX_DURATION * 2:g} s", "scenarios.duration"),
    # designs that must run to a verdict with finite numbers
    ("appendix", ("scenarios",), DELETE, RUNS),
    ("appendix", ("controller", "pid", "ki"), "0.5 A/(m*s)", RUNS),
    ("appendix", ("controller", "sample_time"), "1 ms", RUNS),
    ("appendix", ("monte_carlo",), MONTE_CARLO, RUNS),
    ("appendix", ("requirements", "moving_mass"), "90000 kg", RUNS),
    ("appendix", ("scenarios", "positions"), ["0.03 m", "0.97 m"], RUNS),
    ("pressure", ("controller", "feedbacks", 0, "high_pass_time"), DELETE, RUNS),
]


def _run(tmp_path, capsys, mutant: Mutant) -> tuple[int, str]:
    design, output = tmp_path / "design.toml", tmp_path / "out"
    design.write_text(mutant.text, encoding="utf-8")
    code = main([mutant.command, str(design), "-o", str(output), "--quiet"])
    stderr = capsys.readouterr().err
    assert problems(mutant, design, output, code, stderr) == []
    return code, stderr


@pytest.mark.parametrize("base, path, value, expected", CASES,
                         ids=[f"{i:02d}-{c[0]}-{'.'.join(map(str, c[1]))}" for i, c in enumerate(CASES)])
def test_mutant_is_refused_or_runs(tmp_path, capsys, base, path, value, expected):
    code, stderr = _run(tmp_path, capsys, targeted(base, path, value))
    if expected is RUNS:
        assert code in (0, 1), stderr
        results = json.loads((tmp_path / "out" / "results.json").read_text(encoding="utf-8"))
        assert results["specs"] and nonfinite_claims(results) == []
    else:
        assert code == 2
        assert expected in stderr, stderr


def test_a_tune_of_a_mutant_keeps_the_invariants(tmp_path, capsys):
    """``tune`` with extra starts on a heavier load: a verdict with finite tuned gains."""
    mutant = targeted("appendix", ("tuner", "multistart"), 2, command="tune")
    mutant = Mutant(mutant.base, mutant.label, mutant.keys, mutant.text.replace('"900 kg"', '"1800 kg"'), "tune")
    code, _ = _run(tmp_path, capsys, mutant)
    results = json.loads((tmp_path / "out" / "results.json").read_text(encoding="utf-8"))
    assert code in (0, 1) and results["tuning"] is not None
    assert all(math.isfinite(p["value"]) for p in results["controller"]["parameters"])


def test_a_solver_that_gives_up_mid_run_names_the_file_and_the_section(tmp_path, capsys, monkeypatch):
    """A SolverError from the comparison (CVODES on a near-discontinuous sliding-mode law) is bad input, exit 2."""
    from workbench import run
    from workbench.errors import SolverError

    def gives_up(design, tune, progress, advice=True):
        progress("comparing 3 controller(s) with the design on the nonlinear plant")
        raise SolverError("the nonlinear simulation from x = 0.5 m over 0.1 s: CVODES CV_TOO_MUCH_WORK")

    monkeypatch.setattr(run, "run_design", gives_up)
    code, stderr = _run(tmp_path, capsys, targeted("acceleration", ("design", "title"), "x"))
    assert code == 2 and "design.toml: comparison (while comparing 3 controller(s)" in stderr
    assert stderr.rstrip().endswith("CVODES CV_TOO_MUCH_WORK")


@pytest.mark.parametrize("cut", [0.1, 0.5, 0.9])
def test_damaged_toml_is_a_syntax_error(tmp_path, capsys, cut):
    text = dump(bases()["appendix"])
    code, stderr = _run(tmp_path, capsys, Mutant("appendix", f"cut at {cut}", ("",), text[:int(len(text) * cut)]
                                                 + "\x00"))
    assert code == 2 and "TOML syntax error" in stderr


def test_random_mutants_are_reproducible_and_cover_every_class():
    """The campaign's mutants depend on (seed, index) alone and draw every mutation class."""
    first = [random_mutant(7, k) for k in range(300)]
    assert [m.text for m in first[:20]] == [random_mutant(7, k).text for k in range(20)]
    assert random_mutant(7, 0).text != random_mutant(8, 0).text
    labels = " ".join(m.label for m in first)
    assert all(f"{kind}:" in labels for kind in Mutator.CLASSES)
    assert {m.base for m in first} == {"appendix", "pressure", "acceleration", "lti"}
    assert {m.command for m in first} == {"analyse", "tune"}


def test_nonfinite_claims_finds_a_nan_outside_the_loop():
    """The campaign's check reaches past the loop measures: a NaN plant parameter or comparison outcome is found."""
    results = {"plant": {"parameters": {"valve": {"rated_flow": "nan"}}, "characteristics": {}},
               "controller": {"parameters": [{"name": "pid.kp", "value": 0.2, "lower": None, "upper": None}]},
               "loop": {"gain_margin_db": "inf", "gain_margin_frequency_rad_s": "nan"}, "specs": [],
               "comparison": {"outcomes": [{"rms_error_m": "inf"}]}}
    assert nonfinite_claims(results) == ["plant.parameters.valve.rated_flow = nan",
                                         "comparison.outcomes[0].rms_error_m = inf"]
