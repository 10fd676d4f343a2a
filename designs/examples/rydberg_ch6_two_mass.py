"""Rydberg §4.5 and §6.2: springs at the connectors and two-mass loads (rydberg_ch4-5.md §1.7, §3.2;
rydberg_ch6-7.md §2.2.4–2.2.7, §3.3).

Every computed number is read off the exact linearization of the nonlinear
:class:`~workbench.plants.compliant_servo.CompliantServo` at mid-stroke: resonances are its pole pairs,
anti-resonances the transmission zeros of piston position (ωa, ωL) and load pressure (ω1, the
pole of the load admittance Gm = QL/PL) per valve current.

* Ch. 6 captions (§3.3) give normalised masses and stiffnesses. Masses and stiffnesses are scaled
  by one factor (``SCALE``: kg and N/m per caption unit), which leaves every ω = √(K/M) unchanged;
  the line volume sets Kh. No damping is stated: the structure is undamped and the hydraulic
  damping is kept below 0.05 by a small centre leakage, so |λ| matches the undamped [D] values to
  O(δ²). The "published" ch. 6 frequencies are the digest's derived [D] values, not printed in the
  book (the captions print only the parameter sets).
* §4.5.1 prints no parameters or numbers: the §7.1 base servo (E1 set) is given K1 = KL = 1e8 N/m
  (ASSUMED, so ωL is "fairly close" to ωh as 4.5.1 requires), and the "published" column is the
  closed form of Fig 4-16 evaluated with these raw parameters.

Run ``workbench reproduce rydberg_ch6_two_mass`` or ``python designs/examples/rydberg_ch6_two_mass.py``.
"""

from __future__ import annotations

import math

import numpy as np

from workbench.analysis import connect, evaluate
from workbench.analysis.closed_loop import siso
from workbench.controllers import PID, ServoController
from workbench.plants import Fluid, FourWayValve, MassLoad, RotaryActuator, SymmetricCylinder
from workbench.plants.compliant_servo import (
    CompliantServo,
    FlexibleCoupling,
    FlexibleMounting,
    SeriesSprings,
    load_feedback,
    oscillatory,
)
from workbench.reproduction import Comparison

SCALE = 1e4                       # kg and N/m per caption unit (rad/s unchanged)
AREA, STROKE, BULK = 2e-3, 0.5, 1e9
VALVE = FourWayValve(rated_flow=0.0015, rated_current=0.05, centre_leakage=5e-13)
SUPPLY = 21e6

#: rydberg_ch6-7.md §3.3: (caption, load kind, M1, M2, structural K, Kh) and the [D] values ωa, ω1, ωh, ω'h
#: (ω'h None where "not applicable": Kh below the structural spring). K is K1 for (6-20), KL for (6-14).
FIGURES = [
    ("F7 Fig 6-14 solid", "mounting", 1, 2, 1000, 40, (18.26, 31.62, 4.47, None)),
    ("F7 Fig 6-14 dashed", "mounting", 1, 2, 1000, 100, (18.26, 31.62, 7.07, None)),
    ("F8 Fig 6-15 solid", "mounting", 1, 2, 100, 400, (5.77, 10.00, 14.14, 24.49)),
    ("F8 Fig 6-15 dashed", "mounting", 1, 2, 100, 1000, (5.77, 10.00, 22.36, 38.73)),
    ("F9 Fig 6-16 solid, reading A", "mounting", 1, 1, 100, 400, (7.07, 10.00, 20.00, 28.28)),
    ("F9 Fig 6-16 dashed, reading A", "mounting", 1, 5, 100, 400, (4.08, 10.00, 8.94, 21.91)),
    ("F9 Fig 6-16 solid, reading B", "mounting", 1, 1, 25, 100, (3.54, 5.00, 10.00, 14.14)),
    ("F9 Fig 6-16 dashed, reading B", "mounting", 1, 5, 25, 100, (2.04, 5.00, 4.47, 10.95)),
    ("F3 Fig 6-9 solid, KL = 1000 ASSUMED", "coupling", 1, 1, 1000, 100, (31.62, 44.72, 7.07, None)),
    ("F3 Fig 6-9 dashed, KL = 1000 ASSUMED", "coupling", 1, 5, 1000, 100, (14.14, 34.64, 4.08, None)),
    ("F4 Fig 6-10 solid, M0 = 1, KL = 100 ASSUMED", "coupling", 1, 1, 100, 1000, (10.00, 14.14, 22.36, 31.62)),
    ("F4 Fig 6-10 dashed, M0 = 1, KL = 100 ASSUMED", "coupling", 1, 5, 100, 1000, (4.47, 10.95, 12.91, 31.62)),
]
DERIVED = "[D] derived in the digest (§3.3), not printed in the book"
NINE_NOTE = "Fig 6-16's \"Kh = 4 KL (= 100)\" is ambiguous (digest §6 item 9): both readings computed"


