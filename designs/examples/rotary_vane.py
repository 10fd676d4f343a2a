"""The rotary vane actuator paper (Reddy, "Modelling and analysis of closed loop servo hydraulic actuation system").

Digest: ``../shared/reference/rotary_vane_paper.md``. One channel: a critical-centre servo valve
(8 L/min at 10 mA), a double-vane rotary actuator (V_r = 0.1474 in³/rad, ±12°), a potentiometer
(13.5 V over 130°) and a PID, with MIL-PRF-5606H oil. Every computed number comes from
:mod:`workbench.plants.rotary_vane` (the nonlinear servo, its exact linearization and the paper's
scaled three-state model) and :mod:`workbench.plants.fluid_properties` (the paper's viscosity
table). Where the paper's arithmetic departs from its model the row is not ok, its note says
why, and the reading that reproduces the printed number is a second row. Rows marked
"digest §3 [C]" check the digest's recomputations (the paper's own values are illegible).

The paper gives no bulk modulus, inertia, friction, leakage coefficient or valve dynamics and no
margins or step-response numbers (figures only); :func:`temperature_sweep` shows the PID loop from
−54 °C to +135 °C with the assumed values below. Run ``workbench reproduce rotary_vane`` or
``python designs/examples/rotary_vane.py``.
"""

from __future__ import annotations

import functools
import math
from dataclasses import replace
from typing import NamedTuple

import control
import numpy as np

from workbench.analysis import analyse_plant_loop
from workbench.analysis.references import Step
from workbench.analysis.simulation import StepMetrics, TimeResponse, simulate
from workbench.controllers import PID, ServoController
from workbench.plants import FourWayValve, MassLoad, SecondOrderValve
from workbench.plants.fluid_properties import MIL_PRF_5606H_LIMIT
from workbench.plants.rotary_vane import (
    DoubleVaneActuator,
    RotaryVaneChannel,
    ScaledVaneModel,
    load_pressure_linearization,
    null_point,
    vane_displacement,
)
from workbench.reproduction import Comparison
from workbench.specs import GainMarginSpec, PhaseMarginSpec
from workbench.tuning import CasadiTuner, Scenario, TuningProblem

BAR, LPM, CUBIC_INCH = 1e5, 1e-3 / 60, 0.0254**3
KGF = 9.80665                        # N per kgf: kgf·m → N·m
KGF_PER_CM2 = KGF * 1e4              # Pa per kgf/cm² (technical atmosphere)
DEGREE = math.pi / 180

# printed in the paper (digest §2)
DISPLACEMENT = 0.1474 * CUBIC_INCH                       # V_r, m³/rad ("0.1474 /rad", in³/rad)
SUPPLY, RETURN, LOAD_PRESSURE = 210 * BAR, 3.5 * BAR, 70 * BAR
RATED_FLOW, RATED_CURRENT = 8 * LPM, 0.010               # "Nominal flow 8 lpm (max)", "10mA (max)"
STROKE, WORKING_ANGLE = 110 * DEGREE, 12 * DEGREE        # S, θ_a,max
POT_GAIN = 13.5 / (130 * DEGREE)                         # "V=13.5 Vdc Maximum Rotation of Angle 130 Degrees", V/rad
COMMAND_PEAK_TO_PEAK = 2.0                               # V
PUBLISHED = {"fluid_volume_in3": 0.0257, "dead_angle_deg": 43.0, "inlet_bar": 140.0, "outlet_bar": 66.5,
             "flow_lpm": 5.7289, "torque_kgf_m": 3.381, "vane_torque_ratio": 2.0}

