"""Hydraulic-robot force-control paper: the two-stage flapper-nozzle valve and its 30 mA step (Fig. 3).

The paper prints no equations and no numeric results (digest ``force_control_paper.md`` §0, §3),
so every "published" number here is the digest's derived [C] value ("derived, not printed") or a
Table 1 identity; each is recomputed from :class:`~workbench.plants.flapper_nozzle.FlapperNozzleValve`
with both readings of the suspect armature stiffness K_θ (9.45e-4 as printed, 9.45 N·m/rad), and
from the :class:`~workbench.plants.transmission_line.TransmissionLine` (§1.5), the Table 1 cylinder
(§1.8) and the :class:`~workbench.plants.flapper_nozzle_servo.FlapperNozzleForceServo` under PI force
control on an assumed pendulum (Fig. 6, qualitative only), compared with the digest's reconstructed
"force control method using the nonlinear model" (§1.7 [R]), :class:`FlowInversionForceLaw`. The lines
stay lossless: the laminar resistance 128μL/(πd⁴) needs a viscosity, which Table 1 does not give.
Run ``workbench reproduce force_control`` or ``python designs/examples/force_control.py``.
"""

from __future__ import annotations

import functools
import math
from dataclasses import dataclass, replace
from typing import NamedTuple

import casadi as ca
import control
import numpy as np
from scipy.optimize import brentq

from workbench.analysis.simulation import integrate_ode
from workbench.plants import smooth
from workbench.plants.actuators import SymmetricCylinder
from workbench.plants.base import OperatingPoint
from workbench.plants.flapper_nozzle import (
    ARMATURE_STIFFNESS_AS_PRINTED,
    ARMATURE_STIFFNESS_CORRECTED,
    FlapperNozzleValve,
)
from workbench.plants.flapper_nozzle_servo import FlapperNozzleForceServo, Pendulum
from workbench.plants.transmission_line import TransmissionLine
from workbench.reproduction import Comparison

STEP_CURRENT = 0.030          # Fig. 3: 30 mA step
CURRENT_LIMIT = 0.030         # valve current limit of the PI loop (assumed: the paper gives no rated current)
#: Table 1 servo: its cylinder (piston area A m², viscous coefficient B N·s/m, Coulomb friction F_c N, mass m_p kg,
#: chamber volume V_0 m³ at mid-stroke) and its pipe line (A_pl, L_pl) with the Table 1 oil, one definition
TABLE_1 = FlapperNozzleForceServo()
PISTON_AREA, VISCOUS_FRICTION, COULOMB_FRICTION = TABLE_1.piston_area, TABLE_1.viscous_friction, TABLE_1.coulomb_friction
PISTON_MASS, CHAMBER_VOLUME, LINE = TABLE_1.piston_mass, TABLE_1.chamber_volume, TABLE_1.line
DERIVED = "derived, not printed (digest [C] value; the paper prints no results)"
#: Fig. 3 drives the bare cylinder: a 1 µg pendulum (J_L/r² = 2.5e-8 kg against m_p = 0.1 kg) stands for no load
NO_LOAD = Pendulum(mass=1e-9)
#: PI force test (assumed, Fig. 6 prints none): hold 200 N, step to 300 N; the flow-inversion comparison filters
#: the step (first order, τ = 10 ms) so that its Ḟ_ref exists, and runs both controllers on that reference
HOLDING_FORCE, TARGET_FORCE, REFERENCE_TIME_CONSTANT = 200.0, 300.0, 0.010


