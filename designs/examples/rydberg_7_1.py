"""Rydberg §7.1 and §7.4: the base position servo and velocity feedback (rydberg_ch6-7.md §3.1 E1–E5).

The servo is built from the book's parameters (Ap = 2.5e-3 m², Mt = 1500 kg, Vt = 1e-3 m³,
Kce = 1e-11 m⁵/(N·s), Kqi = 0.02 m³/(A·s), Ksa = 0.1 A/V, Kf = 25 V/m, static valve) and every
number below is measured on the exact linearization of the nonlinear model.
"""

from __future__ import annotations

import math

from workbench.analysis import analyse_loop, analyse_position_loop, gain_margin
from workbench.controllers import PID, ServoController, VelocityFeedback
from workbench.plants import Fluid, FourWayValve, MassLoad, SymmetricCylinder, ValveControlledServo
from workbench.reproduction import Comparison

AREA, FLOW_GAIN, AMPLIFIER, TRANSDUCER = 2.5e-3, 0.02, 0.1, 25.0
SUPPLY, RATED_CURRENT, RATED_DROP = 21e6, 0.05, 70e5  # not given in §7.1; they do not enter the linear model


def servo(**valve_options) -> ValveControlledServo:
    """The §7.1 servo; ``valve_options`` (e.g. ``dynamics``) go to its FourWayValve."""
    rated_flow = FLOW_GAIN * RATED_CURRENT / math.sqrt(SUPPLY / RATED_DROP)  # so that Kqi0 = 0.02 m³/(A·s)
    return ValveControlledServo(
        valve=FourWayValve(rated_flow=rated_flow, rated_current=RATED_CURRENT, centre_leakage=1.0e-11,
                           **valve_options),
        actuator=SymmetricCylinder(piston_area=AREA, stroke=0.4), load=MassLoad(mass=1500.0),
        fluid=Fluid(bulk_modulus=1.0e9), supply_pressure=SUPPLY, transducer_gain=TRANSDUCER)


def velocity_feedback(kvfv: float) -> ServoController:
    """§7.4: Ksav = Ksa·Kvfv keeps Kv; the velocity gain gives Kvfv = 1 + Kfv·Ksav·Kqi/Ap."""
    return ServoController(pid=PID(kp=AMPLIFIER * kvfv * TRANSDUCER),
                           feedbacks=(VelocityFeedback(gain=(kvfv - 1) * AREA / FLOW_GAIN),))


def comparisons() -> list[Comparison]:
    plant = servo()
    point = plant.operating_point(position=0.2)
    characteristics = plant.characteristics(point)
    base = analyse_position_loop(plant, AMPLIFIER, point)
    rows = [
        Comparison("E1: ωh", 129.0, characteristics.omega_h, "rad/s", tolerance=0.004, note="the book rounds 129.10"),
        Comparison("E1: δh", 0.155, characteristics.delta_h, tolerance=0.004, note="the book rounds 0.1549"),
        Comparison("E2: Kv = Ksa·Kqi·Kf/Ap", 20.0, base.K_v, "1/s"),
        Comparison("E2: amplitude margin at Kv = δh·ωh", 6.0, base.gain_margin.value_db, "dB",
                   note="exactly 6.02 dB: Kv = δh·ωh is the book's rounding of 2·10^(−6/20)·δh·ωh"),
    ]
    for label, kvfv, note in (("§7.4 text (Kvfv = 10)", 10.0, ""),
                              ("cover slide (Kvfv = 9.0)", 9.0, "the slide's Kvfv = 9.0 conflicts with the text's "
                                                               "10; both computed")):
        analysis = analyse_loop(plant, velocity_feedback(kvfv), point)
        rows += [
            Comparison(f"{label}: Kvv equals Kv", 20.0, analysis.K_v, "1/s", note=note),
            Comparison(f"{label}: same amplitude margin", 6.0, gain_margin(analysis.loop.broken_at("position_feedback")).value_db,
                       "dB", note="6.02 dB exactly, as without velocity feedback"),
            Comparison(f"{label}: stiffness increases by Kvfv", kvfv, analysis.static_stiffness / base.static_stiffness,
                       note=note),
        ]
    return rows


if __name__ == "__main__":
    for comparison in comparisons():
        row = comparison.row()
        print(f"{row['quantity']:58s} {row['published']:9.4g} {row['computed']:9.4g} {'ok' if row['ok'] else 'NO'}")