# Not in the paper: each value is an assumption, stated once here.
BULK_MODULUS = 1.38e9         # E, Pa: the usual MIL-H-5606 figure (digest §3)
INERTIA = 0.02                # J_a, kg·m²: fin, shaft and rotor
VISCOUS_FRICTION = 0.05       # w, N·m·s/rad: 10 % of T_max at the no-load speed Q(ps)/V_r ≈ 96 rad/s
REFERENCE_TEMPERATURE = 40.0  # °C at which the vane leakage below holds
VANE_LEAKAGE = 7.99e-6 / 60 / LOAD_PRESSURE  # R_v: "Actuator leakage flow = 7.99" read as cm³/min at P_L (§2 [flag])
VALVE_DYNAMICS = SecondOrderValve(natural_frequency=2 * math.pi * 100, damping=0.7)  # "transfer function" (§1.1)
TEMPERATURES = (-54.0, -40.0, 0.0, 40.0, 100.0, 135.0)  # °C, the MIL-PRF-5606H service range
DESIGN_TEMPERATURES = (-54.0, 40.0, 135.0)              # tuning scenarios: coldest, reference, hottest
MARGINS = (6.0, 45.0)                                   # dB, deg
STEP_DURATION = 3.0                                     # s


def channel(printed_volumes: bool = False) -> RotaryVaneChannel:
    """The paper's channel: the servo valve rated 8 L/min at 10 mA (70 bar, Moog convention), the double
    vane with S_L = S/2 − 12°, and the assumed inertia, friction and leakage."""
    actuator = DoubleVaneActuator.from_working_angle(
        displacement=DISPLACEMENT, effective_stroke=STROKE, working_angle=WORKING_ANGLE,
        internal_leakage=VANE_LEAKAGE, printed_volumes=printed_volumes)
    return RotaryVaneChannel(
        valve=FourWayValve(rated_flow=RATED_FLOW, rated_current=RATED_CURRENT, dynamics=VALVE_DYNAMICS),
        actuator=actuator, load=MassLoad(mass=INERTIA, viscous_damping=VISCOUS_FRICTION),
        bulk_modulus=BULK_MODULUS, supply_pressure=SUPPLY, pot_gain=POT_GAIN,
        reference_temperature=REFERENCE_TEMPERATURE, oil=MIL_PRF_5606H_LIMIT)


def loop_plant(temperature: float, angle: float = 0.0) -> control.StateSpace:
    """The exact linearization at the null (mean pressure removed), valve dynamics included."""
    servo = channel().servo(temperature)
    return load_pressure_linearization(servo, null_point(servo, angle))


@functools.cache
def tuned_pid() -> ServoController:
    """PID on the pot angle, tuned by the CasADi tuner for A_m ≥ 6 dB and φ_m ≥ 45° at −54, 40 and 135 °C
    (largest loop gain), the current clamped at the valve's 10 mA (cached)."""
    start = ServoController(
        pid=PID(kp=3e-4, ki=3e-4, kd=1e-6, derivative_filter_time=1e-3,
                bounds={"kp": (1e-5, 0.1), "ki": (1e-6, 1.0), "kd": (1e-9, 1e-3)}),
        output_limits=(-RATED_CURRENT, RATED_CURRENT))
    scenarios = tuple(Scenario(name=f"{t:g} °C", plant=loop_plant(t)) for t in DESIGN_TEMPERATURES)
    result = CasadiTuner().tune(TuningProblem(controller=start, scenarios=scenarios,
                                              specs=(GainMarginSpec(limit=MARGINS[0]),
                                                     PhaseMarginSpec(limit=MARGINS[1]))))
    if not result.success:
        raise RuntimeError(f"PID tuning of the rotary vane loop failed: {result.message}")
    return start.with_values(result.values)


class TemperatureCase(NamedTuple):
    """The PID loop at one oil temperature.

    Attributes
    ----------
    temperature : float
        °C.
    viscosity_ratio : float
        µ(40 °C)/µ(T), the factor on the vane leakage.
    model : ScaledVaneModel
        The three-state model at the null (K_3, ω_h, δ_h).
    gain_margin_db, phase_margin_deg, bandwidth : float
        Certified on the exact linearization (dB, deg, rad/s).
    stable : bool
    proportional_stiffness : float
        Static stiffness of the P part alone (ki = kd = 0), N·m/rad: the leakage's cost.
    step : StepMetrics or None
        Nonlinear response to a 1 V command step (half the 2 V p-p), from the null at 0°.
    response : TimeResponse or None
        That step's simulated response.
    """

    temperature: float
    viscosity_ratio: float
    model: ScaledVaneModel
    gain_margin_db: float
    phase_margin_deg: float
    bandwidth: float
    stable: bool
    proportional_stiffness: float
    step: StepMetrics | None
    response: TimeResponse | None


