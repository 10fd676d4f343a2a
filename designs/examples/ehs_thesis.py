"""The EHS bachelor thesis ("Electro-Hydraulic Servo System", Palestine Polytechnic University), ch. 3.

Digest: ``../shared/reference/ehs_thesis.md``. Three models, every number computed from them:

* eq. (19) as printed, ``T(s) = K/(9s⁴ + 2010s³ + 2130s² + 2193s + 200)``, a plain LTI plant
  (input named ``current``, output ``position``; K absorbs the unstated amplifier, valve and
  transducer gains): its Routh–Hurwitz gain range (R2), its K = 10 loop (R3, Fig. 3.8) and a PID
  designed on it (R5; the thesis's Chapter 5 with its PID is missing);
* the thesis's own component chain, valve (16) times actuator (18) with Table 3.1, against (19);
* the physical plant from Table 3.1 (Merritt valve-controlled piston, digest §1.7 [R][C]) as a
  :class:`ValveControlledServo`, and with the Table 3.2 LuGre friction and the spring K_s as a
  :class:`~workbench.plants.ehs_thesis.LuGreServo` (digest §1.5).

Where the thesis is wrong the row is not ok and its note says why. Claims are rows with
``published = 1`` (the thesis asserts it) and ``computed`` 1 if the model confirms it, else 0.
Run ``workbench reproduce ehs_thesis`` or ``python designs/examples/ehs_thesis.py``.
"""

from __future__ import annotations

import functools
import math
from dataclasses import replace

import control
import numpy as np

from workbench.analysis import LoopAnalysis, analyse_loop, analyse_plant_loop, gain_margin, static_gain
from workbench.analysis.references import Step
from workbench.analysis.simulation import simulate
from workbench.controllers import PID, ServoController
from workbench.plants import (
    Fluid,
    FourWayValve,
    MassLoad,
    SecondOrderValve,
    SymmetricCylinder,
    ValveControlledServo,
)
from workbench.plants.ehs_thesis import LuGreFriction, LuGreServo
from workbench.reproduction import Comparison
from workbench.specs import GainMarginSpec, PhaseMarginSpec
from workbench.tuning import CasadiTuner, Objective, Scenario, TuningProblem, rydberg_proportional
from workbench.tuning.rules import ZIEGLER_NICHOLS

# Table 3.1 (digest §2.1) in SI, with the printed unit typos corrected: K_s in N/m ("Nm"), L_c in H ("A")
MASS, DAMPING, SPRING = 9.0, 2000.0, 10.0                  # M_p kg, B_s N·s/m, K_s N/m
TOTAL_DISPLACEMENT, AREA = 0.1, 654e-6                       # X_s m (full or half stroke: ambiguous), A_p m²
VALVE_DAMPING, VALVE_FREQUENCY = 0.48, 534.0                 # ζ_v, ω_v rad/s
COIL_RESISTANCE, COIL_INDUCTANCE = 100.0, 0.02               # R_c Ω, L_c H
VALVE_COEFFICIENT = 2.38e-5                                  # K of Q = K·x_v·√ΔP, m^(5/2)/kg^(1/2)
BULK_MODULUS, SUPPLY = 1.4e9, 2.1e7                          # β Pa, P_s Pa (P_R = 0)

# Table 3.2 (digest §2.2)
FRICTION = LuGreFriction(bristle_stiffness=5.77e6, bristle_damping=2.28e4, coulomb_friction=370.0,
                         stribeck_friction=217.0, stribeck_velocity=0.032, viscous_friction=2318.0)

# eq. (19), the denominator of the open-loop plant T(s) = K/den(s)
DENOMINATOR = (9.0, 2010.0, 2130.0, 2193.0, 200.0)
STATED_RANGE = (0.0, 50.0)                                   # R2: "0 < K < 50"
FIGURE_3_8_GAIN = 10.0                                       # R3
# the reading that reproduces (19) from the chain (16)·(18): the valve with ω_v = 1 rad/s and a 200 N/m spring
READING_VALVE_FREQUENCY, READING_SPRING = 1.0, 200.0

