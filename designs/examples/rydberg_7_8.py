"""Rydberg §7.8: the boom with lever gearing, and the cylinder designed for pLmax (Figs 7-22 to 7-25).

Digest ``rydberg_ch6-7.md`` §2.3.10, §3.2 N8/N9, §3.4, §4 (Figs 7-22, 7-24, 7-25). The book prints
no parameter set for §7.8, only the formulas, the scaling laws and the pressures 100, 200 and
300 bar. The boom here uses the digest's §3.4 fixture (ASSUMED, not from the book): βe = 1e9 Pa,
g = 9.81 m/s², XL = 1 m, ML = 1000 kg, Kce = 1e-11 m⁵/(N·s), U = 2. Every number is measured on
the exact linearization (or the nonlinear simulation) of :class:`LeverServo`.

Design (§2.3.10 b): ``Ap = U·ML·g/pLmax``, stroke ``XL/U``, so the full-stroke volume is
``V0 = Ap·XL/U``. The lever triangle is laid out so that at full stroke the cylinder is
perpendicular to the rod-pin arm (e = b = L/U, dU/dxp = 0) and the design is evaluated there,
at hydraulic null (the book linearises about null, §0.3; the weight only sizes Ap).
"""

from __future__ import annotations

import functools
import math

import control
import numpy as np
from scipy.optimize import brentq

from workbench.analysis import analyse_position_loop
from workbench.analysis.frequency import evaluate
from workbench.analysis.references import Step
from workbench.analysis.simulation import simulate
from workbench.controllers import PID, ServoController
from workbench.plants import AsymmetricCylinder, Fluid, MassLoad, ThreeWayValve
from workbench.plants.lever_load import LeverLoad, LeverServo
from workbench.reproduction import Comparison

BULK, GRAVITY, LOAD_TRAVEL, BOOM_MASS, KCE, GEAR = 1.0e9, 9.81, 1.0, 1000.0, 1.0e-11, 2.0  # digest §3.4, ASSUMED
ARM = 2.0  # L, m: joint to centre of gravity (ASSUMED; L does not enter the §7.8 results)
ROD_MASS = 1e-3  # kg: the book neglects the piston/rod mass against ML·U²
SUPPLY, RATED_FLOW, RATED_CURRENT = 21e6, 6e-4, 0.02  # ASSUMED; they do not enter ωh or δh
TRANSDUCER = 100.0  # Kf, V/m (ASSUMED)
PRESSURES = (100e5, 200e5, 300e5)  # Fig 7-25, Pa
STEP = 0.005  # m, position step of the nonlinear simulation (ends at the design point)
SLOW_KV = 0.01  # 1/s, the slow position loop that drives the nonlinear velocity step


def boom(area: float, stroke: float, gear: float, mass: float = BOOM_MASS) -> LeverServo:
    """The §7.8 boom: three-way valve (rod side at the constant supply pressure, pR of Fig 7-22), bore ``area``,
    no dead volume (VL = Ap·xp), lever ``b = L/gear``, ``a = 2b``, perpendicular at ``xp = stroke``.

    The cylinder has 2 % over-travel beyond ``stroke`` so that a simulated step can end at the design point.
    """
    rod = ARM / gear
    lever = LeverLoad(mass=mass, arm_length=ARM, base_distance=2 * rod, rod_distance=rod,
                      retracted_length=math.sqrt(3.0) * rod - stroke)
    return LeverServo(
        valve=ThreeWayValve(rated_flow=RATED_FLOW, rated_current=RATED_CURRENT, centre_leakage=KCE),
        actuator=AsymmetricCylinder(piston_area=area, area_ratio=0.5, stroke=1.02 * stroke,
                                    line_volume_b=1e-4),
        load=MassLoad(mass=ROD_MASS), fluid=Fluid(bulk_modulus=BULK), supply_pressure=SUPPLY,
        transducer_gain=TRANSDUCER, lever=lever)