def temperature_case(temperature: float, controller: ServoController, step: bool = True) -> TemperatureCase:
    """Margins, bandwidth, stiffness and (optionally, else ``None``) the nonlinear step at ``temperature``."""
    vane_channel = channel()
    servo = vane_channel.servo(temperature)
    point = null_point(servo)
    plant = load_pressure_linearization(servo, point)
    analysis = analyse_plant_loop(plant, controller)
    proportional = analyse_plant_loop(plant, ServoController(pid=PID(kp=controller.pid.kp)))
    metrics = response = None
    if step:
        size = COMMAND_PEAK_TO_PEAK / 2 / POT_GAIN
        response = simulate(servo, controller, Step(size), STEP_DURATION, initial=point, output_interval=1e-3)
        metrics = response.step_metrics(0.0, size)
    return TemperatureCase(
        temperature=temperature, viscosity_ratio=vane_channel.viscosity_ratio(temperature),
        model=ScaledVaneModel.of(servo),
        gain_margin_db=analysis.gain_margin.value_db, phase_margin_deg=analysis.phase_margin.value_deg,
        bandwidth=analysis.bandwidth, stable=analysis.stable,
        proportional_stiffness=proportional.static_stiffness, step=metrics, response=response)


def temperature_sweep(controller: ServoController | None = None, step: bool = True) -> list[TemperatureCase]:
    """:func:`temperature_case` at every temperature of :data:`TEMPERATURES` (default the tuned PID)."""
    controller = tuned_pid() if controller is None else controller
    return [temperature_case(t, controller, step) for t in TEMPERATURES]


def swept_volume(angle: float) -> float:
    """Oil displaced into chamber 1 turning from 0 to ``angle`` (rad), in³ ("Fluid volume = V_r·θ", §1.8)."""
    actuator = channel().actuator
    return (actuator.chamber_volumes(angle)[0] - actuator.chamber_volumes(0.0)[0]) / CUBIC_INCH