# Not in the thesis. The rig valve's type code (4WSE2ED 10-51/30…, digest §2.3 [R]: 30 L/min at 70 bar) sizes
# the spool stroke and so only the flow saturation (with Table 3.1's K that takes x_vN = 11 mm, far more than a
# servo spool moves: K belongs to a much smaller valve); the rated current only scales the input. The thesis
# neglects leakage: a tiny null coefficient fixes the null pressures and changes ζ_h by 2e-5.
RATED_FLOW, RATED_DROP, RATED_CURRENT, CENTRE_LEAKAGE = 30 / 60000, 70e5, 0.01, 1e-15


# -- eq. (19) and the component chain -----------------------------------------------------------------
def thesis_plant() -> control.StateSpace:
    """T(s) of eq. (19) with K = 1."""
    return control.ss(control.tf([1.0], list(DENOMINATOR)), inputs=["current"], outputs=["position"])


def component_chain(valve_frequency: float = VALVE_FREQUENCY, spring: float = SPRING) -> np.ndarray:
    """Denominator of valve (16) × actuator (18), ``(s²/ω_v² + 2ζ_v s/ω_v + 1)(M_p s² + B_s s + K_s)``,
    scaled by ω_v² so that it leads with M_p like (19); the amplifier (15) and transducer are gains."""
    valve = np.array([1.0, 2 * VALVE_DAMPING * valve_frequency, valve_frequency ** 2])
    return np.polymul(valve, [MASS, DAMPING, spring])


def chain_reading_of_19() -> dict[str, float]:
    """Read (19) as the component chain: ω_v, ζ_v from its complex pole pair, B_s and K_s from its real poles."""
    poles = thesis_plant().poles()
    pair = poles[np.argmax(poles.imag)]
    real = np.sort(poles[np.abs(poles.imag) < 1e-9].real)
    return {"omega_v": float(abs(pair)), "zeta_v": float(-pair.real / abs(pair)),
            "B_s": float(-DENOMINATOR[0] * real.sum()), "K_s": float(DENOMINATOR[0] * real.prod())}


def routh_gain_limits(denominator=DENOMINATOR) -> tuple[float, float, float]:
    """Routh–Hurwitz of ``den(s) + K`` for a quartic ``a4 s⁴ + a3 s³ + a2 s² + a1 s + a0``.

    Rows: ``s⁴: a4, a2, a0+K``; ``s³: a3, a1``; ``s²: b1 = (a3·a2 − a4·a1)/a3, a0+K``;
    ``s¹: c1 = (b1·a1 − a3·(a0+K))/b1``; ``s⁰: a0+K``. With a4…a1 and b1 positive the first
    column is positive for ``−a0 < K < b1·a1/a3 − a0``; at the upper limit the s² row gives the
    auxiliary polynomial ``b1·s² + a0 + K`` with roots ``±jω_u``.

    Returns
    -------
    (K_low, K_high, ω_u) : the open interval of stable gains and the oscillation frequency at K_high, rad/s.
    """
    a4, a3, a2, a1, a0 = denominator
    b1 = (a3 * a2 - a4 * a1) / a3
    if min(a4, a3, a2, a1, b1) <= 0:
        raise ValueError(f"den(s) = {denominator} is not Routh-stable for any K")
    high = b1 * a1 / a3 - a0
    return -a0, high, math.sqrt((a0 + high) / b1)


def proportional_loop(gain: float) -> control.StateSpace:
    """Unity negative feedback around K·T(s) (Fig. 3.7)."""
    return control.feedback(gain * thesis_plant(), 1)


def ziegler_nichols_pid() -> ServoController:
    """Closed-loop Ziegler–Nichols PID on (19) from its certified ultimate gain and period (R5)."""
    margin = gain_margin(thesis_plant())
    ultimate_gain, period = margin.value, 2 * math.pi / margin.frequency
    proportional, integral, derivative = ZIEGLER_NICHOLS["PID"]
    kp = proportional * ultimate_gain
    return ServoController(pid=PID(kp=kp, ki=kp / (integral * period), kd=kp * derivative * period,
                                   derivative_filter_time=derivative * period / 10))