def caption_servo(kind: str, m1: float, m2: float, stiffness: float, spring: float) -> CompliantServo:
    """A symmetric-cylinder servo with the caption's load, Kh = SCALE·``spring`` at mid-stroke."""
    total_volume = 4 * BULK * AREA**2 / (SCALE * spring)
    cylinder = SymmetricCylinder(piston_area=AREA, stroke=STROKE, line_volume=(total_volume - AREA * STROKE) / 2)
    if kind == "mounting":
        load = FlexibleMounting(body_mass=SCALE * m1, stiffness=SCALE * stiffness, load=MassLoad(mass=SCALE * m2))
    else:
        load = FlexibleCoupling(drive=MassLoad(mass=SCALE * m1), load=MassLoad(mass=SCALE * m2),
                                stiffness=SCALE * stiffness)
    return CompliantServo(valve=VALVE, actuator=cylinder, load=load, fluid=Fluid(bulk_modulus=BULK),
                          supply_pressure=SUPPLY)


def _rounded(quantity: str, published: float, computed: float, note: str, unit: str = "rad/s") -> Comparison:
    """A row against a value rounded to two decimals: tolerance half a unit of the last digit."""
    return Comparison(quantity, published, computed, unit, tolerance=0.005 / abs(published) + 1e-12, note=note)


def figure_rows(label, kind, m1, m2, stiffness, spring, published) -> list[Comparison]:
    servo = caption_servo(kind, m1, m2, stiffness, spring)
    point = servo.operating_point(position=STROKE / 2)
    omega_a, omega_1, omega_h, omega_h_prime = published
    equation = "(6-19)/(6-20)" if kind == "mounting" else "(6-13)/(6-15)"
    note = DERIVED + ("; " + NINE_NOTE if "F9" in label else "")
    modes = servo.modes(point)
    rows = [
        _rounded(f"{label}: ωa {equation}, zero of Xp/i", omega_a, servo.anti_resonances(point)[0].omega, note),
        _rounded(f"{label}: ω1 {equation}, zero of pL/i", omega_1,
                 servo.anti_resonances(point, "load_pressure")[0].omega, note),
        _rounded(f"{label}: ωh {equation}, pole of the rigid-load servo", omega_h,
                 servo.rigid.characteristics(servo.rigid_point(point)).omega_h, note),
    ]
    if omega_h_prime is None:
        rows.append(Comparison(f"{label}: lowest mode ≈ ωh (Kh below the structural spring)", omega_h,
                               modes[0].omega, "rad/s", tolerance=0.06,
                               note=f"{DERIVED}; approximation: the soft hydraulic spring dominates the low mode, "
                                    "the structure lowers it by 1-5 % for Kh = 0.04-0.1·K"))
    else:
        equation = "(6-21)" if kind == "mounting" else "(6-17)"
        rows.append(Comparison(f"{label}: highest mode ≈ ω'h {equation}", omega_h_prime, modes[-1].omega, "rad/s",
                               tolerance=0.10,
                               note=f"{DERIVED}; approximation: {equation} neglects the structural spring against "
                                    "Kh (digest §6 item 12), so the exact mode lies 2-9 % higher for Kh = 4-10·K"))
    return rows


def exact_mode_rows() -> list[Comparison]:
    """F4 solid: the digest's undamped 4th-order characteristic equation gives modes at 9.49 and 33.3 rad/s [D]."""
    servo = caption_servo("coupling", 1, 1, 100, 1000)
    low, high = servo.modes(servo.operating_point(position=STROKE / 2))
    note = f"{DERIVED}; the model's hydraulic damping δ < 0.03 moves |λ| by O(δ²)"
    return [_rounded("F4 Fig 6-10 solid: low mode, pole of the linearization", 9.49, low.omega, note),
            Comparison("F4 Fig 6-10 solid: high mode, pole of the linearization", 33.3, high.omega, "rad/s",
                       tolerance=0.05 / 33.3, note=note + " (printed to one decimal)")]


