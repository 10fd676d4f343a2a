"""Bad input: every physically impossible parameter or operating point raises a ParameterError
that names the parameter, the offending value and the valid range."""

import math

import pytest

from workbench.errors import OperatingPointError, ParameterError
from workbench.plants import (
    AsymmetricCylinder,
    Fluid,
    FourWayValve,
    MassLoad,
    SymmetricCylinder,
    ThreeWayValve,
    ValveControlledServo,
)

SUPPLY = 21e6        # Pa, Rydberg Appendix 1
PISTON_AREA = 0.002  # m^2


def symmetric(**changes):
    return SymmetricCylinder(**{"piston_area": PISTON_AREA, "stroke": 1.0, **changes})


def asymmetric(**changes):
    return AsymmetricCylinder(**{"piston_area": PISTON_AREA, "area_ratio": 0.5, "stroke": 1.0, **changes})


def valve(**changes):
    return FourWayValve(**{"rated_flow": 0.0015, "rated_current": 0.05, "centre_leakage": 1.2e-11, **changes})


def load(**changes):
    return MassLoad(**{"mass": 900.0, **changes})


def fluid(**changes):
    return Fluid(**{"bulk_modulus": 1e9, **changes})


def servo(**changes):
    return ValveControlledServo(**{"valve": valve(), "actuator": symmetric(), "load": load(), "fluid": fluid(),
                                   "supply_pressure": SUPPLY, "transducer_gain": 10.0, **changes})


@pytest.mark.parametrize("build, name, value, valid", [
    (symmetric, "piston_area", 0.0, "> 0"),
    (symmetric, "piston_area", -PISTON_AREA, "> 0"),
    (asymmetric, "piston_area", 0.0, "> 0"),
    (asymmetric, "piston_area", -PISTON_AREA, "> 0"),
    (symmetric, "stroke", 0.0, "> 0"),
    (asymmetric, "stroke", -1.0, "> 0"),
    (symmetric, "line_volume", -1e-4, ">= 0"),
    (asymmetric, "line_volume_a", -1e-4, ">= 0"),
    (asymmetric, "line_volume_b", -1e-4, ">= 0"),
    (load, "mass", 0.0, "> 0"),
    (load, "mass", -900.0, "> 0"),
    (fluid, "bulk_modulus", 0.0, "> 0"),
    (fluid, "bulk_modulus", -1e9, "> 0"),
    (servo, "supply_pressure", 0.0, "> 0"),
    (servo, "supply_pressure", -SUPPLY, "> 0"),
    (valve, "rated_flow", 0.0, "> 0"),
    (valve, "rated_flow", -0.0015, "> 0"),
    (valve, "rated_current", 0.0, "> 0"),
    (valve, "rated_current", -0.05, "> 0"),
    (valve, "centre_leakage", -1.2e-11, ">= 0"),
    (asymmetric, "area_ratio", 0.0, "in (0, 1]"),
    (asymmetric, "area_ratio", -0.5, "in (0, 1]"),
    (asymmetric, "area_ratio", 1.5, "in (0, 1]"),
])
def test_out_of_range_parameter(build, name, value, valid):
    with pytest.raises(ParameterError, match=name) as caught:
        build(**{name: value})
    assert caught.value.name == name
    assert repr(value) in str(caught.value)
    assert valid in str(caught.value)


@pytest.mark.parametrize("build, name", [
    (symmetric, "piston_area"),
    (symmetric, "stroke"),
    (asymmetric, "area_ratio"),
    (load, "mass"),
    (fluid, "bulk_modulus"),
    (servo, "supply_pressure"),
    (valve, "rated_flow"),
    (valve, "rated_current"),
    (valve, "centre_leakage"),
])
@pytest.mark.parametrize("value", [math.nan, math.inf])
def test_non_finite_parameter(build, name, value):
    with pytest.raises(ParameterError, match=name) as caught:
        build(**{name: value})
    assert repr(value) in str(caught.value)
    assert "finite" in str(caught.value)


# -- operating points (appendix1_servo from tests/conftest.py: no line volumes) -----------------------

@pytest.mark.parametrize("position", [-0.1, 1.5, math.nan])
def test_position_outside_stroke(appendix1_servo, position):
    with pytest.raises(OperatingPointError, match="position") as caught:
        appendix1_servo.operating_point(position=position)
    assert repr(position) in str(caught.value)
    assert "[0, 1]" in str(caught.value)


@pytest.mark.parametrize("position, chamber", [(0.0, "chamber A"), (1.0, "chamber B")])
def test_end_of_stroke_without_line_volume_empties_a_chamber(appendix1_servo, position, chamber):
    with pytest.raises(OperatingPointError, match=chamber):
        appendix1_servo.operating_point(position=position)


def test_end_of_stroke_with_line_volume_is_valid():
    symmetric(line_volume=1e-4).check_position(0.0)


@pytest.mark.parametrize("load_force", [PISTON_AREA * SUPPLY, 1.2 * PISTON_AREA * SUPPLY, -PISTON_AREA * SUPPLY])
def test_load_force_reaching_supply_pressure(appendix1_servo, load_force):
    # |F| ≥ Ap·ps = 42 kN would need |pL| ≥ ps
    with pytest.raises(OperatingPointError, match="load_force") as caught:
        appendix1_servo.operating_point(position=0.5, load_force=load_force)
    assert repr(load_force) in str(caught.value)


def test_load_force_below_supply_limit_is_held(appendix1_servo):
    force = 0.5 * PISTON_AREA * SUPPLY
    point = appendix1_servo.operating_point(position=0.5, load_force=force)
    outputs = appendix1_servo.outputs(point.state, point.input)
    load_pressure = outputs[appendix1_servo.output_names.index("load_pressure")]
    assert load_pressure == pytest.approx(force / PISTON_AREA, rel=1e-9)


@pytest.mark.parametrize("pressure", [1.01 * SUPPLY, -1.01 * SUPPLY])
def test_four_way_coefficients_at_load_pressure_beyond_supply(pressure):
    with pytest.raises(OperatingPointError, match="load_pressure") as caught:
        valve().coefficients(0.05, pressure=pressure, supply_pressure=SUPPLY)
    assert repr(pressure) in str(caught.value)


@pytest.mark.parametrize("pressure", [1.01 * SUPPLY, -0.01 * SUPPLY])
def test_three_way_coefficients_at_control_pressure_outside_supply_range(pressure):
    three_way = ThreeWayValve(rated_flow=0.0015, rated_current=0.05)
    with pytest.raises(OperatingPointError, match="control_pressure") as caught:
        three_way.coefficients(0.05, pressure=pressure, supply_pressure=SUPPLY)
    assert repr(pressure) in str(caught.value)
