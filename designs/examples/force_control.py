"""Hydraulic-robot force-control paper: the two-stage flapper-nozzle valve and its 30 mA step (Fig. 3).

The paper prints no equations and no numeric results (digest ``force_control_paper.md`` §0, §3),
so every "published" number here is the digest's derived [C] value ("derived, not printed") or a
Table 1 identity; each is recomputed from :class:`~workbench.plants.flapper_nozzle.FlapperNozzleValve`
with both readings of the suspect armature stiffness K_θ (9.45e-4 as printed, 9.45 N·m/rad), and
from the :class:`~workbench.plants.transmission_line.TransmissionLine` (§1.5), the Table 1 cylinder
(§1.8) and the :class:`~workbench.plants.flapper_nozzle_servo.FlapperNozzleForceServo` under PI force
control on an assumed pendulum (Fig. 6, qualitative only).
Run ``workbench reproduce force_control`` or ``python designs/examples/force_control.py``.
"""

from __future__ import annotations

import math

import casadi as ca
import control
import numpy as np
from scipy.optimize import brentq

from workbench.plants import smooth
from workbench.plants.actuators import SymmetricCylinder
from workbench.plants.base import OperatingPoint
from workbench.plants.flapper_nozzle_servo import FlapperNozzleForceServo
from workbench.plants.flapper_nozzle import (
    ARMATURE_STIFFNESS_AS_PRINTED,
    ARMATURE_STIFFNESS_CORRECTED,
    FlapperNozzleValve,
)
from workbench.plants.transmission_line import TransmissionLine
from workbench.reproduction import Comparison

STEP_CURRENT = 0.030          # Fig. 3: 30 mA step
CURRENT_LIMIT = 0.030         # valve current limit of the PI loop (assumed: the paper gives no rated current)
#: Table 1 cylinder: piston area A (m²), viscous coefficient B (N·s/m), Coulomb friction F_c (N), mass m_p (kg)
PISTON_AREA, VISCOUS_FRICTION, COULOMB_FRICTION, PISTON_MASS = 1.7671e-4, 1000.0, 100.0, 0.1
CHAMBER_VOLUME = 1.9439e-5   # Table 1 V_0: oil volume of each chamber at mid-stroke, m³
#: Table 1 pipe line (A_pl, L_pl) with the Table 1 oil
LINE = dict(area=3.1669e-5, length=0.5, density=867.0, bulk_modulus=1.2e9)
DERIVED = "derived, not printed (digest [C] value; the paper prints no results)"


def operating_point(valve: FlapperNozzleValve, current: float, load_pressure: float = 0.0) -> OperatingPoint:
    """Steady valve state at ``current`` (A) with matched port pressures P_A,B = (P_s ± P_L)/2."""
    ps = valve.supply_pressure
    guess = dict(theta=0.0, omega=0.0, p1=0.95 * ps, p2=0.95 * ps, pr=0.1 * ps,
                 xs=-valve.ideal_spool_gain * current, vs=0.0)
    fixed = dict(current=current, pa=(ps + load_pressure) / 2, pb=(ps - load_pressure) / 2)
    return valve.steady_state(fixed, guess)


def step_response(valve: FlapperNozzleValve, current: float = STEP_CURRENT, duration: float = 0.03,
                  samples: int = 3001) -> tuple[np.ndarray, np.ndarray]:
    """Nonlinear response from the null state to a current step (CVODES BDF, scaled states).

    Returns the time grid (s) and the outputs (rows: ``spool_position``, ``flow_a``, ``flow_b``,
    ``flapper``) with the load ports at P_s/2.
    """
    start = operating_point(valve, 0.0)
    step_input = np.array([current, *start.input[1:]])
    scale = valve.state_scale
    x = ca.SX.sym("x", len(scale))
    ode = valve.function(x * scale, step_input)[0] / scale
    time = np.linspace(0.0, duration, samples)
    states = trajectory(x, ode, start.state / scale, time) * scale[:, None]
    return time, np.column_stack([valve.outputs(s, step_input) for s in states.T])


def trajectory(x: ca.SX, ode: ca.SX, x0: np.ndarray, time: np.ndarray) -> np.ndarray:
    """States (columns, scaled as ``x``) of ``ẋ = ode(x)`` from ``x0`` on ``time`` by CVODES (BDF)."""
    flow = ca.integrator("flow", "cvodes", {"x": x, "ode": ode}, 0.0, time[1:],
                         {"abstol": 1e-10, "reltol": 1e-9, "max_num_steps": 1_000_000})
    return np.hstack([np.asarray(x0, dtype=float)[:, None], np.asarray(flow(x0=x0)["xf"])])


