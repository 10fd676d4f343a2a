"""The n-DOF manipulator chapter: one valve-controlled joint, open loop, under the workbench's PID and under BSMC.

Digest: ``../shared/reference/manipulator_bsmc.md``. The chapter (thesis ch. 3 §3.3.2) gives the joint
model (3.8)–(3.15) but **no numbers at all** (digest §0, §2): the rows check the chapter's structural
statements and the digest's reconstructed §1.6 forms on the model (``Comparison.claim``). The numbers of
digest §3 are the digest's own BSMC runs on an illustrative plant (EHS thesis Table 3.1 plus stated
assumptions, static valve): the workbench's
:class:`~workbench.controllers.sliding_mode.BacksteppingSlidingMode` repeats them as plain rows. The
joint is that illustrative plant, :class:`ValveControlledServo` with the chapter's valve dynamics
(:class:`~workbench.plants.manipulator_joint.HystereticSecondOrderValve`); the valve input ``u`` is the
workbench's "current" input in volts (rated at ``U_MAX``, ``x_sv = K_v·u``).

Issue 7's BSMC rows: on the joint with the valve dynamics unmodelled by the controller, BSMC (gains from
:class:`~workbench.tuning.rollout_tuner.RolloutTuner` on the nonlinear rollout, certified by CVODES)
tracks a sine and a smoothed trapezoid, keeps tracking with ±30 % error in bulk modulus and leakage,
and beats the CasADi-tuned PID in RMS tracking error; the measured errors and ratios are in the notes.

Run ``workbench reproduce manipulator_joint`` or ``python designs/examples/manipulator_joint.py``.
"""

from __future__ import annotations

import functools
import math
from dataclasses import replace

import casadi as ca
import numpy as np

from workbench.analysis import analyse_plant_loop
from workbench.analysis.references import Constant, Sine, TrapezoidalProfile
from workbench.analysis.simulation import TimeResponse, integrate_ode, simulate
from workbench.analysis.tracking import SmoothedTrapezoidalProfile, simulate_tracking, tracking_metrics
from workbench.controllers import PID, ServoController
from workbench.controllers.sliding_mode import BacksteppingSlidingMode
from workbench.plants import (
    AsymmetricCylinder,
    Fluid,
    FourWayValve,
    MassLoad,
    StaticValve,
    SymmetricCylinder,
    ValveControlledServo,
)
from workbench.plants.manipulator_joint import HystereticSecondOrderValve, SweptRotaryActuator, load_force_dynamics
from workbench.reproduction import Comparison
from workbench.specs import GainMarginSpec, PhaseMarginSpec
from workbench.tuning import CasadiTuner, Scenario, TuningProblem
from workbench.tuning.rollout_tuner import RolloutResult, RolloutTuner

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

# -- BSMC (issue 7) ------------------------------------------------------------------------------------
#: tracking runs: 0.02 m at 0.5 Hz about mid-stroke starting at rest (digest §3's sine, phase −π/2 so the
#: reference starts with the joint at rest), and a 40 mm smoothed trapezoid (0.1 m/s, 1 m/s², corners 50 ms)
PROFILES = {
    "sine": Sine(amplitude=0.02, frequency=math.pi, offset=STROKE / 2, phase=-math.pi / 2),
    "trapezoid": SmoothedTrapezoidalProfile(
        TrapezoidalProfile(distance=0.04, max_velocity=0.1, max_acceleration=1.0, initial=0.03), smoothing_time=0.05),
}
DURATIONS = {"sine": 2.0, "trapezoid": 1.0}     # s
ERROR_FLOOR = 0.01                              # µm, floor of the log-scale error plot (|e| crosses zero)
#: the rollout tuner's start: hand gains that overpower the unmodelled 600 rad/s valve with 1 % hysteresis
#: (k₁, k₂, k₃ 1/s, η N/s, φ N); η and φ stay fixed
HAND_GAINS = dict(k1=300.0, k2=300.0, k3=1000.0, switching_gain=1e5, boundary_layer=50.0)
#: tuning bounds, 1/s: with k₃ up to 3000 the tuner ends at k₃ ≈ 2750, whose loop with the valve linearized
#: at rest is unstable (the certificate rejects it), so k₃ is held to 1500
GAIN_BOUNDS = {"k1": (10.0, 1000.0), "k2": (10.0, 1000.0), "k3": (10.0, 1500.0)}
#: the rollout: the first second of the sine, 1 ms samples of 5 RK4 steps (0.2 ms ≤ 0.5/|λ|max = 0.22 ms)
ROLLOUT = RolloutTuner(horizon=1.0, sample_time=1e-3, substeps=5)
MODEL_ERRORS = ((1.3, 1.3), (1.3, 0.7), (0.7, 1.3), (0.7, 0.7))  # (bulk modulus, leakage), plant over model
#: digest §3's runs: static valve (Remark 3-1), 0.02·sin(πt) m about mid-stroke from 5 mm above it,
#: k₁ = k₂ = k₃ = 60 1/s, φ = 1e5 Pa; η and φ in Pa (the digest's x₃ = P_L) times A give the law's N
DIGEST_REFERENCE = Sine(amplitude=0.02, frequency=math.pi, offset=STROKE / 2)
DIGEST_START, DIGEST_DURATION = STROKE / 2 + 0.005, 4.0       # m, s
DIGEST_GAINS, DIGEST_LAYER = 60.0, 1e5                        # 1/s, Pa
DIGEST_LOAD = Sine(amplitude=20.0, frequency=4 * math.pi)     # the mismatched 20 N at 2 Hz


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


