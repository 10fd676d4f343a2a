"""Rydberg ch. 5: valve- and pump-controlled motors, the variable motor and the pump-controlled cylinder.

Chapter 5 prints no numbers (rydberg_ch4-5.md §3), so every row checks one of the book's closed
forms (§2.1–2.5, [T]/[T*]/[R] formulas), evaluated with an **assumed** parameter set below, against
the value read off the exact linearization of the nonlinear models of :mod:`workbench.plants`. The
"published" column is the closed form, not a printed number. Run
``workbench reproduce rydberg_ch5`` or ``python designs/examples/rydberg_ch5.py``.
"""

from __future__ import annotations

import math
from dataclasses import replace

import control
import numpy as np

from workbench.plants import Fluid, FourWayValve, MassLoad, RotaryActuator, SymmetricCylinder
from workbench.plants.pump_drives import PumpControlledDrive
from workbench.plants.servo import ValveControlledServo
from workbench.reproduction import Comparison

# -- assumed parameter set (not from the book) --------------------------------------------------------
FLUID = Fluid(bulk_modulus=1e9)                     # βe, Pa
MOTOR_DISPLACEMENT = 1e-5                           # Dm, m³/rad (62.8 cm³/rev)
SIDE_VOLUME = 1e-3                                  # V0 per side (motor half + line), m³; Vt = 2·V0
INERTIA = 0.02                                      # Jt, kg·m²
DAMPING = 0.1                                       # Bm, N·m·s/rad
PUMP_LEAKAGE = 2.5e-12                              # Ctp, m⁵/(N·s)
MOTOR_LEAKAGE = 2.5e-12                             # Ctm (cross-port), m⁵/(N·s)
PUMP = dict(pump_displacement=1e-5, pump_speed=157.08, controller_gain=100.0, controller_bandwidth=20.0,
            pump_leakage=PUMP_LEAKAGE)              # Dp m³/rad, ωp rad/s (1500 rpm), Kps 1/A, ωps rad/s
AMPLIFIER = 3e-4                                    # Ksa, A/V (A/(V·s) for the velocity servos)
TRANSDUCER = 1.0                                    # Kf, V/rad (V·s/rad for the velocity servos)
LOAD_TORQUE = 50.0                                  # TL at the operating point, N·m (pL = 50 bar: one line at pr)
VARIABLE_SETTING = 0.5                              # εm of the §5.4 rows
CYLINDER = SymmetricCylinder(piston_area=2e-3, stroke=0.5, line_volume=5e-4, internal_leakage=2.5e-12)
CYLINDER_LOAD = MassLoad(mass=500.0, viscous_damping=2e3)   # Mt kg, Bp N·s/m
VALVE = FourWayValve(rated_flow=1e-3, rated_current=0.01, centre_leakage=2e-12)
SUPPLY = 21e6


def motor_drive(setting: float = 1.0) -> PumpControlledDrive:
    """The pump-controlled (variable) motor of §5.3/§5.4 with the assumed parameters."""
    return PumpControlledDrive(
        actuator=RotaryActuator(displacement=MOTOR_DISPLACEMENT, chamber_volume=SIDE_VOLUME,
                                internal_leakage=MOTOR_LEAKAGE),
        load=MassLoad(mass=INERTIA, viscous_damping=DAMPING), fluid=FLUID, motor_setting=setting, **PUMP)


def cylinder_drive() -> PumpControlledDrive:
    """The pump-controlled symmetric cylinder of §5.5 (motor replaced by the cylinder)."""
    return PumpControlledDrive(actuator=CYLINDER, load=CYLINDER_LOAD, fluid=FLUID, **PUMP)


def valve_motor() -> ValveControlledServo:
    """The valve-controlled motor of §5.1/§5.2 with the same motor, volumes and inertia (valve static)."""
    return ValveControlledServo(
        valve=VALVE, actuator=RotaryActuator(displacement=MOTOR_DISPLACEMENT, chamber_volume=SIDE_VOLUME),
        load=MassLoad(mass=INERTIA, viscous_damping=DAMPING), fluid=FLUID, supply_pressure=SUPPLY)


