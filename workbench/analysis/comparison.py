"""Controllers side by side on the same nonlinear plant: tracking, disturbance rejection, valve effort.

Each contender runs every case on the nonlinear servo, each with its own simulator: continuous
controllers by :func:`~workbench.analysis.simulation.simulate` (CVODES), sampled MPCs by
:func:`~workbench.analysis.receding_horizon.simulate_receding_horizon`. The cases are a sine and a
smoothed trapezoidal motion (both C³, so the backstepping feed-forward is defined) and a load-force
step while holding position. Every number is measured on those simulations; margins are those of
each law's local linearization where one exists (the certified analysis of
:func:`~workbench.analysis.closed_loop.analyse_loop`).
"""

from __future__ import annotations

import math
import time as clock
from collections.abc import Callable
from dataclasses import dataclass, replace

import numpy as np

from workbench.analysis.closed_loop import analyse_loop
from workbench.analysis.receding_horizon import simulate_receding_horizon
from workbench.analysis.references import Constant, Sine, Step, TrapezoidalProfile
from workbench.analysis.simulation import TimeResponse, simulate
from workbench.analysis.tracking import SmoothedTrapezoidalProfile, tracking_metrics
from workbench.errors import ParameterError
from workbench.plants.base import OperatingPoint
from workbench.plants.servo import ValveControlledServo


@dataclass(frozen=True)
class Case:
    """One test of the comparison.

    Attributes
    ----------
    name : str
    description : str
    reference : profile
        Position command, m (C³ for the backstepping controllers).
    load_force : profile
        N.
    duration : float
        s.
    window_start : float
        Metrics from this time on, s (after the start-up transient of a sine).
    """

    name: str
    description: str
    reference: object
    load_force: object
    duration: float
    window_start: float = 0.0
    plant: ValveControlledServo | None = None


def with_model_errors(servo: ValveControlledServo, bulk_modulus: float, leakage: float) -> ValveControlledServo:
    """``servo`` with its bulk modulus and its laminar leakage (valve centre and actuator internal and external)
    scaled by these factors: the plant a controller designed on the nominal ``servo`` meets."""
    actuator = servo.actuator
    return replace(
        servo, fluid=replace(servo.fluid, bulk_modulus=servo.fluid.bulk_modulus * bulk_modulus),
        valve=replace(servo.valve, centre_leakage=servo.valve.centre_leakage * leakage),
        actuator=replace(actuator, internal_leakage=actuator.internal_leakage * leakage,
                         external_leakage=actuator.external_leakage * leakage))


def on_plant_with_errors(case: Case, servo: ValveControlledServo, bulk_modulus: float, leakage: float) -> Case:
    """``case`` run on :func:`with_model_errors` of ``servo`` (the controllers keep their nominal models)."""
    label = f"βe ×{bulk_modulus:g}, leakage ×{leakage:g}"
    return replace(case, name=f"{case.name}, {label}", description=f"{case.description}; plant {label}",
                   plant=with_model_errors(servo, bulk_modulus, leakage))


def sine_case(position: float, amplitude: float, frequency_hz: float, duration: float) -> Case:
    """A sine about ``position`` starting at rest (phase −90°), metrics after the first half period."""
    reference = Sine(amplitude=amplitude, frequency=2 * math.pi * frequency_hz, offset=position, phase=-math.pi / 2)
    return Case("sine", f"{amplitude * 1e3:g} mm sine at {frequency_hz:g} Hz about {position:g} m, from rest",
                reference, Constant(0.0), duration, window_start=min(0.5 / frequency_hz, duration / 2))


def trapezoid_case(position: float, distance: float, max_velocity: float, max_acceleration: float,
                   smoothing_time: float, duration: float) -> Case:
    """A point-to-point move from ``position`` with rounded acceleration corners (C⁴)."""
    profile = TrapezoidalProfile(distance=distance, max_velocity=max_velocity, max_acceleration=max_acceleration,
                                 initial=position)
    return Case("trapezoid", f"{distance * 1e3:g} mm move at {max_velocity:g} m/s, {max_acceleration:g} m/s² "
                f"(corners rounded over {smoothing_time * 1e3:g} ms)",
                SmoothedTrapezoidalProfile(profile, smoothing_time=smoothing_time), Constant(0.0), duration)


def load_step_case(position: float, force: float, at: float, duration: float) -> Case:
    """Hold ``position`` against a load-force step of ``force`` N at ``at`` s."""
    return Case("load_step", f"hold {position:g} m against a {force / 1e3:g} kN load step at {at:g} s",
                Constant(position), Step(force, time=at), duration)


@dataclass(frozen=True)
class Contender:
    """A controller in the comparison.

    Attributes
    ----------
    name : str
        Label in tables and figures.
    kind : str
        E.g. ``"ServoController"``, ``"BacksteppingSlidingMode"``, ``"LinearMPC"``.
    build : callable
        ``case -> controller``: a continuous Controller, or a stepped one (``sample_time``,
        ``reset()``, ``step(state, reference)``) when ``stepped``.
    stepped : bool
    parameters : dict
        What the report lists for it (SI values).
    """

    name: str
    kind: str
    build: Callable[[Case], object]
    stepped: bool = False
    parameters: dict | None = None


def fixed(name: str, controller) -> Contender:
    """A continuous controller that takes the reference as a signal (a ServoController)."""
    return Contender(name, type(controller).__name__, lambda case: controller,
                     parameters={p.name: p.value for p in controller.parameters})


