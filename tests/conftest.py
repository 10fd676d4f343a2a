"""Shared plants of the textbook examples (parameters from ../shared/reference/)."""

import math

import pytest

from workbench.plants import FourWayValve, Fluid, MassLoad, SymmetricCylinder, ValveControlledServo


def rydberg_section_7_1_servo(**valve_options) -> ValveControlledServo:
    """§7.1 base servo (rydberg_ch6-7.md §3.1 E1): Ap 2.5e-3, Mt 1500, Vt 1e-3, Kce 1e-11, Kqi 0.02, Kf 25.

    ps is not given in the book and does not enter the linear model; 21 MPa is used and the
    rated flow is chosen so that Kqi0 = 0.02 m³/(A·s) (iN = 50 mA, 70 bar rating).
    """
    supply, rated_current, rated_drop = 21e6, 0.05, 70e5
    rated_flow = 0.02 * rated_current / math.sqrt(supply / rated_drop)
    return ValveControlledServo(
        valve=FourWayValve(rated_flow=rated_flow, rated_current=rated_current, centre_leakage=1.0e-11,
                           **valve_options),
        actuator=SymmetricCylinder(piston_area=2.5e-3, stroke=0.4),  # Vt = Ap·stroke = 1e-3 m³
        load=MassLoad(mass=1500.0), fluid=Fluid(bulk_modulus=1.0e9),
        supply_pressure=supply, transducer_gain=25.0)


@pytest.fixture
def appendix1_servo() -> ValveControlledServo:
    """Appendix-1 servo as the book sizes it (Kc0 = 1.2e-11, static valve)."""
    return ValveControlledServo(
        valve=FourWayValve(rated_flow=0.0015, rated_current=0.05, centre_leakage=1.2e-11),
        actuator=SymmetricCylinder(piston_area=0.002, stroke=1.0),
        load=MassLoad(mass=900.0), fluid=Fluid(bulk_modulus=1.0e9),
        supply_pressure=21e6, transducer_gain=10.0)


@pytest.fixture
def section_7_1_servo() -> ValveControlledServo:
    """§7.1 base servo with an ideal (static) valve."""
    return rydberg_section_7_1_servo()


@pytest.fixture(scope="session")
def section_7_1_builder():
    """The §7.1 servo builder, for module-scoped fixtures that vary the valve."""
    return rydberg_section_7_1_servo