@functools.cache
def tuned_pid() -> ServoController:
    """PID on (19) by the CasADi tuner: least step-tracking error with A_m ≥ 6 dB and φ_m ≥ 45°."""
    start = ServoController(pid=PID(kp=100.0, ki=10.0, kd=100.0, derivative_filter_time=0.05,
                                    bounds={"kp": (1.0, 5e3), "ki": (0.1, 5e3), "kd": (1.0, 5e3)}))
    problem = TuningProblem(controller=start, scenarios=(Scenario(name="eq. (19)", plant=thesis_plant()),),
                            specs=(GainMarginSpec(limit=6.0), PhaseMarginSpec(limit=45.0)),
                            objective=Objective(kind="tracking_error", horizon=20.0))
    result = CasadiTuner().tune(problem)
    if not result.success:
        raise RuntimeError(f"PID tuning on eq. (19) failed: {result.message}")
    return start.with_values(result.values)


def pid_designs() -> dict[str, LoopAnalysis]:
    """Certified loops of the PID designs on (19), by name."""
    return {name: analyse_plant_loop(thesis_plant(), controller)
            for name, controller in (("ziegler_nichols", ziegler_nichols_pid()), ("casadi_tuner", tuned_pid()))}


# -- the physical plant of Table 3.1 --------------------------------------------------------------------
def physical_servo(stroke: float = TOTAL_DISPLACEMENT) -> ValveControlledServo:
    """Table 3.1 as a valve-controlled symmetric cylinder (eqs. 5, 7–11, 13; spring and friction left out).

    ``stroke = X_s`` is the digest's reading (V_t = A_p·X_s); ``2·X_s`` makes eqs. (9)/(10) hold
    with x_s the half stroke. The valve's edge coefficient is ``K·x_vN`` (eq. 6).
    """
    spool_stroke = RATED_FLOW / (VALVE_COEFFICIENT * math.sqrt(RATED_DROP / 2))
    valve = FourWayValve(rated_flow=RATED_FLOW, rated_current=RATED_CURRENT, rated_pressure_drop=RATED_DROP,
                         spool_stroke=spool_stroke, centre_leakage=CENTRE_LEAKAGE,
                         dynamics=SecondOrderValve(natural_frequency=VALVE_FREQUENCY, damping=VALVE_DAMPING))
    return ValveControlledServo(valve=valve, actuator=SymmetricCylinder(piston_area=AREA, stroke=stroke),
                                load=MassLoad(mass=MASS, viscous_damping=DAMPING),
                                fluid=Fluid(bulk_modulus=BULK_MODULUS), supply_pressure=SUPPLY)


def friction_plant(friction: LuGreFriction = FRICTION) -> LuGreServo:
    """The nonlinear two-chamber model with the spring K_s and the Table 3.2 LuGre friction (eq. 13)."""
    return LuGreServo(servo=physical_servo(), friction=friction, spring_stiffness=SPRING)


def presliding_mode(friction: LuGreFriction = FRICTION) -> tuple[float, float]:
    """ω_n and ζ of the mass on the bristles (pressures frozen), from the plant's exact Jacobians at rest."""
    plant = friction_plant(friction)
    point = plant.operating_point(position=TOTAL_DISPLACEMENT / 2)
    a, _, c, _ = plant.jacobians(point)
    v, z = plant.state_names.index("velocity"), plant.state_names.index("bristle_deflection")
    force = c[plant.output_names.index("friction_force")]
    mode = np.array([[-force[v] / MASS, -force[z] / MASS], [a[z, v], a[z, z]]])
    omega = math.sqrt(np.linalg.det(mode))
    return omega, -np.trace(mode) / (2 * omega)


def steady_sliding(velocity: float) -> dict[str, float]:
    """Outputs of the friction plant in steady motion at ``velocity`` through mid-stroke."""
    plant = friction_plant()
    point = plant.operating_point(position=TOTAL_DISPLACEMENT / 2, velocity=velocity)
    return dict(zip(plant.output_names, plant.outputs(point.state, point.input)))


CREEP_VELOCITY, SLIDING_VELOCITIES = 1e-4, (0.3, 0.4)  # m/s: steady points that measure Table 3.2