@functools.cache
def open_loop_response(servo: ValveControlledServo, voltage: float = STEP_VOLTAGE, duration: float = STEP_DURATION,
                       samples: int = 201) -> tuple[np.ndarray, np.ndarray]:
    """Times (s) and states (rows, ``servo.state_names``) after a valve step ``u = voltage`` from rest at
    mid-stroke (CVODES; cached)."""
    start = servo.operating_point(position=STROKE / 2)
    scale = servo.state_scale
    x = ca.SX.sym("x", len(servo.state_names))
    rate = servo.function(x * scale, ca.vertcat(voltage, 0.0))[0] / scale
    times = np.linspace(0.0, duration, samples)
    return times, integrate_ode(x, rate, start.state / scale, times, rtol=1e-8) * scale[:, None]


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


@functools.cache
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


def with_errors(servo: ValveControlledServo, bulk_modulus: float, leakage: float) -> ValveControlledServo:
    """``servo`` with its bulk modulus and laminar leakages (valve centre, actuator internal) scaled by the factors."""
    return replace(servo, fluid=replace(servo.fluid, bulk_modulus=servo.fluid.bulk_modulus * bulk_modulus),
                   valve=replace(servo.valve, centre_leakage=servo.valve.centre_leakage * leakage),
                   actuator=replace(servo.actuator, internal_leakage=servo.actuator.internal_leakage * leakage))


@functools.cache
def bsmc_tuning() -> RolloutResult:
    """:data:`ROLLOUT` tuning k₁, k₂, k₃ of the BSMC on the joint's sine from :data:`HAND_GAINS` (cached).

    The law ignores the valve dynamics (Remark 3-1); the rollout and the certificate run on the joint with them.
    """
    joint = cylinder_joint()
    start = BacksteppingSlidingMode(model=joint, reference=PROFILES["sine"], bounds=GAIN_BOUNDS, **HAND_GAINS)
    result = ROLLOUT.tune(joint, start)
    if not result.success:
        raise RuntimeError(f"BSMC tuning of the manipulator joint failed: {result.message}")
    return result


def bsmc(name: str) -> BacksteppingSlidingMode:
    """The tuned BSMC (:func:`bsmc_tuning`) carrying profile ``name`` of :data:`PROFILES`."""
    gains = {key.split(".", 1)[1]: value for key, value in bsmc_tuning().values.items()}
    return BacksteppingSlidingMode(model=cylinder_joint(), reference=PROFILES[name], **gains)


@functools.cache
def bsmc_response(name: str, bulk_modulus: float = 1.0, leakage: float = 1.0) -> TimeResponse:
    """The tuned BSMC tracking profile ``name`` on the joint with the plant's βe and leakage scaled (cached)."""
    return simulate_tracking(with_errors(cylinder_joint(), bulk_modulus, leakage), bsmc(name), DURATIONS[name],
                             output_interval=1e-3)


@functools.cache
def pid_response(name: str) -> TimeResponse:
    """The tuned PID (:func:`tuned_pid`) tracking profile ``name`` on the joint (cached)."""
    servo = cylinder_joint()
    return simulate(servo, tuned_pid(servo), PROFILES[name], DURATIONS[name], output_interval=1e-3)