def crossing_time(time: np.ndarray, signal: np.ndarray, level: float) -> float:
    """First time (s) at which ``signal`` reaches ``level``, linearly interpolated."""
    k = int(np.argmax(signal >= level))
    return float(np.interp(level, signal[k - 1:k + 1], time[k - 1:k + 1]))


def limit_cycle(time: np.ndarray, signal: np.ndarray) -> tuple[float, float]:
    """Frequency (Hz, from upward mean crossings) and peak-to-peak of the second half of ``signal``."""
    half = time >= time[-1] / 2
    t, y = time[half], signal[half] - signal[half].mean()
    up = np.flatnonzero((y[:-1] < 0) & (y[1:] >= 0))
    crossings = t[up] - y[up] * (t[up + 1] - t[up]) / (y[up + 1] - y[up])
    return float((crossings.size - 1) / (crossings[-1] - crossings[0])), float(np.ptp(signal[half]))


def loaded_piston_speed(valve: FlapperNozzleValve, spool_position: float) -> tuple[float, float]:
    """Steady piston speed (m/s) and load pressure (Pa) with viscous + Coulomb friction (digest §3).

    Solves ``A·v = Q_A(x_v, (P_s + P_L)/2)`` with ``P_L = (B·v + F_c)/A`` on the model's metering.
    """
    ps = valve.supply_pressure

    def residual(speed: float) -> float:
        load = (VISCOUS_FRICTION * speed + COULOMB_FRICTION) / PISTON_AREA
        flow_a, _ = valve.port_flows(spool_position, (ps + load) / 2, (ps - load) / 2)
        return PISTON_AREA * speed - float(flow_a)

    speed = brentq(residual, 0.0, (PISTON_AREA * ps - COULOMB_FRICTION) / VISCOUS_FRICTION, xtol=1e-12)
    return speed, (VISCOUS_FRICTION * speed + COULOMB_FRICTION) / PISTON_AREA


def hydraulic_stiffness(cylinder: SymmetricCylinder, bulk_modulus: float) -> float:
    """k_h = β·A²·(1/V_1 + 1/V_2) at mid-stroke (digest §1.8), N/m."""
    area = cylinder.piston_area
    return sum(bulk_modulus * area ** 2 / volume for volume in cylinder.chamber_volumes(cylinder.stroke / 2))


def holding_point(servo: FlapperNozzleForceServo, force: float) -> OperatingPoint:
    """Equilibrium of the force servo holding the pendulum with rod force ``force`` (N); the current is solved for."""
    guess = dict(zip(servo.state_names, servo.rest_state(force)), current=0.0)
    return servo.steady_state({"position": guess.pop("position")}, guess)


def force_plant(servo: FlapperNozzleForceServo, point: OperatingPoint) -> control.StateSpace:
    """Linear current → force model at ``point`` (exact Jacobian)."""
    linear = servo.linearize(point)
    return control.ss(linear.A, linear.B, linear.C[:1], linear.D[:1], inputs=["current"], outputs=["force"])


def critical_gain(plant: control.StateSpace) -> tuple[float, float]:
    """Proportional gain K_C (A/N) at which the force loop turns unstable, and its frequency ω_C (rad/s)."""
    def growth(log_gain: float) -> float:
        return max(np.linalg.eigvals(control.feedback(10 ** log_gain * plant, 1).A).real)

    gain = 10 ** brentq(growth, -9.0, -3.0, xtol=1e-10)
    poles = np.linalg.eigvals(control.feedback(gain * plant, 1).A)
    return gain, float(abs(poles[np.argmax(poles.real)].imag))


def pi_gains(plant: control.StateSpace) -> tuple[float, float]:
    """PI force gains (K_P in A/N, K_I in A/(N·s)): K_P = 0.3·K_C, T_i = 30 ms.

    The paper gives no gains; this choice puts the dominant closed-loop poles at ζ ≈ 0.7 on the
    Table 1 plant (the Ziegler–Nichols PI, ``0.45·K_C, T_C/1.2``, is unstable here: the lossless
    line modes and the slow pendulum leave no room for T_i ≈ 1 ms).
    """
    gain, _ = critical_gain(plant)
    proportional = 0.3 * gain
    return proportional, proportional / 0.030