def _eq19_rows() -> list[Comparison]:
    """R1: (19) against the component chain (16)·(18) with Table 3.1, and the reading that reproduces it."""
    rows = [Comparison(f"R1 eq. (19): s^{power} coefficient vs chain (16)·(18), Table 3.1 as printed", published,
                       computed, tolerance=0.002,
                       note=f"(19) is not the chain of its own component models with Table 3.1 "
                            f"(ω_v = {VALVE_FREQUENCY:g} rad/s, K_s = {SPRING:g} N/m); see the "
                            f"ω_v = {READING_VALVE_FREQUENCY:g}, K_s = {READING_SPRING:g} reading")
            for power, published, computed in zip((3, 2, 1, 0), DENOMINATOR[1:], component_chain()[1:])]
    reread = component_chain(READING_VALVE_FREQUENCY, READING_SPRING)
    rows += [Comparison(f"R1 eq. (19): s^{power} coefficient vs chain with ω_v = {READING_VALVE_FREQUENCY:g} rad/s, "
                        f"K_s = {READING_SPRING:g} N/m", published, computed, tolerance=0.002,
                        note="(19) is this chain to the printed digits (Table 3.1's ζ_v, M_p, B_s)")
             for power, published, computed in zip((3, 2, 1, 0), DENOMINATOR[1:], reread[1:])]
    reading = chain_reading_of_19()
    return rows + [
        Comparison("R1 eq. (19) complex poles: ζ_v (Table 3.1)", VALVE_DAMPING, reading["zeta_v"], tolerance=0.002),
        Comparison("R1 eq. (19) real poles: B_s = −M_p·(p3 + p4) (Table 3.1)", DAMPING, reading["B_s"],
                   "N*s/m", tolerance=0.002, note="the printed coefficients are rounded"),
        Comparison("R1 eq. (19) complex poles: ω_v (Table 3.1)", VALVE_FREQUENCY, reading["omega_v"], "rad/s",
                   note=f"(19)'s valve factor has ω_v = {reading['omega_v']:.4f} rad/s: the thesis dropped "
                        f"ω_v = {VALVE_FREQUENCY:g} rad/s (s²/ω_v² + 2ζs/ω_v + 1 evaluated with ω_v = 1)"),
        Comparison("R1 eq. (19) real poles: K_s = M_p·p3·p4 (Table 3.1)", SPRING, reading["K_s"], "N/m",
                   note=f"(19)'s constant term needs K_s = {reading['K_s']:.1f} N/m, not Table 3.1's {SPRING:g}; "
                        "(19) also has no hydraulic compliance and no integrator, so it is not the "
                        "valve-controlled piston"),
    ]


def _stability_rows() -> list[Comparison]:
    """R2 (Routh–Hurwitz range, checked by the exact gain margin) and R3 (the K = 10 loop of Fig. 3.8)."""
    low, high, _ = routh_gain_limits()
    loop = proportional_loop(FIGURE_3_8_GAIN)
    error = 1.0 - static_gain(loop)
    servo = physical_servo()
    p_loop = analyse_loop(servo, rydberg_proportional(servo).controller, servo.operating_point(TOTAL_DISPLACEMENT / 2))
    physical_error = 1.0 - static_gain(p_loop.loop.channel("position", "reference"))
    return [
        Comparison("R2 Routh–Hurwitz: upper stable gain", STATED_RANGE[1], high,
                   note=f"the s¹ row gives K < b1·a1/a3 − a0 = {high:.1f} (gain margin of T: "
                        f"{gain_margin(thesis_plant()).value:.1f}); the thesis's 50 is "
                        f"{high / STATED_RANGE[1]:.0f} times too small"),
        Comparison("R2 Routh–Hurwitz: lower stable gain", STATED_RANGE[0], low,
                   note=f"the s⁰ row gives K > −a0 = {low:g}; the thesis's 0 is the restriction to positive "
                        "(negative-feedback) gain, not the Routh limit"),
        Comparison.claim("R2 claim: every K in (0, 50) is stable", low <= STATED_RANGE[0] and STATED_RANGE[1] <= high,
               f"true, but only a small part of the stable range ({low:g}, {high:.1f})"),
        Comparison.claim("R3 claim (Fig. 3.8): K = 10 gives a large steady-state error", error > 0.5,
               f"holds for (19): type 0, e_ss = 200/(200 + K) = {error:.3f} of the step"),
        Comparison.claim("R3 claim (abstract): the uncontrolled system is unstable",
               not np.all(loop.poles().real < 0) or not np.all(thesis_plant().poles().real < 0),
               f"wrong: (19) and its K = 10 loop have all poles in the left half-plane (slowest "
               f"{loop.poles().real.max():.3f} 1/s)"),
        Comparison.claim("R3 claim on the Table 3.1 plant: P control leaves a large steady-state error", physical_error > 0.5,
               f"wrong for the physical plant: the valve-controlled piston integrates, e_ss = {physical_error:.1e}; "
               "the error in Fig. 3.8 is an artefact of (19)'s finite DC gain 1/200"),
    ]


