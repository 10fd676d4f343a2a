"""Design files: the shipped designs load; malformed ones give one clear DesignFileError naming the key path."""

import copy
import tomllib
from pathlib import Path

import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from workbench.design import load_design, parse_design
from workbench.errors import DesignFileError

DESIGNS = Path(__file__).parents[2] / "designs"
APPENDIX = DESIGNS / "rydberg_appendix1.toml"


def appendix_data() -> dict:
    return tomllib.loads(APPENDIX.read_text(encoding="utf-8"))


@pytest.mark.parametrize("path", sorted(DESIGNS.glob("*.toml")), ids=lambda p: p.name)
def test_shipped_designs_load(path):
    design = load_design(path)
    assert design.name == path.stem
    assert design.specs and design.positions


def test_unit_strings_become_si():
    design = load_design(APPENDIX)
    assert design.servo.valve.rated_flow == pytest.approx(0.0015)          # "90 L/min" through sizing
    assert design.servo.supply_pressure == 21e6                             # "21 MPa"
    assert design.controller.pid.bounds["kp"] == (0.01, 10.0)
    assert design.specs[0].limit == 6.0 and design.specs[2].limit == 5e6


def test_a_plant_section_describes_the_servo_directly():
    data = appendix_data()
    del data["requirements"]
    data["plant"] = {
        "supply_pressure": "210 bar", "transducer_gain": "10 V/m",
        "valve": {"kind": "four_way", "rated_flow": "90 L/min", "rated_current": "50 mA",
                  "centre_leakage": "1.2e-11 m^5/(N*s)", "dynamics": {"kind": "first_order", "bandwidth": "50 Hz"}},
        "actuator": {"kind": "symmetric_cylinder", "piston_area": "20 cm^2", "stroke": "1 m"},
        "load": {"mass": "900 kg"}, "fluid": {"bulk_modulus": "1000 MPa"},
    }
    data["published"] = [row for row in data["published"] if "." in row["quantity"]]
    design = parse_design(data, "inline.toml")
    assert design.servo.actuator.piston_area == pytest.approx(0.002)
    assert design.servo.valve.dynamics.bandwidth == pytest.approx(314.159, rel=1e-5)  # 50 Hz → rad/s


def mutate(path, value):
    """A copy of the Appendix-1 data with the key path set to ``value`` (``DELETE`` removes it)."""
    data = appendix_data()
    target = data
    for key in path[:-1]:
        target = target[key]
    if value is DELETE:
        del target[path[-1]]
    else:
        target[path[-1]] = value
    return data


DELETE = object()

MALFORMED = [
    (("design", "name"), DELETE, "design.name: is required"),
    (("design", "name"), 42, "design.name: must be a string"),
    (("design", "name"), "bad name!", "design.name"),
    (("design", "colour"), "red", "unknown key 'design.colour'"),
    (("requirements", "supply_pressure"), "210 kg", "requirements.supply_pressure"),
    (("requirements", "supply_pressure"), "210 blorp", "requirements.supply_pressure"),
    (("requirements", "supply_pressure"), "-5 bar", "supply_pressure"),
    (("requirements", "supply_pressure"), True, "requirements.supply_pressure"),
    (("requirements", "supply_pressure"), [1, 2], "requirements.supply_pressure"),
    (("requirements", "moving_mass"), DELETE, "requirements.moving_mass: is required"),
    (("requirements", "moving_mass"), "0 kg", "moving_mass"),
    (("requirements", "stroke"), "1 s", "requirements.stroke"),
    (("requirements", "rated_valve_drop"), "300 bar", "rated_valve_drop"),
    (("requirements", "max_speed"), "1 m/s", "unknown key 'requirements.max_speed'"),
    (("requirements", "valve_dynamics"), {"kind": "third_order"}, "requirements.valve_dynamics.kind"),
    (("requirements", "valve_dynamics"), {"kind": "first_order"}, "requirements.valve_dynamics.bandwidth"),
    (("requirements", "valve_dynamics"), {"kind": "first_order", "bandwidth": "-3 rad/s"}, "bandwidth"),
    (("controller", "pid"), DELETE, "controller.pid: is required"),
    (("controller", "pid", "kp"), {"value": "0.2 A/m", "bounds": ["10 A/m", "1 A/m"]}, "bounds"),
    (("controller", "pid", "kp"), {"value": "0.2 A/m", "bounds": ["1 A/m"]}, "controller.pid.kp.bounds"),
    (("controller", "pid", "kp"), {"value": "0.2 V", "bounds": ["0.1 A/m", "1 A/m"]}, "controller.pid.kp.value"),
    (("controller", "pid", "kp"), {"valu": "0.2 A/m"}, "controller.pid.kp"),
    (("controller", "pid", "kz"), 1.0, "unknown key 'controller.pid.kz'"),
    (("controller", "pid", "kd"), "0.01 A*s/m", "derivative_filter_time"),
    (("controller", "output_limits"), ["50 mA", "-50 mA"], "output_limits"),
    (("controller", "anti_windup"), "magic", "controller.anti_windup"),
    (("controller", "feedbacks"), [{"kind": "jerk", "gain": 1.0}], "controller.feedbacks[0].kind"),
    (("controller", "feedbacks"), {"kind": "pressure"}, "controller.feedbacks: must be an array of tables"),
    (("specs",), [{"kind": "gain_margin"}], "specs[0].limit: is required"),
    (("specs",), [{"kind": "gain_margin", "limit": "-6 dB"}], "limit"),
    (("specs",), [{"kind": "happiness", "limit": 1}], "specs[0].kind"),
    (("specs",), [{"kind": "phase_margin", "limit": "45 deg", "hard": "yes"}], "specs[0].hard"),
    (("specs",), [{"kind": "bandwidth_min", "limit": "12 m"}], "specs[0].limit"),
    (("scenarios", "positions"), ["2 m"], "scenarios.positions[0]"),
    (("scenarios", "positions"), ["0 m"], "scenarios.positions[0] = 0 m is 0 m from an end stop"),
    (("scenarios", "positions"), [], "scenarios.positions"),
    (("scenarios", "load_force"), "50 kN", "load_force"),
    (("tuner", "objective"), "happiness", "tuner.objective"),
    (("tuner", "multistart"), -1, "tuner.multistart"),
    (("published",), [{"quantity": "A_p", "value": "2 kg", "unit": "m^2"}], "published[0].value"),
]