def structure_gain_rows() -> list[Comparison]:
    """(6-16): |GLX(jω)| → (ω1/ωa)² = 1 + M2/M1 above ω1, for the mass ratios of Figs 6-6, 6-7 and 6-9."""
    rows = []
    for label, m1, m2 in (("F1/F3 solid, M1 = M2", 1, 1), ("F1 dashed, M1 = M2/2", 0.5, 1),
                          ("F2 dashed, M1 = 2·M2", 2, 1), ("F3 dashed, M2 = 5·M1", 1, 5)):
        servo = caption_servo("coupling", m1, m2, 1000, 100)
        point = servo.operating_point(position=STROKE / 2)
        ratio = servo.anti_resonances(point, "load_pressure")[0].omega / servo.anti_resonances(point)[0].omega
        rows.append(Comparison(f"(6-16) {label}: (ω1/ωa)² from the zeros", 1 + m2 / m1, ratio**2,
                               tolerance=1e-6, note="(6-16) [T] with the caption's mass ratio; N15 prints the "
                                                    "examples 2 and 6 as [D]; KL = 1000 ASSUMED (cancels)"))
    return rows


def motor_rows() -> list[Comparison]:
    """§6.2 c: the motor with a flexible shaft is "identical with the cylinder application" (F3 solid set)."""
    displacement, inertia, shaft, spring = 1e-5, 1.0, 1000.0, 100.0  # J1 = J2 kg·m², KL N·m/rad, Kh N·m/rad
    motor = RotaryActuator(displacement=displacement, chamber_volume=2 * BULK * displacement**2 / spring)
    servo = CompliantServo(valve=VALVE, actuator=motor, fluid=Fluid(bulk_modulus=BULK), supply_pressure=SUPPLY,
                           load=FlexibleCoupling(drive=MassLoad(mass=inertia), load=MassLoad(mass=inertia),
                                                 stiffness=shaft))
    point = servo.operating_point(position=0.0)
    note = f"{DERIVED} (F3 solid, KL = 1000 ASSUMED); here J1 = J2 = 1 kg·m², KL = 1000 N·m/rad, Kh = 100 N·m/rad"
    return [
        _rounded("§6.2 c motor: ωa = √(KL/J2) (6-22*), zero of θ1/i", 31.62, servo.anti_resonances(point)[0].omega,
                 note),
        _rounded("§6.2 c motor: ω1 = ωa·√(1 + J2/J1) (6-22*), zero of pL/i", 44.72,
                 servo.anti_resonances(point, "load_pressure")[0].omega, note),
    ]


# §4.5.1 on the §7.1 base servo (rydberg_ch6-7.md §3.1 E1) with ASSUMED K1 = KL = 1e8 N/m
E1_AREA, E1_MASS, E1_VOLUME, E1_BULK, E1_LEAKAGE, E1_FLOW_GAIN = 2.5e-3, 1500.0, 1.0e-3, 1.0e9, 1.0e-11, 0.02
MOUNTING, ROD = 1e8, 1e8


def series_spring_servo() -> CompliantServo:
    rated_flow = E1_FLOW_GAIN * 0.05 / math.sqrt(SUPPLY / 70e5)  # Kqi0 = 0.02 m³/(A·s) at iN = 50 mA
    return CompliantServo(
        valve=FourWayValve(rated_flow=rated_flow, rated_current=0.05, centre_leakage=E1_LEAKAGE),
        actuator=SymmetricCylinder(piston_area=E1_AREA, stroke=E1_VOLUME / E1_AREA), fluid=Fluid(bulk_modulus=E1_BULK),
        load=SeriesSprings(load=MassLoad(mass=E1_MASS), mounting_stiffness=MOUNTING, rod_stiffness=ROD),
        supply_pressure=SUPPLY, transducer_gain=25.0)