def digest_run(bulk_modulus: float = 1.0, leakage: float | None = None, switching_gain: float = 0.0,
               boundary_layer: float = DIGEST_LAYER, load_force=Constant(0.0)) -> float:
    """max|e| for t > 2 s of one digest-§3 run (m): BSMC on the static-valve joint, plant βe scaled by
    ``bulk_modulus`` and its actuator leakage set to ``leakage`` (m³/(s·Pa)); η in Pa/s, φ in Pa."""
    model = cylinder_joint(dynamics=StaticValve())
    plant = replace(model, fluid=replace(model.fluid, bulk_modulus=BULK_MODULUS * bulk_modulus))
    if leakage is not None:
        plant = replace(plant, actuator=replace(plant.actuator, internal_leakage=leakage))
    controller = BacksteppingSlidingMode(model=model, reference=DIGEST_REFERENCE, k1=DIGEST_GAINS, k2=DIGEST_GAINS,
                                         k3=DIGEST_GAINS, switching_gain=switching_gain * AREA,
                                         boundary_layer=boundary_layer * AREA)
    response = simulate(plant, controller, DIGEST_REFERENCE, DIGEST_DURATION, load_force=load_force,
                        initial=plant.operating_point(position=DIGEST_START), output_interval=1e-3)
    late = response.time > 2.0
    return float(np.max(np.abs(response.output("position")[late] - response.reference[late])))


def bsmc_rows() -> list[Comparison]:
    """Digest §3's runs (plain rows) and issue 7's BSMC claims on the joint (measured numbers in the notes)."""
    digest = [
        ("β_true = 1.3β, η = 5×10⁶ Pa/s", 2.5e-5, dict(bulk_modulus=1.3, switching_gain=5e6)),
        ("β_true = 1.3β, C_tl,true = 5×10⁻¹², η = 0", 1.4e-2, dict(bulk_modulus=1.3, leakage=5e-12)),
        ("β_true = 1.3β, C_tl,true = 5×10⁻¹², η = 10⁸", 1.2e-3,
         dict(bulk_modulus=1.3, leakage=5e-12, switching_gain=1e8)),
        ("β_true = 1.3β, C_tl,true = 5×10⁻¹², η = 10⁸, φ = 10⁴", 1.3e-4,
         dict(bulk_modulus=1.3, leakage=5e-12, switching_gain=1e8, boundary_layer=1e4)),
        ("mismatched 20 N sine at 2 Hz on the load, η = 5×10⁶", 7.9e-5,
         dict(switching_gain=5e6, load_force=DIGEST_LOAD)),
    ]
    unexplained = ("the digest's run is of its own reconstruction, whose integration and model details "
                   "(lumped or per-chamber volumes) are not given; the runs outside the η = 10⁸ boundary-layer "
                   "regime agree within 2 %, and the trend (error falls as η grows and φ shrinks) holds")
    nominal = digest_run()
    rows = [Comparison.claim("digest §3 nominal plant, η = 0: the error decays to numerical zero (8×10⁻¹⁵ m printed)",
                             nominal < 1e-8,
                             f"max|e| for t > 2 s = {nominal:.1e} m (CVODES at rtol 1e-8; the printed 8e-15 is the "
                             "digest's own integration); static valve, 5 mm initial error")]
    for label, printed, options in digest:
        computed = digest_run(**options)
        close = abs(computed - printed) <= 0.05 * printed
        rows.append(Comparison(f"digest §3 max|e| for t > 2 s, {label}", printed, computed, "m", tolerance=0.05,
                               note=(f"{computed:.2e} m; static valve, k₁ = k₂ = k₃ = 60, φ = 10⁵ Pa" if close else
                                     f"{computed:.2e} m, {computed / printed - 1:+.0%}: {unexplained}")))

    tuning = bsmc_tuning()
    metrics = {name: tracking_metrics(bsmc_response(name)) for name in PROFILES}
    pid = {name: tracking_metrics(pid_response(name)) for name in PROFILES}
    gains = ", ".join(f"{key.split('.', 1)[1]} = {value:.4g}" for key, value in tuning.values.items())
    rows.append(Comparison.claim(
        "issue 7: BSMC gains tuned on the nonlinear rollout and certified by CVODES (joint, sine)", tuning.success,
        f"RolloutTuner from k₁ = k₂ = 300, k₃ = 1000 1/s: {gains}; certified RMS error "
        f"{tuning.initial_certified.rms_error * 1e6:.2f} → {tuning.certified.rms_error * 1e6:.2f} µm over "
        f"{ROLLOUT.horizon:g} s (rollout ISE {tuning.rollout_ise:.3e}, certified {tuning.certified.ise:.3e} m²·s), "
        f"{tuning.iterations} IPOPT iterations; at a bound: {', '.join(tuning.at_bounds) or 'none'}"))
    for name in PROFILES:
        rows.append(Comparison.claim(
            f"issue 7: BSMC tracks the {name} on the joint (valve dynamics unmodelled)",
            metrics[name].rms_error < 2e-5,
            f"RMS {metrics[name].rms_error * 1e6:.2f} µm, max {metrics[name].max_error * 1e6:.2f} µm over "
            f"{DURATIONS[name]:g} s; peak |u| {np.max(np.abs(bsmc_response(name).output('current'))):.2f} V; "
            f"current energy above 50 Hz {metrics[name].high_frequency_fraction:.1e}"))
    errors = {pair: tracking_metrics(bsmc_response("sine", *pair)) for pair in MODEL_ERRORS}
    worst = max(m.rms_error for m in errors.values())
    rows.append(Comparison.claim(
        "issue 7: BSMC keeps tracking the sine with ±30 % error in βe and leakage (RMS below the nominal PID's)",
        worst < pid["sine"].rms_error,
        "RMS " + ", ".join(f"{m.rms_error * 1e6:.2f} µm (βe ×{b:g}, leakage ×{c:g})" for (b, c), m in errors.items())
        + f"; max|e| ≤ {max(m.max_error for m in errors.values()) * 1e6:.2f} µm; nominal "
        f"{metrics['sine'].rms_error * 1e6:.2f} µm"))
    for name in PROFILES:
        ratio = pid[name].rms_error / metrics[name].rms_error
        rows.append(Comparison.claim(
            f"issue 7: BSMC RMS tracking error below the tuned PID's on the joint ({name})", ratio > 1.0,
            f"PID {pid[name].rms_error * 1e6:.1f} µm vs BSMC {metrics[name].rms_error * 1e6:.2f} µm: ratio "
            f"{ratio:.1f}"))
    return rows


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
                         "the chapter's BSMC/AFBSMC law is not in the chapter (digest §0); the BSMC rows follow"),
    ]
    return rows + bsmc_rows()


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