@functools.cache
def step_response(valve: FlapperNozzleValve, current: float = STEP_CURRENT, duration: float = 0.03,
                  samples: int = 3001) -> tuple[np.ndarray, np.ndarray]:
    """Nonlinear response from the null state to a current step (CVODES BDF, scaled states; cached).

    Returns the time grid (s) and the outputs (rows: ``spool_position``, ``flow_a``, ``flow_b``,
    ``flapper``) with the load ports at P_s/2.
    """
    start = valve.operating_point(0.0)
    step_input = np.array([current, *start.input[1:]])
    scale = valve.state_scale
    x = ca.SX.sym("x", len(scale))
    ode = valve.function(x * scale, step_input)[0] / scale
    time = np.linspace(0.0, duration, samples)
    states = integrate_ode(x, ode, start.state / scale, time) * scale[:, None]
    return time, np.column_stack([valve.outputs(s, step_input) for s in states.T])


@functools.cache
def piston_step_response(valve: FlapperNozzleValve, current: float = STEP_CURRENT, duration: float = 0.05,
                         samples: int = 501) -> tuple[np.ndarray, np.ndarray]:
    """Fig. 3 with the piston: the current step on valve + Table 1 lines + cylinder, unloaded (cached).

    Starts at rest, spool centred, lines at P_s/2. Returns the time grid (s) and the servo's states
    (rows, :attr:`FlapperNozzleForceServo.state_names`; ``xs`` is −x_v).
    """
    servo = FlapperNozzleForceServo(valve=valve, line=LINE, load=NO_LOAD)
    scale = servo.state_scale
    x = ca.SX.sym("x", len(scale))
    ode = servo.function(x * scale, current)[0] / scale
    time = np.linspace(0.0, duration, samples)
    return time, integrate_ode(x, ode, servo.rest_state(0.0) / scale, time) * scale[:, None]


def line_pressure_response(line: TransmissionLine | None, omega: np.ndarray,
                           chamber_volume: float = CHAMBER_VOLUME) -> np.ndarray:
    """Cylinder-chamber pressure per valve-port flow, P_cyl/Q_valve (Pa·s/m³) at ``omega`` (rad/s), piston blocked.

    The line's ladder ends in the chamber's capacitance V_0/β (as in :class:`FlapperNozzleForceServo`);
    ``line=None`` is the chamber alone, ``1/(jω·V_0/β)``.
    """
    beta = LINE.bulk_modulus
    if line is None:
        return 1 / (1j * omega * chamber_volume / beta)
    x, flow = ca.SX.sym("x", len(line.state_names)), ca.SX.sym("q")
    rates = ca.vertcat(*line.rates(ca.vertsplit(x), flow, 0.0, chamber_volume / beta))
    a = np.array(ca.DM(ca.jacobian(rates, x)))
    b = np.array(ca.DM(ca.jacobian(rates, flow)))[:, 0]
    return np.array([np.linalg.solve(1j * w * np.eye(len(b)) - a, b)[-1] for w in omega])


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


@dataclass(frozen=True)
class FlowInversionForceLaw:
    """Model-based force control by valve-flow inversion (digest §1.7 [R]; the paper names, not prints, it).

    Asks for the load flow that makes the force error decay at ``force_error_rate`` and compensates
    the piston's displacement flow, then inverts the critical-centre metering and the valve's static
    gain, with integral action against the model's errors::

        Q_L = V/(2βA)·(Ḟ_ref + k·e_F) + A·ẋ_p,    x_v = Q_L / (C_d·w·√((P_s − sgn(Q_L)·P_L)/ρ))
        i   = x_v/(K_t/(K_f·L_fb)) + K_I·∫e_F dt,  P_L = F/A

    ``sgn`` is :func:`~workbench.plants.smooth.sign` (width 1e-9 m³/s) and the root's argument is held
    above ``P_s/20`` by :func:`~workbench.plants.smooth.ramp` (width 1e5 Pa). The clearance ``c`` is
    left out of the inversion: the model's metering differs from it within ``|x_v| ≲ c`` and by the
    closed land's leak (≈ c/x_v), and the integral action removes what remains.

    Attributes
    ----------
    valve : FlapperNozzleValve
    piston_area : float
        A, m².
    volume : float
        V, oil volume of one side (chamber at mid-stroke plus line), m³.
    force_error_rate : float
        k, 1/s.
    integral_gain : float
        K_I, A/(N·s).
    """

    valve: FlapperNozzleValve
    piston_area: float
    volume: float
    force_error_rate: float
    integral_gain: float

    def current(self, error, integral, reference_rate, force, velocity):
        """Valve current (A) from e_F (N), ∫e_F (N·s), Ḟ_ref (N/s), F (N) and ẋ_p (m/s); floats or CasADi."""
        valve, area = self.valve, self.piston_area
        flow = (self.volume / (2 * valve.bulk_modulus * area) * (reference_rate + self.force_error_rate * error)
                + area * velocity)
        drop = valve.supply_pressure - smooth.sign(flow, 1e-9) * force / area
        drop = valve.supply_pressure / 20 + smooth.ramp(drop - valve.supply_pressure / 20, 1e5)
        spool = flow / (valve.discharge_coefficient * valve.port_width * (drop / valve.density) ** 0.5)
        return spool / valve.ideal_spool_gain + self.integral_gain * integral