def series_spring_rows() -> list[Comparison]:
    servo = series_spring_servo()
    point = servo.operating_point(position=E1_VOLUME / E1_AREA / 2)
    effective = 1 / (E1_VOLUME / (4 * E1_BULK * E1_AREA**2) + 1 / MOUNTING + 1 / ROD)        # Fig 4-16
    omega_prime = math.sqrt(effective / E1_MASS)
    delta_prime = E1_LEAKAGE / (2 * E1_AREA**2) * math.sqrt(effective * E1_MASS)
    omega_l = math.sqrt(MOUNTING * ROD / ((MOUNTING + ROD) * E1_MASS))
    (mode,) = servo.modes(point)
    controller = ServoController(pid=PID(kp=0.1 * 25.0))  # Ksa·Kf of §7.1
    plant = servo.linearize(point)
    piston_loop = connect(plant, controller).open_loop
    load_loop = connect(load_feedback(plant), controller).open_loop
    note = "closed form of Fig 4-16 / §4.5.1 evaluated for the E1 set with K1 = KL = 1e8 N/m (ASSUMED); " \
           "the book prints no numbers for 4.5.1"
    return [
        Comparison("§4.5 Ke = 1/(Vt/(4βeAp²) + 1/K1 + 1/KL), from Mt·|λ|²", effective, E1_MASS * mode.omega**2,
                   "N/m", tolerance=1e-6, note=note),
        Comparison("§4.5 ωh′ = √(Ke/Mt), pole of the linearization", omega_prime, mode.omega, "rad/s",
                   tolerance=1e-6, note=note),
        Comparison("§4.5 δh′ = Kce·√(Ke·Mt)/(2Ap²)", delta_prime, mode.delta, tolerance=1e-6, note=note),
        Comparison("§4.5.1 ωL = √(K1·KL/((K1 + KL)·Mt)), zero of Xp/i", omega_l,
                   servo.anti_resonances(point)[0].omega, "rad/s", tolerance=1e-6, note=note),
        Comparison("§4.5.1 Xp feedback: open-loop anti-resonance at ωL", omega_l,
                   oscillatory(piston_loop.zeros())[0].omega, "rad/s", tolerance=1e-6,
                   note=note + "; \"ωL acts as an anti-resonance\" [T]"),
        Comparison("§4.5.1 XL feedback: open-loop anti-resonances (count)", 0.0,
                   float(len(oscillatory(load_loop.zeros()))),
                   note="§1.7: with XL fed back, ωL and δL drop out of the loop"),
    ]


def comparisons() -> list[Comparison]:
    rows = [row for figure in FIGURES for row in figure_rows(*figure)]
    return rows + exact_mode_rows() + structure_gain_rows() + motor_rows() + series_spring_rows()


def _channel_response(servo: CompliantServo, output: str, omega: np.ndarray) -> np.ndarray:
    """``output``/current of the linearization at mid-stroke at ``omega`` (rad/s)."""
    point = servo.operating_point(position=STROKE / 2 if isinstance(servo.actuator, SymmetricCylinder) else 0.0)
    return evaluate(siso(servo.linearize(point), output, "current"), omega)


def figures() -> list:
    """Bode diagrams of piston position and load pressure per valve current for the solid and dashed parameter
    sets of Figs 6-9, 6-10 and 6-14 to 6-16: the load resonances (peaks) and anti-resonances ωa (position dips)
    and ω1 (pressure dips); and the §4.5.1 loops with piston or load feedback."""
    from workbench.report.figures import frequency_response_figure
    omega = np.logspace(-0.3, 2.2, 1500)  # rad/s: the captions' frequencies lie between 2 and 40
    result = []
    for figure in ("Fig 6-9", "Fig 6-10", "Fig 6-14", "Fig 6-15", "Fig 6-16"):
        sets = [row for row in FIGURES if figure in row[0] and "reading B" not in row[0]]
        responses = []
        for label, kind, m1, m2, stiffness, spring, _ in sets:
            servo = caption_servo(kind, m1, m2, stiffness, spring)
            short = label.split(" ", 3)[-1].replace(", reading A", "")
            responses.append((f"{short}: Xp/i", omega, _channel_response(servo, "position", omega)))
            responses.append((f"{short}: pL/i (scaled 1e-10)", omega,
                              1e-10 * _channel_response(servo, "load_pressure", omega)))
        kinds = "flexible mounting (6-19)–(6-21)" if sets[0][1] == "mounting" else "flexible coupling (6-13)–(6-17)"
        result.append((f"{figure}, {kinds}: Bode diagrams of the solid and dashed parameter sets, showing the load "
                       "resonance and anti-resonance", frequency_response_figure(responses, "magnitude per current [dB]")))
    servo = series_spring_servo()
    plant = servo.linearize(servo.operating_point(position=E1_VOLUME / E1_AREA / 2))
    controller = ServoController(pid=PID(kp=0.1 * 25.0))
    high = np.logspace(1, 3.5, 1500)
    loops = [("Xp fed back", high, evaluate(connect(plant, controller).open_loop, high)),
             ("XL fed back", high, evaluate(connect(load_feedback(plant), controller).open_loop, high))]
    result.append(("§4.5.1 springs at the connectors: open loops with piston or load feedback (ωL an "
                   "anti-resonance only with Xp fed back)", frequency_response_figure(loops, "|L(jω)| [dB]")))
    return result


if __name__ == "__main__":
    for comparison in comparisons():
        row = comparison.row()
        print(f"{row['quantity']:78s} {row['published']:11.5g} {row['computed']:11.5g} {'ok' if row['ok'] else 'NO'}")