def pump_closed_forms(drive: PumpControlledDrive, volume: float) -> dict[str, float]:
    """ωh, δh (simple and corrected), 2δhωh and Kv of §5.3–5.5 from the drive's parameters."""
    d, j, b, c = drive.displacement, drive.load.mass, drive.load.viscous_damping, drive.total_leakage
    beta = drive.fluid.bulk_modulus
    omega = math.sqrt(beta * d**2 / (j * volume))
    delta = c / (2 * d) * math.sqrt(beta * j / volume) + b / (2 * d) * math.sqrt(volume / (beta * j))
    correction = math.sqrt(1 + b * c / d**2)
    return dict(omega_h=omega, delta_h=delta, omega_h_corrected=omega * correction,
                delta_h_corrected=delta / correction, damping_sum=c * beta / volume + b / j,
                K_v=AMPLIFIER * drive.pump_flow_gain * TRANSDUCER / d)


def velocity_channel(system: control.StateSpace, input: str = "current") -> control.StateSpace:
    """The ``input`` → velocity channel of a linearization with its free position integrator removed."""
    keep = [k for k, name in enumerate(system.state_labels) if name != "position"]
    column, row = system.input_labels.index(input), system.output_labels.index("velocity")
    return control.ss(system.A[np.ix_(keep, keep)], system.B[keep][:, [column]], system.C[[row]][:, keep],
                      system.D[[row]][:, [column]])


def velocity_dc_gain(system: control.StateSpace) -> float:
    """Steady velocity per ampere of a linearization (position integrator removed)."""
    return float(np.real(control.dcgain(velocity_channel(system))))


def velocity_loop_margin(drive: PumpControlledDrive, amplifier: float) -> float:
    """Exact gain margin (ratio) of the §5.4 velocity loop ``(Ksa/s)·(θ̇/i)·Kf``, pump-controller pole included."""
    system = drive.linearize(drive.operating_point(0.0, load_force=LOAD_TORQUE))
    loop = control.tf([amplifier * TRANSDUCER], [1, 0]) * control.tf(velocity_channel(system))
    return float(control.margin(loop)[0])


def response(system: control.StateSpace, output: str, input: str, s: complex) -> complex:
    """Transfer function value ``output/input`` of ``system`` at the complex frequency ``s``."""
    a, b = system.A, system.B[:, system.input_labels.index(input)]
    c = system.C[system.output_labels.index(output)]
    return complex(c @ np.linalg.solve(s * np.eye(a.shape[0]) - a, b))


def neglected_term(drive: PumpControlledDrive) -> float:
    """B·Ct/D², the term the simple closed forms of §5.3–5.5 neglect."""
    return drive.load.viscous_damping * drive.total_leakage / drive.displacement**2


def pump_rows(label: str, drive: PumpControlledDrive, point, volume: float) -> list[Comparison]:
    """Closed forms of one pump-controlled drive against its exact linearization.

    Rows of the simple forms get the tolerance ``2·B·Ct/D² + 0.1 %`` (their error is of that
    order); the corrected forms and the 2δhωh identity are exact up to the replenishing path
    (tolerance 0.1 %).
    """
    book = pump_closed_forms(drive, volume)
    omega, delta = drive.resonance(point)
    k_v = AMPLIFIER * TRANSDUCER * velocity_dc_gain(drive.linearize(point))
    simple = neglected_term(drive)
    tolerance = 2 * simple + 1e-3
    caveat = f"closed form (book) vs model; simple form neglects B·Ct/D² = {simple:.2g}"
    return [
        Comparison(f"{label}: ωh", book["omega_h"], omega, "rad/s", tolerance, caveat),
        Comparison(f"{label}: δh", book["delta_h"], delta, "", tolerance, caveat),
        Comparison(f"{label}: ωh′ = ωh·√(1 + B·Ct/D²)", book["omega_h_corrected"], omega, "rad/s", 1e-3,
                   "closed form (book) vs model"),
        Comparison(f"{label}: δh′ = δh/√(1 + B·Ct/D²)", book["delta_h_corrected"], delta, "", 1e-3,
                   "closed form (book) vs model"),
        Comparison(f"{label}: 2δhωh = Ct·βe/V0 + B/J", book["damping_sum"], 2 * delta * omega, "1/s", 1e-3,
                   "closed form (book, [R] identity) vs model"),
        Comparison(f"{label}: Kv = Ksa·Kps·Dp·ωp·Kf/D", book["K_v"], k_v, "1/s", tolerance,
                   f"closed form (book) vs model; the model's steady gain carries 1/(1 + B·Ct/D²) = "
                   f"{1 / (1 + simple):.4f}"),
        Comparison(f"{label}: Kv·(1 + B·Ct/D²)⁻¹ (steady gain with friction)", book["K_v"] / (1 + simple), k_v,
                   "1/s", 1e-3, "closed form ([R], full form of §2.3 at s = 0) vs model"),
    ]