def designed_for(max_load_pressure: float, gear: float = GEAR, mass: float = BOOM_MASS) -> tuple[LeverServo, float]:
    """§2.3.10 b: Ap = U·ML·g/pLmax, stroke XL/U; returns (servo, design position = full stroke)."""
    stroke = LOAD_TRAVEL / gear
    return boom(gear * mass * GRAVITY / max_load_pressure, stroke, gear, mass), stroke


def closed_forms(max_load_pressure: float) -> dict[str, float]:
    """The book's ωh, δh and δh·ωh for the pLmax design (§2.3.10 b, with ML in the product, digest §6.1)."""
    omega = math.sqrt(BULK * GRAVITY / (LOAD_TRAVEL * max_load_pressure))
    area = GEAR * BOOM_MASS * GRAVITY / max_load_pressure
    delta = KCE * GEAR / (2 * area) * math.sqrt(BULK * max_load_pressure / (LOAD_TRAVEL * GRAVITY))
    return {"omega_h": omega, "delta_h": delta, "product": KCE * BULK * max_load_pressure /
            (2 * BOOM_MASS * GRAVITY * LOAD_TRAVEL)}


def measured(servo: LeverServo, position: float) -> dict[str, float]:
    """ωh, δh, their product, Kce and Kqi at hydraulic null at ``position``."""
    c = servo.characteristics(servo.operating_point(position=position))
    return {"omega_h": c.omega_h, "delta_h": c.delta_h, "product": c.omega_h * c.delta_h, "K_ce": c.K_ce,
            "K_qi": c.K_qi, "gear": float(servo.lever.gear_ratio(position))}


def velocity_step(servo: LeverServo, position: float, times: np.ndarray) -> np.ndarray:
    """Piston velocity after a unit valve-current step, linear model (the Gh(s) response, Fig 7-25), m/s per A."""
    plant = servo.linearize(servo.operating_point(position=position))
    velocity = plant[plant.output_labels.index("velocity"), plant.input_labels.index("current")]
    return control.step_response(velocity, times).outputs


def velocity_overshoot(servo: LeverServo, position: float) -> float:
    """Overshoot of the piston velocity after a valve-current step, linear model."""
    y = velocity_step(servo, position, np.linspace(0.0, 5.0, 50001))
    return float(y.max() / y[-1] - 1.0)


@functools.cache
def simulated_velocity_step(max_load_pressure: float) -> tuple[np.ndarray, np.ndarray]:
    """Time (s) and normalised piston velocity of the pLmax design on the nonlinear model.

    A position step under a slow P loop (Kv = SLOW_KV ≪ δh·ωh) commands a current step
    ``Kp·STEP`` that decays as exp(−Kv·t); the velocity divided by that envelope is the
    cylinder-load step response.
    """
    servo, position = designed_for(max_load_pressure)
    c = servo.characteristics(servo.operating_point(position=position))
    controller = ServoController(pid=PID(kp=SLOW_KV * servo.actuator.piston_area / c.K_qi))  # A/m
    response = simulate(servo, controller, Step(amplitude=STEP, initial=position - STEP), 1.5, output_interval=2e-4)
    envelope = SLOW_KV * STEP * np.exp(-SLOW_KV * response.time)
    return response.time, response.output("velocity") / envelope


def simulated_velocity_overshoot(max_load_pressure: float) -> float:
    """Overshoot of :func:`simulated_velocity_step`."""
    return float(simulated_velocity_step(max_load_pressure)[1].max() - 1.0)


def amplitude_margin(servo: LeverServo, position: float, loop_gain: float) -> float:
    """Am of the P position loop with Kv = ``loop_gain`` at ``position``, dB."""
    point = servo.operating_point(position=position)
    c = servo.characteristics(point)
    amplifier = loop_gain * servo.actuator.piston_area / (c.K_qi * servo.transducer_gain)
    loop = analyse_position_loop(servo, amplifier, point).loop.open_loop
    # the phase crossover lies at ωh, which here is exactly a point of frequency_grid (its lowest non-zero
    # pole magnitude × 1e3), where refined_roots misses the sign change; bracket it directly instead
    crossover = brentq(lambda w: evaluate(loop, w)[0].imag, 0.5 * c.omega_h, 2.0 * c.omega_h)
    return -20 * math.log10(abs(evaluate(loop, crossover)[0]))