def pi_force_response(servo: FlapperNozzleForceServo, start: OperatingPoint, gains: tuple[float, float],
                      reference: float, duration: float = 0.3, samples: int = 301) -> tuple[np.ndarray, np.ndarray]:
    """Nonlinear closed loop ``i = i_0 + K_P·e + K_I·∫e`` from ``start`` to a force step ``reference`` (N).

    The current is smoothly clipped at ±30 mA (:func:`~workbench.plants.smooth.clip`, width 10 µA); no
    anti-windup (the test step stays far inside the limit).

    Returns the time grid (s) and the outputs (rows ``force``, ``position``, ``spool_position``).
    """
    scale = np.concatenate([servo.state_scale, [1e-2]])
    x = ca.SX.sym("x", len(scale))
    plant_x = x[:-1] * scale[:-1]
    error = reference - servo.function(plant_x, 0.0)[1][0]
    current = start.input[0] + gains[0] * error + gains[1] * x[-1] * scale[-1]
    clipped = smooth.clip(current, CURRENT_LIMIT, 1e-5)
    ode = ca.vertcat(servo.function(plant_x, clipped)[0], error) / scale
    time = np.linspace(0.0, duration, samples)
    states = trajectory(x, ode, np.concatenate([start.state, [0.0]]) / scale, time) * scale[:, None]
    return time, np.column_stack([servo.outputs(s[:-1], [0.0]) for s in states.T])