def scheduling_rows() -> list[Comparison]:
    """§5.4: ωh ∝ εm, δh ∝ 1/εm, 2δhωh and Kv·εm invariant, so Ksa·εm keeps Am (4-25) constant."""
    full, variable = motor_drive(1.0), motor_drive(VARIABLE_SETTING)
    readings = []
    for drive in (full, variable):
        point = drive.operating_point(0.0, load_force=LOAD_TORQUE)
        omega, delta = drive.resonance(point)
        readings.append((omega, delta, AMPLIFIER * TRANSDUCER * velocity_dc_gain(drive.linearize(point))))
    (w1, d1, k1), (w2, d2, k2) = readings

    def margin(omega, delta, k_v):
        return 2 * delta * omega / k_v   # Am = 2δhωh/Kv as a gain ratio, (4-25)

    scheduled = margin(w2, d2, k2 * VARIABLE_SETTING) / margin(w1, d1, k1)
    unscheduled = margin(w2, d2, k2) / margin(w1, d1, k1)
    tolerance = 2 * neglected_term(variable) + 1e-3
    note = (f"closed form (book, §5.4) vs model at εm = {VARIABLE_SETTING} against εm = 1; tolerance "
            f"2·B·Ct/(εm·Dm)² + 0.1 % = {tolerance:.1%}")
    exact = velocity_loop_margin(variable, AMPLIFIER * VARIABLE_SETTING) / velocity_loop_margin(full, AMPLIFIER)
    fast = [replace(drive, controller_bandwidth=100 * drive.controller_bandwidth) for drive in (full, variable)]
    exact_fast = velocity_loop_margin(fast[1], AMPLIFIER * VARIABLE_SETTING) / velocity_loop_margin(fast[0], AMPLIFIER)
    return [
        Comparison("5.4: ωh(εm)/ωh(1) = εm", VARIABLE_SETTING, w2 / w1, "", tolerance, note),
        Comparison("5.4: δh(εm)/δh(1) = 1/εm", 1 / VARIABLE_SETTING, d2 / d1, "", tolerance, note),
        Comparison("5.4: Kv(εm)/Kv(1) = 1/εm (5-14)", 1 / VARIABLE_SETTING, k2 / k1, "", tolerance, note),
        Comparison("5.4: Am ratio with Ksa·εm scheduling (Am = 2δhωh/Kv, 4-25)", 1.0, scheduled, "", tolerance,
                   note + "; Am from (4-25), i.e. the pump-controller pole ωps neglected"),
        Comparison("5.4: Am ratio without scheduling = εm (4-25)", VARIABLE_SETTING, unscheduled, "", tolerance, note),
        Comparison(f"5.4: exact Am ratio with Ksa·εm scheduling, ωps = {100 * PUMP['controller_bandwidth']:g} rad/s",
                   1.0, exact_fast, "", tolerance, note + "; exact gain margins of the linearized velocity loops"),
        Comparison(f"5.4: exact Am ratio with Ksa·εm scheduling, ωps = {PUMP['controller_bandwidth']:g} rad/s",
                   1.0, exact, "", tolerance,
                   note + "; exact gain margins: the claim holds only while the hydraulic mode sets Am "
                   "(ωps ≫ ωh). With the slow pump controller the book describes (ωps < ωh) the phase crossover "
                   "lies below ωh and moves with it, so scheduling Ksa by εm does not keep Am constant"),
    ]