def comparisons() -> list[Comparison]:
    servo = channel().servo(REFERENCE_TEMPERATURE)
    actuator = servo.actuator
    loaded = servo.operating_point(position=0.0, load_force=DISPLACEMENT * LOAD_PRESSURE)
    inlet, outlet = (loaded.value(servo, name) for name in ("pressure_a", "pressure_b"))
    moog = servo.valve.reference_flow(1.0, LOAD_PRESSURE, SUPPLY - RETURN) / LPM
    rated_at_valve_drop = replace(servo.valve, rated_pressure_drop=SUPPLY - RETURN - LOAD_PRESSURE)
    inverted = rated_at_valve_drop.reference_flow(1.0, 0.0, LOAD_PRESSURE) / LPM
    torque = actuator.displacements[0] * inlet
    ratio = vane_displacement(0.06, 0.02, 0.04, vanes=2) / vane_displacement(0.06, 0.02, 0.04, vanes=1)
    physical = ScaledVaneModel.of(servo, WORKING_ANGLE)
    printed = ScaledVaneModel.of(channel(printed_volumes=True).servo(REFERENCE_TEMPERATURE), WORKING_ANGLE)
    undamped = ScaledVaneModel.of(replace(servo, actuator=replace(actuator, internal_leakage=0.0),
                                          load=replace(servo.load, viscous_damping=0.0)))
    poles = np.linalg.eigvals(undamped.statespace().A)
    controller = tuned_pid()
    cold, hot = (temperature_case(t, controller, step=False) for t in (TEMPERATURES[0], TEMPERATURES[-1]))
    rows = [
        Comparison("§2 fluid volume V_r·θ at 10°", PUBLISHED["fluid_volume_in3"], swept_volume(10 * DEGREE), "in^3",
                   tolerance=0.002, note="the printed 0.0257 in³ is V_r·10° = 0.02573 (digest §3)"),
        Comparison("§2 fluid volume V_r·θ at the 12° working angle", PUBLISHED["fluid_volume_in3"],
                   swept_volume(WORKING_ANGLE), "in^3", tolerance=0.002,
                   note="at the paper's own 12° the swept volume is 0.0309 in³: the printed value is taken at 10°"),
        Comparison("§2 ineffective stroke S_L = S/2 − 12°", PUBLISHED["dead_angle_deg"],
                   math.degrees(actuator.ineffective_stroke_a), "deg", tolerance=1e-9),
        Comparison("§1.8 torque of a double vane over a single vane", PUBLISHED["vane_torque_ratio"], ratio,
                   tolerance=1e-12, note="V_r = N·L·(D² − d²)/8, so T = V_r·ΔP doubles with N"),
        Comparison("§3 P_1 = (P_s + P_L)/2: inlet pressure holding P_L = 70 bar", PUBLISHED["inlet_bar"],
                   inlet / BAR, "bar", tolerance=1e-6, note="steady state of the nonlinear servo, eq. (12)"),
        Comparison("§3 P_2: outlet pressure of the servo model (eq. 13)", PUBLISHED["outlet_bar"], outlet / BAR, "bar",
                   tolerance=0.005, note="the model gives (P_s − P_L)/2 = 70 bar; the paper's 66.5 subtracts the "
                                         "3.5 bar return pressure once (digest §3 flag)"),
        Comparison("§3 P_2 read as P_1 − P_L − P_R", PUBLISHED["outlet_bar"],
                   (inlet - LOAD_PRESSURE - RETURN) / BAR, "bar", tolerance=1e-6,
                   note="the paper's arithmetic, with the model's P_1"),
        Comparison("§3 valve flow at P_L = 70 bar, 8 L/min rated at 70 bar (Moog rule)", PUBLISHED["flow_lpm"], moog,
                   "L/min", tolerance=1e-4,
                   note="Q = Q_R·√(Δp_v/Δp_R) with Δp_v = P_s − P_R − P_L = 136.5 bar gives 11.17 L/min: the "
                        "paper's 5.7289 = 8·√(70/136.5) inverts the ratio (digest §3 flag)"),
        Comparison("§3 valve flow read as 8 L/min rated at 136.5 bar, valve at 70 bar", PUBLISHED["flow_lpm"],
                   inverted, "L/min", tolerance=1e-4, note="the reading that reproduces the printed number"),
        Comparison("§2 torque V_r·P at P_1 = 140 bar (SI, kgf·m = 9.80665 N·m)", PUBLISHED["torque_kgf_m"],
                   torque / KGF, "kgf*m", tolerance=0.005,
                   note="V_r·P_1 = 33.82 N·m = 3.448 kgf·m (+2.0 %): the paper took 1 bar as 1 kgf/cm²"),
        Comparison("§2 torque V_r·P with P_1 = 140 read as kgf/cm²", PUBLISHED["torque_kgf_m"],
                   torque / BAR * KGF_PER_CM2 / KGF, "kgf*m", tolerance=0.001,
                   note="2.4155 cm³/rad × 140 kgf/cm² = 3.3816 kgf·m, printed 3.381"),
        Comparison("digest §3 [C] T_max = V_r·P_s", 50.7, physical.max_torque, "N*m", tolerance=0.001),
        Comparison("digest §3 [C] k_h = E·V_r·(1/θ_1 + 1/θ_2), θ = 110°/86° (S/2 reading)", 3957.0,
                   physical.hydraulic_stiffness, "N*m/rad", tolerance=0.001),
        Comparison("digest §3 [C] K_1, θ = 110°/86° (S/2 reading)", 78.0, physical.K_1, "1/rad", tolerance=0.001),
        Comparison("digest §3 [C] k_h, θ = 165°/141° (as printed)", 2512.0, printed.hydraulic_stiffness, "N*m/rad",
                   tolerance=0.001),
        Comparison("digest §3 [C] K_1, θ = 165°/141° (as printed)", 49.5, printed.K_1, "1/rad", tolerance=0.001),
        Comparison.claim("§1.6 claim: without leakage and friction the poles sit on the imaginary axis",
               bool(np.all(np.abs(poles.real) <= 1e-9 * np.abs(poles).max())), "eigenvalues 0, ±j·ω_h"),
        Comparison.claim("§1.7 claim: heating lowers µ, more leakage, worse tracking (stiffness of the P loop falls)",
               hot.proportional_stiffness < cold.proportional_stiffness,
               "static stiffness of the tuned kp alone at 135 °C against −54 °C"),
    ]
    for temperature, value in zip(MIL_PRF_5606H_LIMIT.temperatures, MIL_PRF_5606H_LIMIT.kinematic_viscosities):
        rows.append(Comparison(f"§2 MIL-PRF-5606H limit ν at {temperature:g} °C", value * 1e6,
                               MIL_PRF_5606H_LIMIT.kinematic_viscosity(temperature) * 1e6, "mm^2/s", tolerance=1e-9))
    return rows