def comparisons() -> list[Comparison]:
    rows: list[Comparison] = []
    # (a) gearing, fixed cylinder and volume (Fig 7-22): ωh ∝ 1/U, δh ∝ U, δh·ωh = Kce·βe/(2VL)
    area, stroke = 1.962e-3, 0.25
    by_gear = {gear: measured(boom(area, stroke, gear), stroke) for gear in (1.0, 2.0, 4.0)}
    volume = area * stroke
    for gear in (2.0, 4.0):
        ratio = gear / 1.0
        rows += [
            Comparison(f"§7.8a U = {gear:g} vs 1: ωh ratio (∝ 1/U)", 1 / ratio,
                       by_gear[gear]["omega_h"] / by_gear[1.0]["omega_h"], tolerance=1e-4,
                       note="§2.3.10 a, text: 'an increase of the gear gives a reduced ωh'"),
            Comparison(f"§7.8a U = {gear:g} vs 1: δh ratio (∝ U)", ratio,
                       by_gear[gear]["delta_h"] / by_gear[1.0]["delta_h"], tolerance=1e-4,
                       note="§2.3.10 a: '... but an increased δh'"),
            Comparison(f"§7.8a U = {gear:g}: δh·ωh = Kce·βe/(2VL)", KCE * BULK / (2 * volume),
                       by_gear[gear]["product"], "1/s", tolerance=1e-4,
                       note="§2.3.10 a: independent of U (KL ≫ Kh); closed form evaluated, derived, not printed"),
        ]
    # Fig 7-22: the gear, and so ωh and δh, vary with xp; the model against the §2.3.10 a formulas
    servo, full = designed_for(PRESSURES[0])
    for fraction in (0.25, 0.5):
        position = fraction * full
        local, volume = measured(servo, position), servo.actuator.chamber_volumes(position)[0]
        area, gear = servo.actuator.piston_area, local["gear"]
        rows += [
            Comparison(f"§7.8a xp = {fraction:g}·stroke (U = {gear:.3f}): ωh = (1/U)·√(βe·Ap²/(VL·ML))",
                       math.sqrt(BULK * area**2 / (volume * BOOM_MASS)) / gear, local["omega_h"], "rad/s",
                       tolerance=1e-4, note="closed form at the local gear U(xp) = L/e(xp); derived, not printed"),
            Comparison(f"§7.8a xp = {fraction:g}·stroke: δh = U·(Kce/(2Ap))·√(βe·ML/VL)",
                       gear * KCE / (2 * area) * math.sqrt(BULK * BOOM_MASS / volume), local["delta_h"],
                       tolerance=1e-4, note="derived, not printed"),
        ]
    # (b) cylinder designed for pLmax (Figs 7-23/7-24)
    designs = {p: designed_for(p) for p in PRESSURES}
    values = {p: measured(*designs[p]) for p in PRESSURES}
    for p in PRESSURES:
        bar = p / 1e5
        book = closed_forms(p)
        rows += [
            Comparison(f"§7.8b {bar:g} bar: ωh = √(βe·g/(XL·pLmax))", book["omega_h"], values[p]["omega_h"], "rad/s",
                       tolerance=1e-4, note="closed form of §2.3.10 b on the §3.4 fixture; derived, not printed"),
            Comparison(f"§7.8b {bar:g} bar: δh = (Kce·U/(2Ap))·√(βe·pLmax/(XL·g))", book["delta_h"],
                       values[p]["delta_h"], tolerance=1e-4, note="derived, not printed"),
            Comparison(f"§7.8b {bar:g} bar: δh·ωh = Kce·βe·pLmax/(2·ML·g·XL)", book["product"], values[p]["product"],
                       "1/s", tolerance=1e-4,
                       note="the book prints Mt (= ML·U²) for ML; Mt would give a product U² = 4 times smaller "
                            "(digest §6.1); derived, not printed"),
            Comparison(f"§7.8b {bar:g} bar: the same with the book's printed Mt", book["product"] / GEAR**2,
                       values[p]["product"], "1/s", tolerance=1e-4,
                       note="not ok by design: the printed Mt is a misprint for ML (digest §2.3.10 b, §6.1)"),
        ]
    fixture = {100e5: (31.32, 0.163, 5.10), 200e5: (22.15, 0.460, 10.19), 300e5: (18.08, 0.846, 15.29)}
    for p, (omega, delta, product) in fixture.items():
        rows += [Comparison(f"§3.4 fixture {p / 1e5:g} bar: {name}", value, values[p][key], unit, tolerance=5e-3,
                            note="digest §3.4 synthetic fixture (ASSUMED parameters), derived, not printed")
                 for name, value, key, unit in (("ωh", omega, "omega_h", "rad/s"), ("δh", delta, "delta_h", ""),
                                                ("δh·ωh", product, "product", "1/s"))]
    base = values[PRESSURES[0]]
    for p, omega_ratio, delta_ratio, product_ratio in zip(PRESSURES[1:], (0.7071, 0.5774), (2.828, 5.196), (2, 3)):
        bar = p / 1e5
        rows += [
            Comparison(f"N9 {bar:g}/100 bar: ωh ratio (∝ pLmax^-1/2)", omega_ratio,
                       values[p]["omega_h"] / base["omega_h"], tolerance=1e-3,
                       note="digest §3.2 N9 implied ratio; derived, not printed"),
            Comparison(f"N8/N9 {bar:g}/100 bar: δh ratio (∝ pLmax^3/2)", delta_ratio,
                       values[p]["delta_h"] / base["delta_h"], tolerance=1e-3,
                       note="the power 3/2 is printed (N8); the ratio is derived"),
            Comparison(f"N8/N9 {bar:g}/100 bar: δh·ωh ratio = Kv allowed ratio (∝ pLmax)", product_ratio,
                       values[p]["product"] / base["product"], tolerance=1e-3,
                       note="∝ pLmax printed (N8); Kv = δh·ωh at Am = 6 dB (§0.3)"),
        ]
    logs = np.log(np.array(PRESSURES))
    for key, power, label in (("omega_h", -0.5, "ωh"), ("delta_h", 1.5, "δh"), ("product", 1.0, "δh·ωh")):
        slope = float(np.polyfit(logs, np.log([values[p][key] for p in PRESSURES]), 1)[0])
        rows.append(Comparison(f"N8: exponent of pLmax in {label} (100–300 bar fit)", power, slope, tolerance=1e-6,
                               note="printed for δh (3/2) and δh·ωh (1) in §7.8; ωh's −1/2 follows from its printed "
                                    "closed form"))
    other_gear, heavier = measured(*designed_for(200e5, gear=4.0)), measured(*designed_for(200e5, mass=2 * BOOM_MASS))
    rows += [
        Comparison("§7.8b 200 bar: ωh with U = 4 over U = 2 (independent of U)", 1.0,
                   other_gear["omega_h"] / values[200e5]["omega_h"], tolerance=1e-4, note="§2.3.10 b, printed"),
        Comparison("§7.8b 200 bar: ωh with ML = 2000 over 1000 kg (independent of ML)", 1.0,
                   heavier["omega_h"] / values[200e5]["omega_h"], tolerance=1e-4, note="§2.3.10 b, printed"),
        Comparison("§7.8b 200 bar: δh with U = 4 over U = 2 (independent of U)", 1.0,
                   other_gear["delta_h"] / values[200e5]["delta_h"], tolerance=1e-4,
                   note="δh = (Kce·pLmax/(2·ML·g))·√(βe·pLmax/(XL·g)); derived, not printed"),
        Comparison("§7.8b 200 bar: δh with ML = 2000 over 1000 kg (∝ 1/ML)", 0.5,
                   heavier["delta_h"] / values[200e5]["delta_h"], tolerance=1e-4, note="derived, not printed"),
    ]
    # Fig 7-25: 'less oscillations when the max load pressure is increased'
    linear = [velocity_overshoot(*designs[p]) for p in PRESSURES]
    simulated = [simulated_velocity_overshoot(p) for p in PRESSURES]
    for p, lin, sim in zip(PRESSURES, linear, simulated):
        delta = values[p]["delta_h"]
        second_order = math.exp(-math.pi * delta / math.sqrt(1 - delta**2))
        rows += [
            Comparison(f"Fig 7-25 {p / 1e5:g} bar: velocity step overshoot, linear", second_order, lin, tolerance=1e-3,
                       note="current → velocity step (the digest's ASSUMED Fig 7-25 signal) vs exp(−πδh/√(1−δh²)); "
                            "derived, not printed"),
            Comparison(f"Fig 7-25 {p / 1e5:g} bar: velocity step peak/final, nonlinear simulation",
                       1 + second_order, 1 + sim, tolerance=5e-3, note=f"slow P loop Kv = {SLOW_KV:g} 1/s, {STEP * 1e3:g} mm step, velocity over "
                                            "the loop's exp(−Kv·t) envelope; derived, not printed"),
            Comparison(f"§7.8b {p / 1e5:g} bar: Am at Kv = δh·ωh", 6.0, amplitude_margin(*designs[p], values[p]["product"]),
                       "dB", note="Kv allowed = δh·ωh ∝ pLmax (§0.3 rule, N8); exactly 6.02 dB"),
        ]
    for label, series in (("linear", linear), ("nonlinear simulation", simulated)):
        rows.append(Comparison.claim(f"Fig 7-25: fewer oscillations as pLmax rises 100 → 200 → 300 bar ({label})",
                                     series[0] > series[1] > series[2],
                                     note="§2.3.10 b text; overshoots " + ", ".join(f"{v:.4f}" for v in series)))
    return rows