def flow_inversion_law(servo: FlapperNozzleForceServo, start: OperatingPoint,
                       gains: tuple[float, float]) -> FlowInversionForceLaw:
    """The flow-inversion law on ``servo`` with V = V_0 + line volume and the PI's K_I.

    k is set so that at ``start`` the law's ∂i/∂e_F equals the PI's K_P: both loops then have the same
    linear feedback there, and what differs is the model-based part (Ḟ_ref, A·ẋ_p and the metering's
    pressure dependence).
    """
    line = servo.line
    unit = FlowInversionForceLaw(valve=servo.valve, piston_area=servo.piston_area,
                                 volume=servo.chamber_volume + line.capacitance * line.bulk_modulus,
                                 force_error_rate=1.0, integral_gain=gains[1])
    error = ca.SX.sym("e")
    held = float(servo.outputs(start.state, start.input)[0])
    slope = ca.Function("slope", [error], [ca.jacobian(unit.current(error, 0.0, 0.0, held, 0.0), error)])
    return replace(unit, force_error_rate=gains[0] / float(slope(0.0)))


def force_loop_response(servo: FlapperNozzleForceServo, start: OperatingPoint, law, reference: float,
                        duration: float = 0.3, samples: int = 301,
                        reference_time_constant: float | None = None) -> tuple[np.ndarray, np.ndarray]:
    """Nonlinear force loop from ``start`` to a force step ``reference`` (N), optionally first-order filtered.

    ``law(error, integral, reference_rate, force, velocity) -> current`` (A, as
    :meth:`FlowInversionForceLaw.current`) is offset by the holding current of ``start`` and
    smoothly clipped at ±30 mA (:func:`~workbench.plants.smooth.clip`, width 10 µA); no anti-windup.
    With ``reference_time_constant`` τ (s) the reference is ``r_f`` with ``τ·ṙ_f = reference − r_f``
    from the held force, and ``Ḟ_ref = ṙ_f``; else a step with ``Ḟ_ref = 0``.

    Returns the time grid (s) and rows ``force``, ``position``, ``spool_position``, ``current`` (A),
    ``reference`` (N).
    """
    held = float(servo.outputs(start.state, start.input)[0])
    scale = np.concatenate([servo.state_scale, [1e-2, 1e2]])
    x = ca.SX.sym("x", len(scale))
    plant_x, integral, filtered = x[:-2] * scale[:-2], x[-2] * scale[-2], x[-1] * scale[-1]
    rate = 0.0 if reference_time_constant is None else (reference - filtered) / reference_time_constant
    target = reference if reference_time_constant is None else filtered
    force = servo.function(plant_x, 0.0)[1][0]
    law_current = law(target - force, integral, rate, force, plant_x[-1])
    current = smooth.clip(start.input[0] + law_current, CURRENT_LIMIT, 1e-5)
    ode = ca.vertcat(servo.function(plant_x, current)[0], target - force, rate) / scale
    time = np.linspace(0.0, duration, samples)
    x0 = np.concatenate([start.state, [0.0, held]]) / scale
    states = integrate_ode(x, ode, x0, time) * scale[:, None]
    signals = ca.Function("signals", [x], [ca.vertcat(servo.function(plant_x, current)[1], current, target)])
    return time, np.asarray(signals(states / scale[:, None]))


