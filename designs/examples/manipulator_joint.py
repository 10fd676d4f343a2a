"""The n-DOF manipulator chapter: one valve-controlled joint, open loop and under the workbench's PID.

Digest: ``../shared/reference/manipulator_bsmc.md``. The chapter (thesis ch. 3 §3.3.2) gives the joint
model (3.8)–(3.15) but **no numbers at all** (digest §0, §2), so no row here has a printed value to
match: the rows check the chapter's structural statements and the digest's reconstructed §1.6 forms on
the model (``Comparison.claim``). The numbers of digest §3 are BSMC results on an illustrative plant
(EHS thesis Table 3.1 plus stated assumptions); they are not comparable with a PID and are not rows.
The joint is that illustrative plant, :class:`ValveControlledServo` with the chapter's valve dynamics
(:class:`~workbench.plants.manipulator_joint.HystereticSecondOrderValve`); the valve input ``u`` is the
workbench's "current" input in volts (rated at ``U_MAX``, ``x_sv = K_v·u``).

Run ``workbench reproduce manipulator_joint`` or ``python designs/examples/manipulator_joint.py``.
"""

from __future__ import annotations

import functools
import math
from dataclasses import replace

import casadi as ca
import numpy as np

from workbench.analysis import analyse_plant_loop
from workbench.analysis.references import Sine
from workbench.analysis.simulation import TimeResponse, simulate
from workbench.controllers import PID, ServoController
from workbench.plants import (
    AsymmetricCylinder, Fluid, FourWayValve, MassLoad, StaticValve, SymmetricCylinder, ValveControlledServo,
)
from workbench.plants.manipulator_joint import HystereticSecondOrderValve, SweptRotaryActuator, load_force_dynamics
from workbench.reproduction import Comparison
from workbench.specs import GainMarginSpec, PhaseMarginSpec
from workbench.tuning import CasadiTuner, Scenario, TuningProblem

# digest §3: the illustrative plant (EHS thesis Table 3.1 and the digest's assumptions)
MASS, DAMPING, AREA = 9.0, 2000.0, 654e-6       # m kg, B N·s/m, A m²
BULK_MODULUS, SUPPLY = 1.4e9, 21e6              # β Pa, P_s Pa
VALVE_COEFFICIENT = 2.38e-5                     # K = k_q of Q = K·x_v·√Δp, m³/(s·m·√Pa)
STROKE = 0.1                                    # m, so that V_t = A·0.1 m
LEAKAGE = 1e-12                                 # C_tl, m³/(s·Pa)
K_V, U_MAX = 1e-4, 10.0                         # valve gain m/V, |u| ≤ 10 V
REFERENCE = Sine(amplitude=0.02, frequency=math.pi, offset=STROKE / 2)  # 0.02·sin(πt) m about mid-stroke

# Not in the chapter or the digest: each value is an assumption, stated once here.
VALVE_FREQUENCY, VALVE_DAMPING = 600.0, 0.7     # ω_sv rad/s, ζ_sv
HYSTERESIS = 0.01 * VALVE_FREQUENCY**2          # f̂ = f_sv/x_sv,N, 1/s²: holds the spool ±1 % of stroke off a still command
MAX_RATE, MAX_ACCELERATION = 200.0, 0.5 * VALVE_FREQUENCY**2  # (3.15) in rated strokes per s and s²
# width of the smooth sign(ẋ_sv): at rest the hysteresis term linearizes to f̂/width, here equal to the
# valve's own 2ζω (the small-signal damping doubles); a narrower width makes a sticky, slow small-signal valve
RATE_WIDTH = HYSTERESIS / (2 * VALVE_DAMPING * VALVE_FREQUENCY)
CENTRE_LEAKAGE = 1e-15                          # m⁵/(N·s): fixes the null pressures, not in (3.11)–(3.12)
RATED_DROP = 70e5                               # Pa, the drop the valve's rated flow refers to
# model against a closed form: the valve's smooth √ (0.1 bar width) leaves ~1e-6 relative on ẋ₃
FORM_TOLERANCE = 1e-5
STEP_VOLTAGE, STEP_DURATION = 2.0, 0.05         # open-loop valve step, V and s
TRACKING_DURATION = 4.0                         # s
MARGINS = (6.0, 45.0)                           # dB, deg
# an illustrative rotary joint (A_r, V⁰, J, B_r), only for the rotary rows
ROTARY = dict(displacement=2e-5, chamber_volume=5e-5, inertia=0.5, damping=5.0)