def comparisons() -> list[Comparison]:
    stiff = FlapperNozzleValve.table_1(ARMATURE_STIFFNESS_CORRECTED)
    printed = FlapperNozzleValve.table_1(ARMATURE_STIFFNESS_AS_PRINTED)
    null = operating_point(stiff, 0.0)
    point = operating_point(stiff, STEP_CURRENT)
    spool = float(stiff.outputs(point.state, point.input)[0])
    state = dict(zip(stiff.state_names, point.state))
    time, outputs = step_response(stiff)
    final = spool
    t_10, t_63, t_90, t_95 = (crossing_time(time, outputs[0], f * final) for f in (0.1, 0.632, 0.9, 0.95))
    fast_time, fast = step_response(printed, duration=0.05, samples=10001)
    frequency, peak_to_peak = limit_cycle(fast_time, fast[0])
    unstable = max(np.linalg.eigvals(printed.jacobians(operating_point(printed, STEP_CURRENT))[0]).real)
    speed, load = loaded_piston_speed(stiff, spool)
    ps = stiff.supply_pressure
    no_load_flow = float(stiff.port_flows(spool, ps / 2, ps / 2)[0])
    armature = math.sqrt(stiff.armature_feedback_stiffness / stiff.inertia)
    kinematic = f"the ideal x_v = K_t·i/(K_f·L_fb) = {stiff.ideal_spool_gain * STEP_CURRENT * 1e3:.4f} mm"
    line = TransmissionLine(**LINE)
    servo = FlapperNozzleForceServo(valve=stiff, line=line)
    start = holding_point(servo, 200.0)
    _, forces = pi_force_response(servo, start, pi_gains(force_plant(servo, start)), 300.0)
    beta = LINE["bulk_modulus"]
    stroke = 2 * CHAMBER_VOLUME / PISTON_AREA      # V_0 = A·stroke/2 with no dead volume
    bare = SymmetricCylinder(piston_area=PISTON_AREA, stroke=stroke)
    with_line = SymmetricCylinder(piston_area=PISTON_AREA, stroke=stroke, line_volume=line.capacitance * beta)
    return [
        Comparison("§3 V_0/A, effective chamber half-length", 0.110, bare.stroke / 2, "m", 1e-3, DERIVED),
        Comparison("§1.8 cylinder hydraulic stiffness 2βA²/V_0", 3.855e6, hydraulic_stiffness(bare, beta), "N/m",
                   0.002, DERIVED),
        Comparison("§1.8 cylinder hydraulic stiffness with the line volume", 2.125e6,
                   hydraulic_stiffness(with_line, beta), "N/m", 0.002, DERIVED),
        Comparison("§1.8 ω_h = √(k_h/m_p)", 6209.0, math.sqrt(hydraulic_stiffness(bare, beta) / PISTON_MASS),
                   "rad/s", 0.001, DERIVED),
        Comparison("§1.8 ω_h with the line volume", 4609.0,
                   math.sqrt(hydraulic_stiffness(with_line, beta) / PISTON_MASS), "rad/s", 0.001, DERIVED),
        Comparison("§1.8 blocked force A·P_s", 3534.0, PISTON_AREA * FlapperNozzleValve().supply_pressure, "N",
                   0.001, DERIVED),
        Comparison("§3 pipe diameter from A_pl (¼ in)", 6.35e-3, math.sqrt(4 * line.area / math.pi), "m", 1e-4,
                   DERIVED),
        Comparison("§1.5 line inertance ρL/A", 1.369e7, line.inertance, "kg/m^4", 0.001, DERIVED),
        Comparison("§1.5 line capacitance A·L/β", 1.32e-14, line.capacitance, "m^3/Pa", 0.002, DERIVED),
        Comparison("§1.5 line volume", 1.583e-5, line.capacitance * line.bulk_modulus, "m^3", 0.001, DERIVED),
        Comparison("§1.5 wave speed √(β/ρ)", 1176.5, line.wave_speed, "m/s", 0.001, DERIVED),
        Comparison("§1.5 quarter-wave resonance c/(4L)", 588.0, line.quarter_wave_frequency, "Hz", 0.001, DERIVED),
        Comparison("§3 ideal spool opening K_t·i/(K_f·L_fb) at 30 mA", 0.8408e-3,
                   stiff.ideal_spool_gain * STEP_CURRENT, "m", 0.001, DERIVED),
        Comparison("§3 steady spool opening at 30 mA, K_θ = 9.45 N·m/rad", 0.8214e-3, spool, "m", 0.002, DERIVED),
        Comparison("§3 steady armature angle at 30 mA, K_θ = 9.45 N·m/rad", 2.6e-5, state["theta"], "rad", 0.02,
                   DERIVED + "; printed to 2 digits"),
        Comparison("§3 spool-end pressure difference P_1 − P_2 at 30 mA, K_θ = 9.45", -39e3,
                   state["p1"] - state["p2"], "Pa", 0.02, DERIVED + "; printed to 2 digits"),
        Comparison("§3 null pilot pressure P_1 = P_2", 19.01e6, float(null.state[2]), "Pa", 0.001, DERIVED),
        Comparison("§3 null return-chamber pressure P_r", 1.90e6, float(null.state[4]), "Pa", 0.005, DERIVED),
        Comparison("§3 30 mA step t_63, K_θ = 9.45", 4.46e-3, t_63, "s", 0.03,
                   DERIVED + "; the digest's regularisation and solver are not stated"),
        Comparison("§3 30 mA step t_10–90, K_θ = 9.45", 8.96e-3, t_90 - t_10, "s", 0.03, DERIVED),
        Comparison("§3 30 mA step t_95, K_θ = 9.45", 12.7e-3, t_95, "s", 0.03, DERIVED),
        Comparison("§3 30 mA step overshoot, K_θ = 9.45 (\"no overshoot\")", 0.0,
                   max(0.0, float(outputs[0].max()) / final - 1), "", 1e-3, DERIVED),
        Comparison("§3 no-load flow at 30 mA (Δp = P_s/2 per land, C_d = 0.61)", 1.948e-4, no_load_flow, "m^3/s",
                   0.03, DERIVED + f"; the digest uses {kinematic}, the model its steady 0.8214 mm (−2.3 %)"),
        Comparison("§3 steady piston speed with B = 1000 N·s/m, F_c = 100 N", 0.928, speed, "m/s", 0.03,
                   DERIVED + f"; the digest uses {kinematic}, the model its steady spool opening"),
        Comparison("§3 steady load pressure with B = 1000 N·s/m, F_c = 100 N", 5.82e6, load, "Pa", 0.03, DERIVED),
        Comparison("§1.8 spool-end hydraulic stiffness 2βA_s²/V_s0", 4.27e5, stiff.spool_end_stiffness, "N/m",
                   0.002, DERIVED),
        Comparison("§1.8 armature natural frequency on the feedback spring √(K_f L_fb²/J)", 849.0, armature,
                   "rad/s", 0.001, DERIVED),
        Comparison("§1.8 armature damping ratio on the feedback spring", 2.36,
                   stiff.armature_damping / (2 * math.sqrt(stiff.armature_feedback_stiffness * stiff.inertia)),
                   "", 0.002, DERIVED),
        Comparison.claim("Fig. 3 (a settling 30 mA step) with Table 1 as printed, K_θ = 9.45e-4 N·m/rad",
                         bool(unstable < 0),
                         f"not ok: with the printed K_θ the 30 mA equilibrium has an eigenvalue with real part "
                         f"{unstable:.1f} 1/s and the step ends in a limit cycle; Table 1's value is an "
                         f"exponent error (or the magnetic-spring constant with the pivot-tube stiffness lost)"),
        Comparison("§3 limit-cycle frequency, K_θ = 9.45e-4 as printed", 147.0, frequency, "Hz", 0.1,
                   DERIVED + "; depends on the seat regularisation, the digest's is not stated"),
        Comparison("§3 limit-cycle spool peak-to-peak, K_θ = 9.45e-4 as printed", 0.78e-3, peak_to_peak, "m", 0.1,
                   DERIVED + "; depends on the seat regularisation"),
        Comparison.claim("Fig. 6: PI force control tracks a force step on the pendulum (200 → 300 N, 1 % at 0.3 s)",
                         bool(abs(forces[0, -1] - 300.0) < 3.0),
                         "qualitative (no gains, reference or pendulum data printed); assumed pendulum, "
                         "K_P = 0.3·K_C, T_i = 30 ms"),
    ]


if __name__ == "__main__":
    for comparison in comparisons():
        row = comparison.row()
        print(f"{row['quantity']:76s} {row['published']:10.4g} {row['computed']:10.4g} {'ok' if row['ok'] else 'NO'}")
