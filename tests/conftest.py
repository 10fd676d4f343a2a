"""Shared plants of the textbook examples (parameters from ../shared/reference/)."""

from pathlib import Path

import pytest

from workbench.plants import Fluid, FourWayValve, MassLoad, SymmetricCylinder, ValveControlledServo
from workbench.reproduction import load_example

#: §7.1 base servo (rydberg_ch6-7.md §3.1 E1): Ap 2.5e-3, Mt 1500, Vt 1e-3, Kce 1e-11, Kqi 0.02, Kf 25 — built by
#: the example script, so tests and the reproduction share one definition; keyword arguments go to the valve
rydberg_section_7_1_servo = load_example(Path(__file__).parents[1] / "designs" / "examples" / "rydberg_7_1.py").servo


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