def valve(dynamics=None, centre_leakage: float = CENTRE_LEAKAGE) -> FourWayValve:
    """The servo valve: ``Q = K·x_sv·√Δp`` per edge with ``x_sv = K_v·u`` and ``|u| ≤ U_MAX``."""
    stroke = K_V * U_MAX
    dynamics = dynamics or HystereticSecondOrderValve(
        natural_frequency=VALVE_FREQUENCY, damping=VALVE_DAMPING, hysteresis=HYSTERESIS, max_rate=MAX_RATE,
        max_acceleration=MAX_ACCELERATION, rate_width=RATE_WIDTH)
    return FourWayValve(rated_flow=VALVE_COEFFICIENT * stroke * math.sqrt(RATED_DROP / 2), rated_current=U_MAX,
                        rated_pressure_drop=RATED_DROP, spool_stroke=stroke, centre_leakage=centre_leakage,
                        dynamics=dynamics)


def cylinder_joint(**valve_options) -> ValveControlledServo:
    """The digest-§3 joint: symmetric cylinder, mass and viscous friction, the chapter's valve."""
    return ValveControlledServo(
        valve=valve(**valve_options),
        actuator=SymmetricCylinder(piston_area=AREA, stroke=STROKE, internal_leakage=LEAKAGE),
        load=MassLoad(mass=MASS, viscous_damping=DAMPING), fluid=Fluid(bulk_modulus=BULK_MODULUS),
        supply_pressure=SUPPLY)


def rotary_joint(**valve_options) -> ValveControlledServo:
    """A rotary joint with swept chamber volumes V⁰ ± A_r·q (illustrative numbers, :data:`ROTARY`)."""
    actuator = SweptRotaryActuator(displacement=ROTARY["displacement"], chamber_volume=ROTARY["chamber_volume"],
                                   angle_range=(-1.5, 1.5), internal_leakage=LEAKAGE)
    return ValveControlledServo(
        valve=valve(**valve_options), actuator=actuator,
        load=MassLoad(mass=ROTARY["inertia"], viscous_damping=ROTARY["damping"]),
        fluid=Fluid(bulk_modulus=BULK_MODULUS), supply_pressure=SUPPLY)


def _moving_state(servo: ValveControlledServo, position: float) -> np.ndarray:
    """A state with both chambers away from P_t and P_s and the joint moving (spool states dropped)."""
    return np.array([position, 0.3 * servo.state_scale[1], 0.6 * SUPPLY, 0.3 * SUPPLY])


def section_1_6_error(servo: ValveControlledServo, position: float, voltage: float) -> float:
    """Relative difference between d/dt(A₁P₁ − A₂P₂) of the model (static valve, no centre leakage) and
    f₃ + g₃·u of digest §1.6."""
    static = replace(servo, valve=valve(StaticValve(), centre_leakage=0.0))
    state = _moving_state(static, position)
    rates = static.derivatives(state, [voltage, 0.0])
    area_a, area_b = static.actuator.displacements
    model = area_a * rates[2] - area_b * rates[3]
    form = load_force_dynamics(static, state, voltage)
    return abs(form.f3 + form.g3 * voltage - model) / abs(model)


def g3_positive_on_grid(servo: ValveControlledServo, count: int = 9) -> bool:
    """g₃ > 0 on both branches of sgn u for all P_t < P₁, P₂ < P_s on a grid (digest §1.6)."""
    pressures = np.linspace(0.0, SUPPLY, count + 2)[1:-1]
    return all(load_force_dynamics(servo, [STROKE / 2, 0.0, pa, pb], sign).g3 > 0
               for pa in pressures for pb in pressures for sign in (1.0, -1.0))