def pi_force_response(servo: FlapperNozzleForceServo, start: OperatingPoint, gains: tuple[float, float],
                      reference: float, duration: float = 0.3, samples: int = 301,
                      reference_time_constant: float | None = None) -> tuple[np.ndarray, np.ndarray]:
    """:func:`force_loop_response` under PI, ``i = i_0 + K_P·e + K_I·∫e`` (gains A/N, A/(N·s))."""
    def law(error, integral, reference_rate, force, velocity):
        return gains[0] * error + gains[1] * integral
    return force_loop_response(servo, start, law, reference, duration, samples, reference_time_constant)


class ForceTest(NamedTuple):
    """The force servo of the PI tests (Table 1 valve with K_θ = 9.45 N·m/rad, lines, assumed pendulum).

    Attributes
    ----------
    servo : FlapperNozzleForceServo
    start : OperatingPoint
        Holding :data:`HOLDING_FORCE`.
    gains : tuple of float
        PI K_P (A/N), K_I (A/(N·s)) of :func:`pi_gains`.
    inversion : FlowInversionForceLaw
        :func:`flow_inversion_law` with those gains.
    """

    servo: FlapperNozzleForceServo
    start: OperatingPoint
    gains: tuple[float, float]
    inversion: FlowInversionForceLaw


@functools.cache
def force_test() -> ForceTest:
    """The :class:`ForceTest` (cached)."""
    servo = FlapperNozzleForceServo(valve=FlapperNozzleValve.table_1(ARMATURE_STIFFNESS_CORRECTED),
                                    line=LINE)
    start = holding_point(servo, HOLDING_FORCE)
    gains = pi_gains(force_plant(servo, start))
    return ForceTest(servo, start, gains, flow_inversion_law(servo, start, gains))


@functools.cache
def force_control_runs() -> dict[str, tuple[np.ndarray, np.ndarray]]:
    """The force tests of :func:`force_test` (cached), by name: PI on the 200 → 300 N step, and PI and the
    flow-inversion law on the filtered step (:func:`force_loop_response` outputs)."""
    test = force_test()
    return {
        "PI, step": pi_force_response(test.servo, test.start, test.gains, TARGET_FORCE),
        "PI, filtered step": pi_force_response(test.servo, test.start, test.gains, TARGET_FORCE,
                                               reference_time_constant=REFERENCE_TIME_CONSTANT),
        "flow inversion, filtered step": force_loop_response(test.servo, test.start, test.inversion.current,
                                                             TARGET_FORCE,
                                                             reference_time_constant=REFERENCE_TIME_CONSTANT),
    }


def tracking_measures(time: np.ndarray, outputs: np.ndarray) -> tuple[float, float]:
    """RMS force error (N) over the run and the last time (s) the force is outside ±1 % of the final target."""
    error = outputs[4] - outputs[0]
    outside = np.flatnonzero(np.abs(TARGET_FORCE - outputs[0]) > 0.01 * TARGET_FORCE)
    return float(np.sqrt(np.mean(error ** 2))), float(time[outside[-1] + 1] if outside.size else time[0])


