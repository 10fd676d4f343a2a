"""Input messages of design files (issue 15, item 6): "did you mean" for misspelt keys and names, levels in dB and
angles that pint would silently convert, and bare numbers (SI) blamed on the key the user wrote.

Every message is one line naming the file, the key, the value and the valid range or choices."""

import copy
import tomllib
from pathlib import Path

import pytest

from workbench.design import parse_design
from workbench.errors import DesignFileError
from workbench.units import UnitError, to_si

DESIGNS = Path(__file__).parents[2] / "designs"
BASES = {name: tomllib.loads((DESIGNS / file).read_text(encoding="utf-8")) for name, file in (
    ("appendix", "rydberg_appendix1.toml"), ("acceleration", "rydberg_appendix1_acceleration_feedback.toml"))}
DELETE = object()

#: the [plant] of the Appendix-1 servo, for the [plant] cases
PLANT = {"supply_pressure": "210 bar", "transducer_gain": "10 V/m",
         "valve": {"kind": "four_way", "rated_flow": "90 L/min", "rated_current": "50 mA",
                   "centre_leakage": "1.2e-11 m^5/(N*s)", "dynamics": {"kind": "first_order", "bandwidth": "50 Hz"}},
         "actuator": {"kind": "symmetric_cylinder", "piston_area": "20 cm^2", "stroke": "1 m"},
         "load": {"mass": "900 kg"}, "fluid": {"bulk_modulus": "1000 MPa"}}


def design(base: str = "appendix", changes=(), plant: bool = False) -> dict:
    """A copy of a shipped design with ``(path, value)`` changes (``DELETE`` removes; ``plant``: a [plant] section
    instead of the [requirements], and the published values it has no sizing steps for dropped)."""
    data = copy.deepcopy(BASES[base])
    if plant:
        del data["requirements"]
        data["plant"] = copy.deepcopy(PLANT)
        data["published"] = [row for row in data["published"] if "." in row["quantity"]]
    for path, value in changes:
        target = data
        for key in path[:-1]:
            target = target[key]
        if value is DELETE:
            del target[path[-1]]
        else:
            target[path[-1]] = value
    return data


def refusal(data: dict) -> str:
    with pytest.raises(DesignFileError) as caught:
        parse_design(data, "bad.toml").problem()
    message = str(caught.value)
    assert message.startswith("bad.toml: ") and "\n" not in message, message
    return message


def renamed(data: dict, path: tuple, new: str) -> dict:
    """``data`` with the key at ``path`` renamed to ``new`` (its value kept)."""
    target = data
    for key in path[:-1]:
        target = target[key]
    target[new] = target.pop(path[-1])
    return data


# ---------------------------------------------------------------------------------------------- did you mean

MISSPELT_KEYS = [
    # (path of the key, misspelling, expected fragment)
    (("requirements",), "requirments", "unknown key 'requirments'; did you mean 'requirements'?"),
    (("tuner",), "tunr", "unknown key 'tunr'; did you mean 'tuner'?"),
    (("scenarios", "step"), "stp", "unknown key 'scenarios.stp'; did you mean 'scenarios.step'?"),
    (("requirements", "stiffness_load_force"), "stifness_load_force",
     "unknown key 'requirements.stifness_load_force'; did you mean 'requirements.stiffness_load_force'?"),
    (("requirements", "supply_pressure"), "suply_pressure",
     "requirements.supply_pressure: is required; the table has 'suply_pressure': did you mean 'supply_pressure'?"),
    (("controller", "pid"), "pd", "controller.pid: is required; the table has 'pd': did you mean 'pid'?"),
    (("specs", 0, "limit"), "limt", "specs[0].limit: is required; the table has 'limt': did you mean 'limit'?"),
    (("controller", "pid", "kp"), "kpp", "controller.pid.kp: is required; the table has 'kpp': did you mean 'kp'?"),
]


@pytest.mark.parametrize("path, new, expected", MISSPELT_KEYS, ids=[new for _, new, _ in MISSPELT_KEYS])
def test_a_misspelt_key_gets_a_suggestion(path, new, expected):
    message = refusal(renamed(design(), path, new))
    assert expected in message, message
    assert "valid keys here" in message or "is required" in message