def carrying_reference(name: str, controller) -> Contender:
    """A controller that carries its reference (the backstepping laws): rebuilt with each case's reference."""
    return Contender(name, type(controller).__name__, lambda case: replace(controller, reference=case.reference),
                     parameters={p.name: p.value for p in controller.parameters})


def stepped(name: str, kind: str, make: Callable[[], object], parameters: dict) -> Contender:
    """A sampled controller with memory (an MPC), built afresh for each case by ``make()``."""
    return Contender(name, kind, lambda case: make(), stepped=True, parameters=parameters)


@dataclass(frozen=True)
class Outcome:
    """One contender in one case: the measures and the response they were taken from.

    Attributes
    ----------
    rms_error, max_error : float
        Position error in the case's window, m.
    rms_current, peak_current : float
        A.
    current_variation : float
        A/s.
    chattering : float
        Share of current energy above 50 Hz.
    pressure_range : (float, float)
        Lowest and highest chamber pressure, Pa.
    wall_time : float
        Simulation wall time, s.
    softened : int
        MPC samples whose constraints were softened (0 for other controllers).
    response : TimeResponse
    """

    contender: str
    case: str
    rms_error: float
    max_error: float
    rms_current: float
    peak_current: float
    current_variation: float
    chattering: float
    pressure_range: tuple[float, float]
    wall_time: float
    softened: int
    response: TimeResponse

    def row(self) -> dict:
        """The results.json row (the response is reported through :func:`comparison_series`)."""
        return {"controller": self.contender, "case": self.case, "rms_error_m": self.rms_error,
                "max_error_m": self.max_error, "rms_current_A": self.rms_current, "peak_current_A": self.peak_current,
                "current_variation_A_per_s": self.current_variation, "chattering": self.chattering,
                "min_pressure_Pa": self.pressure_range[0], "max_pressure_Pa": self.pressure_range[1],
                "softened_samples": self.softened, "wall_time_s": self.wall_time}


def run(servo: ValveControlledServo, contender: Contender, case: Case) -> Outcome:
    """Simulate ``contender`` in ``case`` on the nonlinear ``servo`` and measure it."""
    controller = contender.build(case)
    servo = case.plant or servo
    start = clock.perf_counter()
    if contender.stepped:
        response = simulate_receding_horizon(servo, controller, case.reference, case.duration,
                                             load_force=case.load_force)
        softened = sum(bool(getattr(step, "softened", ())) for step in response.steps)
    else:
        response = simulate(servo, controller, case.reference, case.duration, load_force=case.load_force,
                            output_interval=1e-3)
        softened = 0
    elapsed = clock.perf_counter() - start
    metrics = tracking_metrics(response, start=case.window_start)
    pressures = np.concatenate([response.output(name) for name in ("pressure_a", "pressure_b")
                                if name in response.output_names])
    window = response.time >= case.window_start
    return Outcome(contender.name, case.name, metrics.rms_error, metrics.max_error, metrics.rms_current,
                   float(np.max(np.abs(response.output("current")[window]))), metrics.current_variation,
                   metrics.high_frequency_fraction, (float(pressures.min()), float(pressures.max())), elapsed,
                   softened, response)


def local_margins(servo: ValveControlledServo, contender: Contender, case: Case, point: OperatingPoint) -> dict | None:
    """Gain and phase margin (dB, deg) of the contender's law linearized at ``point``; ``None`` for a
    stepped controller (a constrained QP has no single linearization)."""
    if contender.stepped:
        return None
    analysis = analyse_loop(servo, contender.build(case), point)
    return {"gain_margin_db": analysis.gain_margin.value_db, "phase_margin_deg": analysis.phase_margin.value_deg,
            "stable": analysis.stable}


@dataclass(frozen=True)
class ControllerComparison:
    """Every contender in every case."""

    cases: tuple[Case, ...]
    contenders: tuple[Contender, ...]
    outcomes: tuple[Outcome, ...]
    margins: dict

    def outcome(self, contender: str, case: str) -> Outcome:
        return next(o for o in self.outcomes if o.contender == contender and o.case == case)

    def ratio(self, baseline: str, contender: str, case: str) -> float:
        """RMS error of ``baseline`` over that of ``contender`` in ``case`` (> 1: the contender tracks better)."""
        return self.outcome(baseline, case).rms_error / self.outcome(contender, case).rms_error


def compare(servo: ValveControlledServo, contenders: tuple[Contender, ...], cases: tuple[Case, ...],
            point: OperatingPoint) -> ControllerComparison:
    """Run every contender in every case; margins of the local linearizations at ``point``."""
    names = [c.name for c in contenders]
    if len(set(names)) != len(names):
        raise ParameterError("contenders", names, "distinct names", "compare")
    outcomes = tuple(run(servo, contender, case) for case in cases for contender in contenders)  # by case
    margins = {c.name: local_margins(servo, c, cases[0], point) for c in contenders}
    return ControllerComparison(tuple(cases), tuple(contenders), outcomes, margins)


def comparison_series(comparison: ControllerComparison, points: int = 600) -> dict:
    """Time, error and current of every outcome on a common grid per case, for the report figures (mm, mA)."""
    series = {}
    for case in comparison.cases:
        grid = np.linspace(0.0, case.duration, points)
        block = {"time_s": grid.tolist(), "controllers": {}}
        for contender in comparison.contenders:
            response = comparison.outcome(contender.name, case.name).response
            error = response.output("position") - response.reference
            block["controllers"][contender.name] = {
                "error_mm": np.interp(grid, response.time, 1e3 * error).tolist(),
                "current_mA": np.interp(grid, response.time, 1e3 * response.output("current")).tolist()}
        series[case.name] = {"description": case.description, **block}
    return series