def classic_form_error(voltage: float, halved: bool) -> float:
    """Relative difference between the model's Ṗ_L at mid-stroke, matched pressures P₁,₂ = (P_s ± P_L)/2
    (static valve, no centre leakage), and the classic (4β/V_t)[−A ẋ − C_tl P_L + k_q K_v u √(P_s − sgn(u) P_L)]
    of digest §1.6, with the root's argument halved (the textbook form) or as printed."""
    servo = cylinder_joint(dynamics=StaticValve(), centre_leakage=0.0)
    load_pressure, velocity = 0.2 * SUPPLY, 0.05
    state = [STROKE / 2, velocity, (SUPPLY + load_pressure) / 2, (SUPPLY - load_pressure) / 2]
    rates = servo.derivatives(state, [voltage, 0.0])
    drop = (SUPPLY - math.copysign(1.0, voltage) * load_pressure) / (2.0 if halved else 1.0)
    flow = VALVE_COEFFICIENT * K_V * voltage * math.sqrt(drop)
    total_volume = servo.actuator.total_volume
    classic = 4 * BULK_MODULUS / total_volume * (-AREA * velocity - LEAKAGE * load_pressure + flow)
    return abs(classic - (rates[2] - rates[3])) / abs(classic)


@functools.lru_cache(maxsize=None)
def open_loop_response(servo: ValveControlledServo, voltage: float = STEP_VOLTAGE, duration: float = STEP_DURATION,
                       samples: int = 201) -> tuple[np.ndarray, np.ndarray]:
    """Times (s) and states (rows, ``servo.state_names``) after a valve step ``u = voltage`` from rest at
    mid-stroke (CVODES; cached)."""
    start = servo.operating_point(position=STROKE / 2)
    scale = servo.state_scale
    x = ca.SX.sym("x", len(servo.state_names))
    rate = servo.function(x * scale, ca.vertcat(voltage, 0.0))[0] / scale
    times = np.linspace(0.0, duration, samples)
    integrator = ca.integrator("open_loop", "cvodes", {"x": x, "ode": rate}, 0.0, times[1:],
                               {"abstol": 1e-10, "reltol": 1e-8})
    states = np.hstack([(start.state / scale)[:, None], np.asarray(integrator(x0=start.state / scale)["xf"])])
    return times, states * scale[:, None]


def open_loop_step(servo: ValveControlledServo, voltage: float = STEP_VOLTAGE, duration: float = STEP_DURATION,
                   samples: int = 201) -> tuple[np.ndarray, np.ndarray]:
    """Times (s) and joint velocities (m/s) of :func:`open_loop_response`."""
    times, states = open_loop_response(servo, voltage, duration, samples)
    return times, states[servo.state_names.index("velocity")]


def steady_velocity(servo: ValveControlledServo, voltage: float = STEP_VOLTAGE) -> float:
    """No-load velocity of the steady motion: the model's steady state with the position free."""
    guess = servo.operating_point(position=STROKE / 2)
    names = [n for n in servo.state_names if n != "position"]
    values = dict(zip(servo.state_names, guess.state))
    values["velocity"] = VALVE_COEFFICIENT * K_V * voltage * math.sqrt(SUPPLY / 2) / AREA
    point = servo.steady_state({"position": STROKE / 2, "current": voltage, "load_force": 0.0},
                               {n: values[n] for n in names}, residuals=names)
    return point.value(servo, "velocity")


def closed_form_velocity(voltage: float = STEP_VOLTAGE) -> float:
    """Steady no-load velocity from (3.9)–(3.12) by hand: ``A·P_L = B·v`` and
    ``K·K_v·u·√((P_s − P_L)/2) = A·v + C_tl·P_L`` (centre leakage neglected), solved for v."""
    flow = VALVE_COEFFICIENT * K_V * voltage
    a = AREA + LEAKAGE * DAMPING / AREA
    # (a·v)² = flow²·(P_s − B·v/A)/2  →  a²v² + (flow²·B/(2A))·v − flow²·P_s/2 = 0
    b, c = flow**2 * DAMPING / (2 * AREA), -flow**2 * SUPPLY / 2
    return (-b + math.sqrt(b * b - 4 * a * a * c)) / (2 * a * a)


@functools.lru_cache(maxsize=None)
def tuned_pid(servo: ValveControlledServo | None = None) -> ServoController:
    """PID on the joint position, CasADi-tuned for A_m ≥ 6 dB and φ_m ≥ 45° at mid-stroke, |u| ≤ U_MAX (cached).

    ``kd`` is bounded by 1 V·s/m: with ``kd`` up to 100 the tuner finds A_m = 12.5 dB, φ_m = 45° with a loop
    that is unstable without its D term (conditionally stable), and the nonlinear joint under saturation
    then fails to integrate (CVODES too much work), so that design is not usable here.
    """
    servo = servo or cylinder_joint()
    start = ServoController(
        pid=PID(kp=5000.0, ki=1e4, kd=0.1, derivative_filter_time=1e-3,
                bounds={"kp": (10.0, 1e6), "ki": (1.0, 1e6), "kd": (1e-6, 1.0)}),
        output_limits=(-U_MAX, U_MAX))
    problem = TuningProblem(controller=start, scenarios=(Scenario.at(servo, STROKE / 2),),
                            specs=(GainMarginSpec(limit=MARGINS[0]), PhaseMarginSpec(limit=MARGINS[1])))
    result = CasadiTuner().tune(problem)
    if not result.success:
        raise RuntimeError(f"PID tuning of the manipulator joint failed: {result.message}")
    return start.with_values(result.values)