def comparisons() -> list[Comparison]:
    stiff = FlapperNozzleValve.table_1(ARMATURE_STIFFNESS_CORRECTED)
    printed = FlapperNozzleValve.table_1(ARMATURE_STIFFNESS_AS_PRINTED)
    null = stiff.operating_point(0.0)
    point = stiff.operating_point(STEP_CURRENT)
    spool = float(stiff.outputs(point.state, point.input)[0])
    state = dict(zip(stiff.state_names, point.state))
    time, outputs = step_response(stiff)
    final = spool
    t_10, t_63, t_90, t_95 = (crossing_time(time, outputs[0], f * final) for f in (0.1, 0.632, 0.9, 0.95))
    fast_time, fast = step_response(printed, duration=0.05, samples=10001)
    frequency, peak_to_peak = limit_cycle(fast_time, fast[0])
    unstable = max(np.linalg.eigvals(printed.jacobians(printed.operating_point(STEP_CURRENT))[0]).real)
    speed, load = loaded_piston_speed(stiff, spool)
    ps = stiff.supply_pressure
    no_load_flow = float(stiff.port_flows(spool, ps / 2, ps / 2)[0])
    armature = math.sqrt(stiff.armature_feedback_stiffness / stiff.inertia)
    kinematic = f"the ideal x_v = K_t·i/(K_f·L_fb) = {stiff.ideal_spool_gain * STEP_CURRENT * 1e3:.4f} mm"
    line = LINE
    _, forces = force_control_runs()["PI, step"]
    beta = LINE.bulk_modulus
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
    ] + _flow_inversion_rows()


def _flow_inversion_rows() -> list[Comparison]:
    """The digest's §1.7 [R] model-based force law against PI on the filtered step (claims: nothing is printed)."""
    runs = force_control_runs()
    (pi_rms, pi_settled), (inversion_rms, inversion_settled) = (
        tracking_measures(*runs[name]) for name in ("PI, filtered step", "flow inversion, filtered step"))
    final = runs["flow inversion, filtered step"][1][0, -1]
    rate = force_test().inversion.force_error_rate
    return [
        Comparison.claim("§1.7 [R] flow inversion + K_I tracks the filtered 200 → 300 N step (1 % at 0.3 s)",
                         bool(abs(final - TARGET_FORCE) < 0.01 * TARGET_FORCE),
                         f"final force {final:.1f} N; k = {rate:.0f} 1/s matches the PI's K_P at the hold, "
                         "V = V_0 + A_pl·L_pl (Table 1), C_d = 0.61 (digest assumption)"),
        Comparison.claim("§1.7 [R] flow inversion tracks the filtered step with less RMS force error than PI",
                         inversion_rms < pi_rms,
                         f"RMS {inversion_rms:.2f} N against {pi_rms:.2f} N; inside ±1 % of 300 N after "
                         f"{1e3 * inversion_settled:.0f} ms against {1e3 * pi_settled:.0f} ms (τ = "
                         f"{1e3 * REFERENCE_TIME_CONSTANT:g} ms reference filter, assumed pendulum)"),
    ]


# -- figures ---------------------------------------------------------------------------------------------
def _step_figure():
    """Fig. 3: spool opening, piston velocity and position after the 30 mA step, both K_θ readings."""
    from workbench.report.figures import Curve, Panel, panels_figure
    spool, velocity, position = [], [], []
    for stiffness, name in ((ARMATURE_STIFFNESS_CORRECTED, "K_θ = 9.45 N·m/rad"),
                            (ARMATURE_STIFFNESS_AS_PRINTED, "K_θ = 9.45e-4 N·m/rad (as printed)")):
        valve = FlapperNozzleValve.table_1(stiffness)
        time, states = piston_step_response(valve)
        milliseconds = 1e3 * time
        spool.append(Curve(f"{name}, lines and cylinder", milliseconds, -1e3 * states[5]))
        velocity.append(Curve(name, milliseconds, states[-1]))
        position.append(Curve(name, milliseconds, 1e3 * (states[-2] - states[-2, 0])))
    stiff = FlapperNozzleValve.table_1(ARMATURE_STIFFNESS_CORRECTED)
    time, outputs = step_response(stiff)
    spool.append(Curve("K_θ = 9.45, valve alone, ports at P_s/2 (the rows' t_63)", 1e3 * time, 1e3 * outputs[0], "--"))
    point = stiff.operating_point(STEP_CURRENT)
    opening = float(stiff.outputs(point.state, point.input)[0])
    ends = [0.0, 1e3 * piston_step_response(stiff)[0][-1]]
    spool.append(Curve(f"steady opening {1e3 * opening:.4f} mm (digest 0.8214)", ends, [1e3 * opening] * 2, ":"))
    speed, _ = loaded_piston_speed(stiff, opening)
    velocity.append(Curve(f"steady speed with B and F_c, {speed:.3f} m/s (digest 0.928 from the ideal x_v)", ends,
                          [speed] * 2, ":"))
    return panels_figure([Panel("spool opening x_v [mm]", spool), Panel("piston velocity ẋ_p [m/s]", velocity),
                          Panel("piston travel x_p − x_p(0) [mm]", position)], "time t [ms]")