@pytest.mark.parametrize("path, value, message", MALFORMED, ids=lambda v: str(v)[:40])
def test_malformed_design_names_the_problem(path, value, message):
    with pytest.raises(DesignFileError, match=None) as caught:
        design = parse_design(mutate(path, value), "bad.toml")
        design.problem()  # operating points are checked when the scenarios are built
    text = str(caught.value)
    assert text.startswith("bad.toml: ") and "\n" not in text
    assert message in text


@pytest.mark.parametrize("content, message", [
    (b"", "empty design file"),
    (b"\x00\xff\xfe binary junk", "not a UTF-8 text file"),
    (b"[design\nname = 1", "TOML syntax error"),
    (b"name = 'x'", "design: is required"),
    (b"[design]\nname = 'x'\n", "exactly one of [requirements]"),
    (b"[design]\nname = 'x'\n[plant]\nsupply_pressure = '1 bar'\n", "plant.valve: is required"),
])
def test_broken_files_give_a_clear_error(tmp_path, content, message):
    path = tmp_path / "broken.toml"
    path.write_bytes(content)
    with pytest.raises(DesignFileError, match=message.replace("[", r"\[")):
        load_design(path)


def test_missing_path_and_directory(tmp_path):
    with pytest.raises(DesignFileError, match="no such design file"):
        load_design(tmp_path / "nothing.toml")
    with pytest.raises(DesignFileError, match="is a directory"):
        load_design(tmp_path)


VALUES = st.one_of(st.none(), st.booleans(), st.integers(-10, 10), st.floats(allow_nan=True, allow_infinity=True),
                   st.text(max_size=12), st.sampled_from(["210 bar", "5 kg", "1 m", "-1 m", "12 rad/s", "((", "0"]),
                   st.lists(st.sampled_from(["1 A/m", 3, "x"]), max_size=3), st.just({}), st.just({"kind": "x"}))
PATHS = [path for path, _, _ in MALFORMED] + [("requirements", "bulk_modulus"), ("controller", "pid", "ki"),
                                               ("scenarios", "step"), ("design",), ("controller",), ("specs",)]


@settings(max_examples=60, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(changes=st.lists(st.tuples(st.sampled_from(PATHS), VALUES), min_size=1, max_size=3))
def test_fuzzed_designs_fail_only_with_design_errors(changes):
    data = appendix_data()
    for path, value in changes:
        target = data
        try:
            for key in path[:-1]:
                target = target[key]
            target[path[-1]] = copy.deepcopy(value)
        except (KeyError, TypeError):
            continue
    try:
        parse_design(data, "fuzz.toml").problem()
    except DesignFileError as error:
        assert str(error).startswith("fuzz.toml") and "\n" not in str(error)


def test_monte_carlo_section_runs_and_reaches_the_results():
    from workbench.run import run_design
    data = appendix_data()
    data["monte_carlo"] = {"draws": 3, "seed": 2, "bulk_modulus": ["0.8 GPa", "1.2 GPa"], "mass": ["800 kg", "1000 kg"],
                           "centre_leakage": ["1e-11 m^5/(N*s)", "1.4e-11 m^5/(N*s)"]}
    design = parse_design(data, "mc.toml")
    assert design.monte_carlo.bulk_modulus == (0.8e9, 1.2e9)
    results = run_design(design, tune=False)
    assert results["monte_carlo"]["draws"] == 3
    assert 0 <= results["monte_carlo"]["passed"] <= 3