def _bsmc_figure():
    """Tuned BSMC against the tuned PID on the nonlinear joint: |error| on the sine and the trapezoid, valve input."""
    from workbench.report.figures import Curve, Panel, panels_figure
    runs = {name: (("PID", pid_response(name), "-"), ("BSMC", bsmc_response(name), "--")) for name in PROFILES}
    panels = [Panel(f"{name}: |x − x_d| [µm]", [
        Curve(label, response.time, np.maximum(1e6 * np.abs(response.output("position") - response.reference),
                                               ERROR_FLOOR), style)
        for label, response, style in runs[name]], log_y=True) for name in PROFILES]
    panels.append(Panel("sine: valve input u [V]", [Curve(label, response.time, response.output("current"), style)
                                                    for label, response, style in runs["sine"]]))
    return panels_figure(panels, "time t [s]")


def _model_error_figure():
    """Tuned BSMC on the sine with the plant's βe and leakage off by ±30 % (controller model nominal)."""
    from workbench.report.figures import Curve, Panel, panels_figure
    curves = [Curve("nominal", bsmc_response("sine").time,
                    1e6 * (bsmc_response("sine").output("position") - bsmc_response("sine").reference))]
    for bulk_modulus, leakage in MODEL_ERRORS:
        response = bsmc_response("sine", bulk_modulus, leakage)
        curves.append(Curve(f"βe ×{bulk_modulus:g}, leakage ×{leakage:g}", response.time,
                            1e6 * (response.output("position") - response.reference), "--"))
    return panels_figure([Panel("tracking error x − x_d [µm]", curves)], "time t [s]")


def figures() -> list:
    return [
        ("Joint simulated open loop: a 2 V valve step from rest at mid-stroke (valve with hysteresis and limits), "
         "spool, velocity against the closed form, travel and chamber pressures", _open_loop_figure()),
        ("Joint under the workbench's PID (CasADi-tuned, A_m ≥ 6 dB, φ_m ≥ 45°) tracking 0.02·sin(πt) m about "
         "mid-stroke on the nonlinear model: reference and position, error and the valve input", _pid_figure()),
        ("Joint: BSMC (rollout-tuned, valve dynamics unmodelled) against the tuned PID tracking 0.02 m at 0.5 Hz from "
         "rest and a 40 mm smoothed trapezoid: |tracking error| (log scale, floored at 0.01 µm) and the valve input",
         _bsmc_figure()),
        ("Joint: BSMC tracking the sine with the plant's bulk modulus and leakage off by ±30 % (controller model "
         "nominal): tracking error", _model_error_figure()),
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