MISSPELT_NAMES = [
    # (base, path, misspelt value, expected fragment); the valid choices are listed too
    ("appendix", ("specs", 0, "kind"), "gain_margins", "specs[0].kind: 'gain_margins' is not valid; did you mean "
                                                       "'gain_margin'? (valid: ['bandwidth_max'"),
    ("appendix", ("specs", 0, "kind"), "Phase_Margin", "did you mean 'phase_margin'?"),
    ("appendix", ("tuner", "objective"), "loop_gian", "tuner.objective: 'loop_gian' is not valid; did you mean "
                                                      "'loop_gain'? (valid: ['gains', 'loop_gain', 'tracking_error'])"),
    ("appendix", ("controller", "anti_windup"), "clampng", "controller.anti_windup: 'clampng' is not valid; did you "
                                                           "mean 'clamping'?"),
    ("appendix", ("controller", "discretization"), "tustn", "did you mean 'tustin'?"),
    ("appendix", ("specs", 0, "at"), "valve_inptu", "specs[0].at: 'valve_inptu' is not a loop-breaking point of this "
                                                    "controller; did you mean 'valve_input'? (valid: ['every'"),
    ("appendix", ("specs", 1, "channel"), "refrence", "specs[1].channel: 'refrence' is not valid; did you mean "
                                                      "'reference'?"),
    ("appendix", ("requirements", "valve_dynamics"), {"kind": "first_ordr", "bandwidth": "50 Hz"},
     "requirements.valve_dynamics.kind: 'first_ordr' is not valid; did you mean 'first_order'?"),
    ("acceleration", ("controller", "feedbacks", 0, "kind"), "acceleraton",
     "controller.feedbacks[0].kind: 'acceleraton' is not valid; did you mean 'acceleration'?"),
    ("acceleration", ("comparison", "controllers", 0, "kind"), "backstepping_sliding_mod",
     "comparison.controllers[0].kind: 'backstepping_sliding_mod' is not valid; did you mean "
     "'backstepping_sliding_mode'?"),
    ("acceleration", ("comparison", "controllers", 1, "kind"), "linear_mcp", "did you mean 'linear_mpc'?"),
]


@pytest.mark.parametrize("base, path, value, expected", MISSPELT_NAMES, ids=[str(c[2])[:20] for c in MISSPELT_NAMES])
def test_a_misspelt_name_gets_a_suggestion(base, path, value, expected):
    assert expected in refusal(design(base, [(path, value)]))


@pytest.mark.parametrize("path, value", [(("valve", "kind"), "fourway"), (("actuator", "kind"), "symetric_cylinder")])
def test_a_misspelt_plant_kind_gets_a_suggestion(path, value):
    message = refusal(design(changes=[(("plant", *path), value)], plant=True))
    assert f"plant.{'.'.join(path)}: {value!r} is not valid; did you mean" in message and "(valid: [" in message


def test_a_name_far_from_every_choice_lists_the_choices_only():
    message = refusal(design(changes=[(("specs", 0, "kind"), "happiness")]))
    assert "specs[0].kind: 'happiness' is not one of [" in message and "did you mean" not in message


# ---------------------------------------------------------------------------------------------- dB and angles

def test_a_gain_margin_in_degrees_is_refused_not_read_as_a_ratio():
    """pint reads "6 deg" as the ratio 0.105 rad and takes 10·log10 of it: -9.80 dB. It is refused, naming the key."""
    message = refusal(design(changes=[(("specs", 0, "limit"), "6 deg")]))
    assert "specs[0].limit: '6 deg' is not a level in dB" in message and "(expected dB)" in message
    assert "-9.8" not in message
    message = refusal(design(changes=[(("requirements", "amplitude_margin_db"), "6 deg")]))
    assert "requirements.amplitude_margin_db: '6 deg' is not a level in dB" in message


@pytest.mark.parametrize("limit", ["6 dB", "6", 6, 6.0, "6 decibel"])
def test_a_gain_margin_is_a_number_of_db(limit):
    assert parse_design(design(changes=[(("specs", 0, "limit"), limit)]), "ok.toml").specs[0].limit == 6.0


@pytest.mark.parametrize("limit, fragment", [("45 dB", "'45 dB' is a level in dB, not a value in deg"),
                                             ("50 %", "'50 %' is not an angle")])
def test_a_phase_margin_in_db_or_percent_is_refused(limit, fragment):
    spec = {"kind": "phase_margin", "limit": limit}
    message = refusal(design(changes=[(("specs",), [spec])]))
    assert f"specs[0].limit: {fragment}" in message and "(expected deg)" in message


def test_a_phase_margin_as_a_bare_string_number_is_in_degrees():
    """pint reads "45" as 45 rad (2578 deg) in degrees; a string that is only a number is the bare number."""
    spec = {"kind": "phase_margin", "limit": "45"}
    assert parse_design(design(changes=[(("specs",), [spec])]), "ok.toml").specs[0].limit == 45.0


@pytest.mark.parametrize("value, unit, fragment", [
    ("6 deg", "", "is an angle, not a dimensionless ratio"), ("6 dB", "", "is a level in dB, not a dimensionless"),
    ("6 %", "dB", "is not a level in dB"), ("0.1 rad", "dB", "is not a level in dB"),
    ("50 %", "deg", "is not an angle"), ("45 dB", "deg", "is a level in dB"), ("210", "Pa", "has no unit"),
])
def test_dimensionless_and_angle_traps(value, unit, fragment):
    with pytest.raises(UnitError, match=fragment):
        to_si(value, unit)


@pytest.mark.parametrize("value, unit, expected", [
    ("50 %", "", 0.5), ("0.5", "", 0.5), ("45", "deg", 45.0), ("1 turn", "deg", 360.0), ("-3 dB", "dB", -3.0),
    ("0.5 rad", "deg", 28.64788975654116), ("12 1/s", "rad/s", 12.0),
])
def test_dimensionless_and_angle_values_that_are_read(value, unit, expected):
    assert to_si(value, unit) == pytest.approx(expected)