def tracking_response(servo: ValveControlledServo, controller: ServoController) -> TimeResponse:
    """The nonlinear joint tracking :data:`REFERENCE` for :data:`TRACKING_DURATION` under ``controller``."""
    return simulate(servo, controller, REFERENCE, TRACKING_DURATION, output_interval=1e-3)


def tracking_error(servo: ValveControlledServo, controller: ServoController) -> float:
    """max|x − x_d| for t > 2 s tracking :data:`REFERENCE` on the nonlinear joint, m (digest §3's measure)."""
    response = tracking_response(servo, controller)
    late = response.time > 2.0
    return float(np.max(np.abs(response.output("position")[late] - response.reference[late])))


def comparisons() -> list[Comparison]:
    cylinder = cylinder_joint()
    asymmetric = replace(cylinder, actuator=AsymmetricCylinder(piston_area=AREA, area_ratio=0.5, stroke=STROKE,
                                                               internal_leakage=LEAKAGE))
    rotary = rotary_joint()
    moving = cylinder.operating_point(position=STROKE / 2, velocity=0.01)
    spool = moving.value(cylinder, "spool") * cylinder.valve.spool_stroke
    remark = abs(spool - K_V * moving.value(cylinder, "current")) / (K_V * abs(moving.value(cylinder, "current")))
    times, velocities = open_loop_step(cylinder)
    expected = closed_form_velocity()
    hand = abs(steady_velocity(cylinder) - expected) / expected
    reached = abs(velocities[-1] - expected) / expected
    errors = {(name, sign): section_1_6_error(servo, position, sign * STEP_VOLTAGE)
              for name, servo, position in (("cylinder A₁ = 2A₂", asymmetric, 0.3 * STROKE),
                                            ("rotary", rotary, 0.4))
              for sign in (1.0, -1.0)}
    printed, halved = classic_form_error(STEP_VOLTAGE, halved=False), classic_form_error(STEP_VOLTAGE, halved=True)
    controller = tuned_pid(cylinder)
    analysis = analyse_plant_loop(cylinder.linearize(cylinder.operating_point(position=STROKE / 2)), controller)
    rows = [
        Comparison.claim(f"§1.6 ẋ₃ = f₃ + g₃u is d/dt(A₁P₁ − A₂P₂) of (3.9)–(3.12), {name}, u {'>' if s > 0 else '<'} 0",
                         error < FORM_TOLERANCE,
                         f"relative difference {error:.1e} (static valve, Remark 3-1; the valve's smooth √ accounts "
                         "for it)")
        for (name, s), error in errors.items()
    ] + [
        Comparison.claim("§1.6 g₃ > 0 whenever P_t < P_j < P_s (both branches of sgn u)", g3_positive_on_grid(asymmetric),
                         "checked on a 9 × 9 grid of chamber pressures"),
        Comparison.claim("§1.6 classic third-order form as printed, √(P_s − sgn(u)·x₃)", printed < FORM_TOLERANCE,
                         f"differs from the model by {printed:.1%}: with k_q = C_d·ω·√(2/ρ) (as in §1.6) the load "
                         "flow is k_q·x_sv·√((P_s − sgn(u)·P_L)/2); the printed root lacks the 1/2"),
        Comparison.claim("§1.6 classic third-order form with √((P_s − sgn(u)·P_L)/2)", halved < FORM_TOLERANCE,
                         f"relative difference {halved:.1e} at mid-stroke, matched pressures"),
        Comparison.claim("Remark 3-1: in steady motion x_sv = K_v·u (valve with hysteresis and limits)", remark < 1e-9,
                         f"relative difference {remark:.1e} at 10 mm/s"),
        Comparison.claim("open loop: a 2 V valve step settles on the steady no-load velocity of (3.9)–(3.12)",
                         reached < 1e-3 and hand < 1e-4,
                         f"closed form {expected * 1e3:.3f} mm/s, model steady state within {hand:.1e}, "
                         f"simulated at {times[-1] * 1e3:.0f} ms within {reached:.1e}"),
        Comparison.claim("workbench PID (CasADi-tuned) meets A_m ≥ 6 dB and φ_m ≥ 45° on the joint",
                         analysis.stable and analysis.gain_margin.value_db >= MARGINS[0] - 1e-6
                         and analysis.phase_margin.value_deg >= MARGINS[1] - 1e-6,
                         f"A_m = {analysis.gain_margin.value_db:.2f} dB, φ_m = {analysis.phase_margin.value_deg:.1f}°; "
                         "the chapter's BSMC/AFBSMC is not in the chapter either (digest §0) and has no numbers"),
    ]
    return rows