def _physical_rows() -> list[Comparison]:
    """The coil (digest §1.1) and the Merritt linearization of the Table 3.1 plant (§1.7 [R][C], §2.2)."""
    servo = physical_servo()
    characteristics = servo.characteristics(servo.operating_point(TOTAL_DISPLACEMENT / 2))
    null = servo.valve.null_coefficients(SUPPLY)
    half_stroke = physical_servo(2 * TOTAL_DISPLACEMENT)
    coil_corner = float(-control.tf([1.0], [COIL_INDUCTANCE, COIL_RESISTANCE]).poles()[0].real)
    return [
        Comparison("§1.1 coil corner R_c/L_c of eq. (1)", 5000.0, coil_corner, "rad/s", tolerance=1e-9),
        Comparison.claim("§1.1 claim (15): the coil/amplifier is a constant gain", coil_corner > 5 * VALVE_FREQUENCY,
               f"holds by its time constant (corner {coil_corner / VALVE_FREQUENCY:.1f} × ω_v, more than the "
               "usual 5), not by 'L_f ≪ R_f' (mismatched units)"),
        Comparison("§1.7 K_q = K·√(P_s/2)", 0.0771, null.K_q, "m^2/s", tolerance=0.001),
        Comparison("§1.7 K_q/A_p", 117.9, null.K_q / AREA, "1/s", tolerance=0.001),
        Comparison("§1.7 k_h = 4βA_p²/V_t (V_t = A_p·X_s)", 3.66e7, characteristics.K_h, "N/m", tolerance=0.002),
        Comparison("§1.7 ω_h (X_s = full stroke)", 2017.0, characteristics.omega_h, "rad/s", tolerance=0.001),
        Comparison("§1.7 ζ_h from B_s only", 0.055, characteristics.delta_h, tolerance=0.005),
        Comparison("§1.7 ω_h (X_s = half stroke, as eqs. (9)/(10) read)", 2017.0,
                   half_stroke.characteristics(half_stroke.operating_point(TOTAL_DISPLACEMENT)).omega_h, "rad/s",
                   note="the digest's 2017 takes X_s = 0.1 m as the full stroke; with x_s the half stroke "
                        "(eqs. 9/10) V_t doubles and ω_h falls by √2 — Table 3.1 is ambiguous, both computed"),
        Comparison("§2.2 maximum actuator force A_p·P_s", 13.73e3, servo.load_force_range[1], "N", tolerance=0.001),
    ]