def valve_motor_rows() -> list[Comparison]:
    """§5.1: ωh, δh, 2δhωh; §5.2: stiffness S_c = −ΔTL/Δθ̇ with an integrating amplifier (5-7), (5-8)."""
    servo = valve_motor()
    point = servo.operating_point(position=0.0)
    system = servo.linearize(point)
    k_qi, k_ce = servo.load_coefficients(point)
    d, j, b = MOTOR_DISPLACEMENT, INERTIA, DAMPING
    volume = 2 * SIDE_VOLUME
    beta = FLUID.bulk_modulus
    k_v = AMPLIFIER * k_qi * TRANSDUCER / d
    omega_h = math.sqrt(4 * beta * d**2 / (j * volume))
    delta_h = k_ce / d * math.sqrt(beta * j / volume) + b / (4 * d) * math.sqrt(volume / (beta * j))

    def book(s: complex) -> complex:   # (5-7), first (exact up to B·Kce/D²) form
        top = s**3 / (k_v * omega_h**2) + 2 * delta_h * s**2 / (k_v * omega_h) + s / k_v + 1
        return k_v * d**2 / k_ce * top / (s * (1 + volume / (4 * beta * k_ce) * s))

    def model(s: complex) -> complex:  # i = −(Ksa/s)·Kf·θ̇ closed around the exact linearization
        loop = 1 + AMPLIFIER * TRANSDUCER / s * response(system, "velocity", "current", s)
        return -loop / response(system, "velocity", "load_force", s)

    neglected = b * k_ce / d**2
    note = f"closed form (book) vs model, valve static (Gv = 1); the book neglects B·Kce/D² = {neglected:.2g}"
    resonance = servo.characteristics(point)
    rows = [
        Comparison("5.1 valve-controlled motor: ωh = √(4βe·Dm²/(Jt·Vt))", omega_h, resonance.omega_h, "rad/s",
                   0.01, note),
        Comparison("5.1 valve-controlled motor: δh", delta_h, resonance.delta_h, "", 0.01, note),
        Comparison("5.1 valve-controlled motor: 2δhωh = 4βe·Kce/Vt + Bm/Jt", 4 * beta * k_ce / volume + b / j,
                   2 * resonance.delta_h * resonance.omega_h, "1/s", 1e-3, "closed form (book, [R] identity) vs model"),
    ]
    rows += [Comparison(f"5.2: |S_c(jω)| (5-7) at ω = {w:.3g} rad/s", abs(book(1j * w)), abs(model(1j * w)),
                        "N·m·s/rad", 0.01, note) for w in (0.1 * k_v, omega_h)]
    low = 1e-4 * k_v
    rows.append(Comparison("5.2: lim s·S_c = Kv·Dm²/Kce (5-8: S_c → ∞ as s → 0)", k_v * d**2 / k_ce,
                           abs(1j * low * model(1j * low)), "N·m/rad", 0.01, note))
    pump = motor_drive()
    ratio = pump.resonance(pump.operating_point(0.0, load_force=LOAD_TORQUE))[0] / servo.characteristics(point).omega_h
    rows.append(Comparison("5.3: ωh,pump/ωh,valve = 1/√2 (Vt = 2·V0)", 1 / math.sqrt(2), ratio, "", 0.01,
                           "closed form (book, [R]) vs model; each ωh′ carries its own √(1 + B·K/D²)"))
    return rows


def comparisons() -> list[Comparison]:
    motor = motor_drive()
    cylinder = cylinder_drive()
    motor_point = motor.operating_point(0.0, load_force=LOAD_TORQUE)
    cylinder_point = cylinder.operating_point(CYLINDER.stroke / 2, load_force=1e4)
    cylinder_volume = CYLINDER.chamber_volumes(CYLINDER.stroke / 2)[0]
    variable = motor_drive(VARIABLE_SETTING)
    return (pump_rows("5.3 pump-controlled motor", motor, motor_point, SIDE_VOLUME)
            + pump_rows(f"5.4 variable motor εm = {VARIABLE_SETTING}", variable,
                        variable.operating_point(0.0, load_force=LOAD_TORQUE), SIDE_VOLUME)
            + pump_rows("5.5 pump-controlled cylinder", cylinder, cylinder_point, cylinder_volume)
            + scheduling_rows() + valve_motor_rows())


if __name__ == "__main__":
    for comparison in comparisons():
        row = comparison.row()
        print(f"{row['quantity']:60s} {row['published']:11.5g} {row['computed']:11.5g} "
              f"{row['rel_error']:9.2e} {'ok' if row['ok'] else 'NO'}")