# -- figures ---------------------------------------------------------------------------------------------
def sizing_curves(load_pressures: np.ndarray) -> dict[str, np.ndarray]:
    """The §1.8 sizing relations over the load pressure P_L (Pa) at the reference temperature, SI.

    Keys: ``inlet``, ``outlet`` (steady chamber pressures of the servo holding V_r·P_L, Pa),
    ``outlet_paper`` (P_1 − P_L − P_R, Pa), ``flow_moog`` (rated 8 L/min at 70 bar, valve drop
    P_s − P_R − P_L, m³/s), ``flow_inverted`` (8 L/min rated at P_s − P_R − P_L, valve at 70 bar, m³/s),
    ``torque_inlet`` (V_r·P_1, N·m) and ``torque_load`` (V_r·P_L, N·m).
    """
    servo = channel().servo(REFERENCE_TEMPERATURE)
    valve, area = servo.valve, servo.actuator.displacements[0]
    points = [servo.operating_point(position=0.0, load_force=DISPLACEMENT * p) for p in load_pressures]
    inlet = np.array([point.value(servo, "pressure_a") for point in points])
    return {
        "inlet": inlet, "outlet": np.array([point.value(servo, "pressure_b") for point in points]),
        "outlet_paper": inlet - load_pressures - RETURN,
        "flow_moog": np.array([valve.reference_flow(1.0, p, SUPPLY - RETURN) for p in load_pressures]),
        "flow_inverted": np.array([replace(valve, rated_pressure_drop=SUPPLY - RETURN - p).reference_flow(
            1.0, 0.0, valve.rated_pressure_drop) for p in load_pressures]),
        "torque_inlet": area * inlet, "torque_load": area * load_pressures,
    }


def _sizing_figure():
    """P_1, P_2, the rated-current flow and the torque against P_L, the paper's values at 70 bar marked."""
    from workbench.report.figures import Curve, Panel, panels_figure
    load = np.linspace(0.0, 140.0, 141) * BAR
    curves = sizing_curves(load)
    bar = load / BAR
    at = [LOAD_PRESSURE / BAR]
    return panels_figure([
        Panel("chamber pressure [bar]", [
            Curve("P_1, servo steady state (eq. 12)", bar, curves["inlet"] / BAR),
            Curve("P_2, servo steady state (eq. 13)", bar, curves["outlet"] / BAR),
            Curve("P_2 = P_1 − P_L − P_R (the paper's arithmetic)", bar, curves["outlet_paper"] / BAR, "--"),
            Curve("paper: P_1 = 140, P_2 = 66.5 bar", at * 2, [PUBLISHED["inlet_bar"], PUBLISHED["outlet_bar"]],
                  "o")]),
        Panel("valve flow at 10 mA [L/min]", [
            Curve("8 L/min at 70 bar, valve drop P_s − P_R − P_L (Moog rule)", bar, curves["flow_moog"] / LPM),
            Curve("8 L/min at P_s − P_R − P_L, valve at 70 bar (inverted ratio)", bar,
                  curves["flow_inverted"] / LPM, "--"),
            Curve("paper: 5.7289 L/min", at, [PUBLISHED["flow_lpm"]], "o")]),
        Panel("torque [N·m]", [
            Curve("V_r·P_1 (the paper's torque)", bar, curves["torque_inlet"]),
            Curve("V_r·P_L (net torque on the vanes)", bar, curves["torque_load"], "--"),
            Curve("paper: 3.381 kgf·m", at, [PUBLISHED["torque_kgf_m"] * KGF], "o")]),
    ], "load pressure P_L [bar]")