def test_a_damping_ratio_in_degrees_is_refused():
    dynamics = {"kind": "second_order", "natural_frequency": "100 Hz", "damping": "6 deg"}
    message = refusal(design(changes=[(("plant", "valve", "dynamics"), dynamics)], plant=True))
    assert "plant.valve.dynamics.damping: '6 deg' is an angle, not a dimensionless ratio" in message


# ---------------------------------------------------------------------------------------------- bare numbers

def test_a_bare_supply_pressure_is_blamed_on_itself_with_the_unit_meant():
    """210 (meant as bar) is 210 Pa: the refusal names requirements.supply_pressure, not the valve drop that is
    checked against it first."""
    message = refusal(design(changes=[(("requirements", "supply_pressure"), 210)]))
    assert message.startswith("bad.toml: requirements.supply_pressure = 210 Pa is outside physical sense "
                              "(expected 1e+05 to 1e+08 Pa")
    assert message.endswith('bare numbers are SI: 210 is 210 Pa; did you mean "210 bar"?')
    assert "rated_valve_drop" not in message


@pytest.mark.parametrize("changes, plant, key, meant", [
    ([(("requirements", "supply_pressure"), 21)], False, "requirements.supply_pressure", "21 MPa"),
    ([(("requirements", "bulk_modulus"), 1000)], False, "requirements.bulk_modulus", "1000 MPa"),
    ([(("plant", "supply_pressure"), 210)], True, "plant.supply_pressure", "210 bar"),
    ([(("plant", "valve", "rated_flow"), 90)], True, "plant.valve.rated_flow", "90 L/min"),
    ([(("plant", "fluid", "bulk_modulus"), 1400)], True, "plant.fluid.bulk_modulus", "1400 MPa"),
], ids=["supply-21", "bulk-1000", "plant-supply", "plant-rated-flow", "plant-bulk"])
def test_absurd_bare_numbers_are_blamed_on_their_key(changes, plant, key, meant):
    message = refusal(design(changes=changes, plant=plant))
    assert message.startswith(f"bad.toml: {key} = ") and "is outside physical sense" in message
    assert f'did you mean "{meant}"?' in message


def test_an_absurd_value_with_a_unit_gets_no_bare_number_hint():
    message = refusal(design(changes=[(("requirements", "supply_pressure"), "210 Pa")]))
    assert message.startswith("bad.toml: requirements.supply_pressure = 210 Pa is outside physical sense")
    assert "bare numbers" not in message and "rated_valve_drop" not in message


def test_a_derived_refusal_names_the_bare_numbers_it_may_come_from():
    """A 1000 m stroke (meant as mm) puts the 0.5 m position at an end stop: the message names the bare number."""
    message = refusal(design(changes=[(("requirements", "stroke"), 1000)]))
    assert "scenarios.positions[0] = 0.5 m" in message
    assert message.endswith("bare numbers are SI: requirements.stroke = 1000 is 1000 m")


def test_a_cross_key_refusal_names_the_bare_numbers_it_may_come_from():
    """A bare supply pressure inside the physical range (2e6 Pa = 20 bar) still trips the 70 bar valve drop: the
    drop is blamed, and the bare number is named as a suspect."""
    message = refusal(design(changes=[(("requirements", "supply_pressure"), 2e6)]))
    assert message.startswith("bad.toml: requirements.rated_valve_drop = 7000000.0 is invalid")
    assert message.endswith("bare numbers are SI: requirements.supply_pressure = 2000000.0 is 2000000.0 Pa")


def test_an_unusual_bare_number_warns_with_the_hint():
    parsed = parse_design(design(changes=[(("plant", "supply_pressure"), 5e5)], plant=True), "ok.toml")
    assert any(w.startswith("plant.supply_pressure = 5e+05 Pa is unusual") and "bare numbers are SI" in w
               for w in parsed.warnings), parsed.warnings


def test_american_spellings_are_accepted_beside_the_books(tmp_path):
    """`center_leakage` reads as `centre_leakage`; both at once are refused by name; `workbench analyze` is
    `workbench analyse`."""
    import tomllib
    from pathlib import Path

    from workbench.cli import main
    from workbench.design import parse_design
    path = Path(__file__).parents[2] / "designs" / "rydberg_appendix1_pressure_feedback.toml"
    text = path.read_text(encoding="utf-8")
    british = parse_design(tomllib.loads(text))
    american = parse_design(tomllib.loads(text.replace("centre_leakage", "center_leakage")))
    assert american.servo.valve.centre_leakage == british.servo.valve.centre_leakage == pytest.approx(0.6e-11)
    both = text.replace('centre_leakage = "0.6e-11 m^5/(N*s)"',
                        'centre_leakage = "0.6e-11 m^5/(N*s)"\ncenter_leakage = "0.6e-11 m^5/(N*s)"')
    with pytest.raises(Exception, match="requirements.center_leakage: give center_leakage or centre_leakage"):
        parse_design(tomllib.loads(both))
    assert main(["analyze", str(path), "-o", str(tmp_path / "report"), "--quiet", "--no-advice"]) in (0, 1)
    assert (tmp_path / "report" / "results.json").exists()