def figures() -> list:
    """Fig 7-24: ωh, δh and δh·ωh of the pLmax design against pLmax (model and §2.3.10 b closed forms);
    Fig 7-25: the cylinder-load velocity step responses for 100, 200 and 300 bar (linear and nonlinear)."""
    from workbench.report.figures import Curve, Panel, panels_figure
    sweep = np.linspace(50e5, 350e5, 31)
    model = [measured(*designed_for(p)) for p in sweep]
    book = [closed_forms(p) for p in sweep]
    bar = sweep / 1e5
    panels = [Panel(label, [Curve("model (exact linearization)", bar, [m[key] for m in model]),
                            Curve("closed form §2.3.10 b", bar, [b[key] for b in book], "--")])
              for label, key in (("ωh [rad/s]", "omega_h"), ("δh", "delta_h"), ("δh·ωh [1/s]", "product"))]
    scaling = panels_figure(panels, "maximum load pressure pLmax [bar]")
    times = np.linspace(0.0, 1.5, 3001)
    curves = []
    for p in PRESSURES:
        linear = velocity_step(*designed_for(p), times)
        curves.append(Curve(f"{p / 1e5:g} bar, linear", times, linear / linear[-1]))
        time, velocity = simulated_velocity_step(p)
        curves.append(Curve(f"{p / 1e5:g} bar, nonlinear simulation", time, velocity, ":"))
    steps = panels_figure([Panel("piston velocity / final value", curves)], "time [s]")
    return [("Fig 7-24: ωh, δh and δh·ωh of the cylinder designed for pLmax, against pLmax", scaling),
            ("Fig 7-25: velocity step responses of the cylinder load for pLmax = 100, 200 and 300 bar", steps)]


if __name__ == "__main__":
    for comparison in comparisons():
        row = comparison.row()
        print(f"{row['quantity']:78s} {row['published']:10.4g} {row['computed']:10.4g} {'ok' if row['ok'] else 'NO'}")