def _friction_rows() -> list[Comparison]:
    """Table 3.2 measured on the nonlinear model in steady sliding, and its pre-sliding mode (digest §2.2 [C])."""
    creep = steady_sliding(CREEP_VELOCITY)
    fast, faster = (steady_sliding(v)["friction_force"] for v in SLIDING_VELOCITIES)
    slope = (faster - fast) / (SLIDING_VELOCITIES[1] - SLIDING_VELOCITIES[0])
    omega, zeta = presliding_mode()
    return [
        Comparison("Table 3.2 α₂ from steady sliding at 0.3 and 0.4 m/s", 2318.0, slope, "N*s/m", tolerance=1e-4),
        Comparison("Table 3.2 α₀ from steady sliding (intercept)", 370.0, fast - slope * SLIDING_VELOCITIES[0], "N",
                   tolerance=1e-4),
        Comparison("§2.2 breakaway force α₀ + α₁ (steady creep at 0.1 mm/s, less α₂·v)", 587.0,
                   creep["friction_force"] - slope * CREEP_VELOCITY, "N", tolerance=0.001),
        Comparison("§2.2 breakaway load pressure (steady creep at 0.1 mm/s)", 0.898e6, creep["load_pressure"], "Pa",
                   tolerance=0.001,
                   note=f"includes B_s·v + α₂·v = {(DAMPING + slope) * CREEP_VELOCITY:.2f} N at the creep speed"),
        Comparison("§2.2 pre-sliding natural frequency √(σ₀/M_p)", 800.7, omega, "rad/s", tolerance=0.001),
        Comparison("§2.2 pre-sliding damping σ₁/(2√(σ₀M_p)), bristle damping only", 1.58,
                   presliding_mode(replace(FRICTION, viscous_friction=0.0))[1], tolerance=0.002),
        Comparison("§2.2 pre-sliding damping with the model's viscous α₂", 1.58, zeta,
                   note="the digest counts σ₁ only; in F_f = σ₀z + σ₁ż + α₂v the viscous α₂ also damps "
                        f"the pre-sliding mode: (σ₁ + α₂)/(2√(σ₀M_p)) = {zeta:.3f}"),
    ]


def comparisons() -> list[Comparison]:
    return _eq19_rows() + _stability_rows() + _physical_rows() + _friction_rows()


# -- figures ---------------------------------------------------------------------------------------------
PHYSICAL_STEP, PHYSICAL_START = 1e-3, TOTAL_DISPLACEMENT / 2    # m: the Table 3.1 plant's test step about mid-stroke


def physical_step_responses(duration: float = 0.05) -> dict[str, tuple[np.ndarray, np.ndarray]]:
    """Normalised 1 mm steps of the Table 3.1 plant under the Rydberg P gain (row R3): time (s), Δx/Δx_ref.

    Keys: the linearization at mid-stroke, the nonlinear two-chamber model and that model with the
    LuGre friction and the spring K_s (:func:`friction_plant`).
    """
    servo = physical_servo()
    controller = rydberg_proportional(servo).controller
    time = np.linspace(0.0, duration, 501)
    linear = analyse_loop(servo, controller, servo.operating_point(PHYSICAL_START)).loop.channel("position",
                                                                                                "reference")
    responses = {"linearized two-chamber model": (time, control.step_response(linear, time).y[0, 0])}
    for name, plant in (("nonlinear two-chamber model", servo),
                        ("nonlinear, LuGre friction and K_s", friction_plant())):
        run = simulate(plant, controller, Step(PHYSICAL_STEP, initial=PHYSICAL_START), duration,
                       output_interval=duration / 500)
        responses[name] = (run.time, (run.output("position") - PHYSICAL_START) / PHYSICAL_STEP)
    return responses


def _k10_figure():
    """Fig. 3.8 on (19) (left) and the Table 3.1 plant's P loop (right); normalised steps."""
    from matplotlib.figure import Figure
    figure = Figure(figsize=(10.0, 4.2), layout="constrained")
    thesis, physical = figure.subplots(1, 2)
    time = np.linspace(0.0, 60.0, 601)
    thesis.plot(time, control.step_response(proportional_loop(FIGURE_3_8_GAIN), time).y[0, 0],
                label="eq. (19), unity feedback, K = 10")
    final = FIGURE_3_8_GAIN / (DENOMINATOR[-1] + FIGURE_3_8_GAIN)
    thesis.axhline(final, color="tab:red", ls="--", lw=1.0, label=f"final value K/(200 + K) = {final:.3f}")
    thesis.axhline(1.0, color="grey", ls=":", lw=1.0, label="reference")
    thesis.set_xlabel("time t [s]")
    thesis.set_ylabel("position per unit step x/r [–]")
    for name, (t, y) in physical_step_responses().items():
        physical.plot(1e3 * t, y, "--" if name.startswith("linearized") else "-", label=name)
    physical.axhline(1.0, color="grey", ls=":", lw=1.0, label="reference")
    physical.set_xlabel("time t [ms]")
    physical.set_ylabel("position per step Δx/Δx_ref [–]")
    for axes in (thesis, physical):
        axes.grid(True, lw=0.3)
        axes.legend(loc="best", fontsize="small")
    return figure