def _line_figure():
    """P_cyl/Q_valve with the piston blocked: the Table 1 line (model ladder and a fine one) and no line."""
    from workbench.report.figures import frequency_response_figure
    omega = np.logspace(2.0, 5.0, 1200)
    line = LINE
    responses = [(f"line, {line.segments} π segments (the servo model)", omega, line_pressure_response(line, omega)),
                 ("line, 40 π segments (≈ distributed)", omega,
                  line_pressure_response(replace(line, segments=40), omega)),
                 ("no line: chamber V_0 alone", omega, line_pressure_response(None, omega))]
    figure = frequency_response_figure(responses, "|P_cyl/Q_valve| [dB re 1 Pa·s/m³]")
    for axes in figure.axes:
        axes.axvline(2 * math.pi * line.quarter_wave_frequency, color="grey", ls=":", lw=1.0,
                     label=f"quarter wave c/(4L) = {line.quarter_wave_frequency:.0f} Hz")
    figure.axes[0].legend(loc="best", fontsize="small")
    return figure


def _force_figure():
    """Force, valve current and piston travel of the PI and flow-inversion force loops."""
    from workbench.report.figures import Curve, Panel, panels_figure
    force, current, travel = [], [], []
    for name, (time, outputs) in force_control_runs().items():
        milliseconds = 1e3 * time
        force.append(Curve(name, milliseconds, outputs[0]))
        current.append(Curve(name, milliseconds, 1e3 * outputs[3]))
        travel.append(Curve(name, milliseconds, 1e6 * (outputs[1] - outputs[1, 0])))
    time, outputs = force_control_runs()["PI, filtered step"]
    force.append(Curve(f"filtered reference (τ = {1e3 * REFERENCE_TIME_CONSTANT:g} ms)", 1e3 * time, outputs[4], ":"))
    force.append(Curve("step reference", [0.0, 0.0, 1e3 * time[-1]], [HOLDING_FORCE, TARGET_FORCE, TARGET_FORCE],
                       ":"))
    return panels_figure([Panel("rod force F = A·(p_A − p_B) [N]", force), Panel("valve current i [mA]", current),
                          Panel("piston travel x_p − x_p(0) [µm]", travel)], "time t [ms]")


def figures() -> list:
    return [
        ("Fig. 3, response to a 30 mA current step of the valve with the Table 1 lines and unloaded cylinder, "
         "both readings of the armature stiffness K_θ (as printed the pilot ends in a limit cycle); the valve "
         "alone with its ports at P_s/2 and the digest's steady values for comparison", _step_figure()),
        ("Table 1 transmission line (digest §1.5, lossless: no viscosity given): cylinder-chamber pressure per "
         "valve-port flow with the piston blocked, with and without the line", _line_figure()),
        ("PI force control of the cylinder driving the (assumed) pendulum, 200 → 300 N, against the digest's "
         "§1.7 flow-inversion law with the same linear gains at the hold (filtered reference)", _force_figure()),
    ]


if __name__ == "__main__":
    for comparison in comparisons():
        row = comparison.row()
        print(f"{row['quantity']:76s} {row['published']:10.4g} {row['computed']:10.4g} {'ok' if row['ok'] else 'NO'}")