def _margins_figure():
    """Certified A_m and φ_m of the tuned PID loop over the service range, the design temperatures marked."""
    from workbench.report.figures import Curve, Panel, panels_figure
    controller = tuned_pid()
    temperatures = np.linspace(TEMPERATURES[0], TEMPERATURES[-1], 28)
    cases = [temperature_case(t, controller, step=False) for t in temperatures]
    design = [temperature_case(t, controller, step=False) for t in DESIGN_TEMPERATURES]
    limit = [temperatures[0], temperatures[-1]]
    return panels_figure([
        Panel("gain margin A_m [dB]", [
            Curve("tuned PID", temperatures, [case.gain_margin_db for case in cases]),
            Curve("tuning scenarios", DESIGN_TEMPERATURES, [case.gain_margin_db for case in design], "o"),
            Curve(f"requirement {MARGINS[0]:g} dB", limit, [MARGINS[0]] * 2, ":")]),
        Panel("phase margin φ_m [deg]", [
            Curve("tuned PID", temperatures, [case.phase_margin_deg for case in cases]),
            Curve("tuning scenarios", DESIGN_TEMPERATURES, [case.phase_margin_deg for case in design], "o"),
            Curve(f"requirement {MARGINS[1]:g}°", limit, [MARGINS[1]] * 2, ":")]),
    ], "oil temperature [°C]")


def _steps_figure():
    """Pot angle and valve current of the 1 V command step at every temperature of :data:`TEMPERATURES`."""
    from workbench.report.figures import Curve, Panel, panels_figure
    cases = temperature_sweep()
    reference = np.degrees(next(c for c in cases if c.temperature == REFERENCE_TEMPERATURE).response.output("position"))
    angles, deviations, currents = [], [], []
    for case in cases:
        response, label = case.response, f"{case.temperature:g} °C"
        angle = np.degrees(response.output("position"))
        angles.append(Curve(label, response.time, angle))
        deviations.append(Curve(label, response.time, 1e3 * (angle - reference)))
        currents.append(Curve(label, response.time, 1e3 * response.output("current")))
    angles.append(Curve("command 1 V / K_pot", response.time, np.degrees(response.reference), ":"))
    return panels_figure([Panel("shaft angle θ [deg]", angles),
                          Panel(f"θ − θ({REFERENCE_TEMPERATURE:g} °C) [mdeg]", deviations),
                          Panel("valve current i [mA]", currents)], "time t [s]")


def figures() -> list:
    return [
        ("§1.8 valve sizing as the model computes it: chamber pressures, valve flow at the rated 10 mA (both readings "
         "of the rating) and torque against the load pressure, the paper's values at P_L = 70 bar marked",
         _sizing_figure()),
        ("Certified gain and phase margins over temperature, −54 °C to +135 °C (MIL-PRF-5606H table viscosity), "
         "of the PID tuned at −54, 40 and 135 °C", _margins_figure()),
        ("Nonlinear step response over temperature: the 1 V command step (9.6°) of the PID loop with pot feedback "
         "from −54 °C to +135 °C", _steps_figure()),
    ]

if __name__ == "__main__":
    for comparison in comparisons():
        row = comparison.row()
        print(f"{row['quantity']:78s} {row['published']:9.4g} {row['computed']:9.4g} {'ok' if row['ok'] else 'NO'}")
    print(f"\n{'T °C':>6} {'µ0/µ':>7} {'K_3 1/s':>8} {'δ_h':>7} {'A_m dB':>7} {'φ_m °':>6} {'ω_b rad/s':>9} "
          f"{'S_P N·m/rad':>11} {'rise s':>7} {'overshoot':>9} {'settle s':>8}")
    for case in temperature_sweep():
        print(f"{case.temperature:6g} {case.viscosity_ratio:7.4f} {case.model.K_3:8.3f} {case.model.delta_h:7.4f} "
              f"{case.gain_margin_db:7.2f} {case.phase_margin_deg:6.1f} {case.bandwidth:9.3f} "
              f"{case.proportional_stiffness:11.4g} {case.step.rise_time:7.3f} {case.step.overshoot:9.3%} "
              f"{case.step.settling_time:8.3f}")