def _pid_figure():
    """Unit steps of the PID designs on (19): position and plant input, with the K = 10 loop for contrast."""
    from workbench.report.figures import Curve, Panel, panels_figure
    time = np.linspace(0.0, 30.0, 1501)
    positions = [Curve("P, K = 10 (Fig. 3.8)", time,
                       control.step_response(proportional_loop(FIGURE_3_8_GAIN), time).y[0, 0], ":")]
    inputs = []
    labels = {"ziegler_nichols": "Ziegler–Nichols PID",
              "casadi_tuner": "CasADi-tuned PID (A_m ≥ 6 dB, φ_m ≥ 45°)"}
    for key, analysis in pid_designs().items():
        name = labels[key]
        positions.append(Curve(name, time, control.step_response(
            analysis.loop.channel("position", "reference"), time).y[0, 0]))
        inputs.append(Curve(name, time, control.step_response(
            analysis.loop.channel("current", "reference"), time).y[0, 0]))
    return panels_figure([Panel("position per unit step x/r [–]", positions),
                          Panel("plant input u of eq. (19) per unit step [–]", inputs)], "time t [s]")


def _stability_figure():
    """Largest closed-loop pole real part of den(s) + K over K, with the stated and the Routh ranges."""
    from workbench.report.figures import Curve, Panel, panels_figure
    low, high, _ = routh_gain_limits()
    gains = np.linspace(1.5 * low, 1.2 * high, 1201)
    slowest = [np.roots([*DENOMINATOR[:-1], DENOMINATOR[-1] + gain]).real.max() for gain in gains]
    figure = panels_figure([Panel("largest closed-loop pole real part [1/s]", [
        Curve("den(s) + K = 0, eq. (19)", gains, slowest),
        Curve("K = 10 (Fig. 3.8)", [FIGURE_3_8_GAIN], [np.roots(
            [*DENOMINATOR[:-1], DENOMINATOR[-1] + FIGURE_3_8_GAIN]).real.max()], "o")])], "proportional gain K [–]")
    axes = figure.axes[0]
    axes.axhline(0.0, color="grey", lw=0.8)
    axes.axvspan(*STATED_RANGE, color="tab:orange", alpha=0.35, label="thesis: 0 < K < 50")
    axes.axvspan(low, high, color="tab:green", alpha=0.1, label=f"model (Routh): {low:g} < K < {high:.1f}")
    axes.legend(loc="best", fontsize="small")
    return figure


def figures() -> list:
    return [
        ("K = 10 response: Fig. 3.8, unity feedback around eq. (19) with its final value (the thesis states no "
         "numbers for it), and the Table 3.1 two-chamber model (linearized, nonlinear, nonlinear with LuGre "
         "friction) under the Rydberg P gain of row R3 (K has no unit on that plant): it integrates, no "
         "steady-state error", _k10_figure()),
        ("Unit-step responses of the workbench PID designs on eq. (19) (Ziegler–Nichols from the ultimate gain, "
         "CasADi-tuned) against the thesis's K = 10", _pid_figure()),
        ("Proportional stability range of eq. (19): the largest closed-loop pole real part against K, the "
         "thesis's stated 0 < K < 50 and the model's Routh–Hurwitz range", _stability_figure()),
    ]

if __name__ == "__main__":
    for comparison in comparisons():
        row = comparison.row()
        print(f"{row['quantity']:78s} {row['published']:10.4g} {row['computed']:10.4g} {'ok' if row['ok'] else 'NO'}")
    info = control.step_info(proportional_loop(FIGURE_3_8_GAIN))
    print("K = 10 step:", {key: round(value, 4) for key, value in info.items()})
    for name, analysis in pid_designs().items():
        print(name, analysis)