# -- figures ---------------------------------------------------------------------------------------------
def _open_loop_figure():
    """The 2 V valve step from rest at mid-stroke: spool, velocity, travel and chamber pressures."""
    from workbench.report.figures import Curve, Panel, panels_figure
    servo = cylinder_joint()
    times, states = open_loop_response(servo)
    state = dict(zip(servo.state_names, states))
    milliseconds = 1e3 * times
    ends = [milliseconds[0], milliseconds[-1]]
    steady = closed_form_velocity()
    return panels_figure([
        Panel("spool x_sv [mm]", [Curve("model", milliseconds, 1e3 * servo.valve.spool_stroke * state["spool"]),
                                  Curve("K_v·u (Remark 3-1)", ends, [1e3 * K_V * STEP_VOLTAGE] * 2, ":")]),
        Panel("joint velocity ẋ [mm/s]", [Curve("model", milliseconds, 1e3 * state["velocity"]),
                                          Curve(f"closed form (3.9)–(3.12), {1e3 * steady:.2f} mm/s", ends,
                                                [1e3 * steady] * 2, ":")]),
        Panel("joint travel x − x(0) [mm]", [Curve("model", milliseconds, 1e3 * (state["position"] - STROKE / 2))]),
        Panel("chamber pressure [MPa]", [Curve("P₁", milliseconds, 1e-6 * state["pressure_a"]),
                                         Curve("P₂", milliseconds, 1e-6 * state["pressure_b"])]),
    ], "time t [ms]")


def _pid_figure():
    """The nonlinear joint tracking 0.02·sin(πt) m under the tuned PID: position, error and valve input."""
    from workbench.report.figures import Curve, Panel, panels_figure
    servo = cylinder_joint()
    response = tracking_response(servo, tuned_pid(servo))
    position = response.output("position")
    return panels_figure([
        Panel("joint position x [mm]", [Curve("reference x_d", response.time, 1e3 * response.reference, ":"),
                                        Curve("position x", response.time, 1e3 * position)]),
        Panel("tracking error x − x_d [µm]", [Curve("PID", response.time, 1e6 * (position - response.reference))]),
        Panel("valve input u [V]", [Curve("PID output (|u| ≤ 10 V)", response.time, response.output("current"))]),
    ], "time t [s]")


def figures() -> list:
    return [
        ("Joint simulated open loop: a 2 V valve step from rest at mid-stroke (valve with hysteresis and limits), "
         "spool, velocity against the closed form, travel and chamber pressures", _open_loop_figure()),
        ("Joint under the workbench's PID (CasADi-tuned, A_m ≥ 6 dB, φ_m ≥ 45°) tracking 0.02·sin(πt) m about "
         "mid-stroke on the nonlinear model: reference and position, error and the valve input", _pid_figure()),
    ]

if __name__ == "__main__":
    for comparison in comparisons():
        row = comparison.row()
        print(f"{row['quantity'][:90]:90s} {'ok' if row['ok'] else 'NO'}  {row['note']}")
    servo = cylinder_joint()
    characteristics = servo.characteristics(servo.operating_point(position=STROKE / 2))
    print(f"\nω_h = {characteristics.omega_h:.1f} rad/s, δ_h = {characteristics.delta_h:.4f}, "
          f"K_h = {characteristics.K_h:.4g} N/m at mid-stroke")
    controller = tuned_pid(servo)
    print(f"PID {controller.pid}; max|e| for t > 2 s tracking 0.02·sin(πt): {tracking_error(servo, controller):.3g} m")
