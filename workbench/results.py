"""results.json: the certified outcome of a design run, documented in ``workbench/report/schema.md``.

Everything here is computed from the final design by the independent analysis (and the
nonlinear simulation for the step response); the report renders this dictionary and nothing else.
"""

from __future__ import annotations

import dataclasses
import datetime
import importlib.metadata
import math
import platform

import control
import numpy as np

from workbench import __version__
from workbench.analysis.closed_loop import POSITION_FEEDBACK, LoopAnalysis, LoopMargins
from workbench.analysis.frequency import peak, sample_time, to_continuous
from workbench.analysis.plot_grid import adaptive_response
from workbench.analysis.simulation import TimeResponse
from workbench.design import Design, parameter_units
from workbench.reproduction import Comparison
from workbench.specs.base import Verdict
from workbench.specs.frequency import LOWEST_FREQUENCY
from workbench.tuning.problem import Scenario, TuningResult, linear_step
from workbench.tuning.studies import MonteCarloResult

SCHEMA = "workbench.results/1"
DEPENDENCIES = ("casadi", "control", "numpy", "scipy", "cvxpy", "osqp", "matplotlib", "pint", "jinja2")


def _parameters(obj) -> dict:
    """Nested SI parameters of a frozen dataclass (plant parts), with a ``kind`` for each part."""
    result = {"kind": type(obj).__name__}
    for field in dataclasses.fields(obj):
        value = getattr(obj, field.name)
        if dataclasses.is_dataclass(value):
            result[field.name] = _parameters(value)
        elif isinstance(value, (int, float, str, bool, tuple)) or value is None:
            result[field.name] = value
    return result


def _trimmed(coefficients) -> list[float]:
    """Polynomial coefficients without the round-off leading terms of a state-space → transfer-function conversion
    (below 1e-12 of the largest)."""
    values = np.asarray(coefficients, dtype=float)
    values = np.where(np.abs(values) < 1e-12 * np.abs(values).max(initial=0.0), 0.0, values)
    return np.trim_zeros(values, "f").tolist() or [0.0]


def _lti_parameters(plant: control.StateSpace) -> dict:
    """An LTI plant as its transfer function current → position (highest power first) and its poles."""
    transfer = control.ss2tf(plant[plant.output_labels.index("position"), plant.input_labels.index("current")])
    poles = plant.poles()
    return {"kind": "lti", "order": int(plant.nstates), "numerator": _trimmed(transfer.num[0][0]),
            "denominator": _trimmed(transfer.den[0][0]),
            "poles": [float(p.real) if p.imag == 0 else [float(p.real), float(p.imag)] for p in poles]}


def _margins(margins: LoopMargins) -> dict:
    return {"gain_margin_db": margins.gain.value_db, "gain_margin_frequency_rad_s": margins.gain.frequency,
            "gain_reduction_margin_db": margins.gain.reduction_db,
            "gain_reduction_frequency_rad_s": margins.gain.reduction_frequency,
            "phase_margin_deg": margins.phase.value_deg, "phase_margin_frequency_rad_s": margins.phase.frequency}


def loop_summary(analysis: LoopAnalysis) -> dict:
    """The loop measures: margins at every loop-breaking point, and the headline margins, the smallest over
    the points (``gain_margin_at``/``phase_margin_at`` name where)."""
    margins = {point: analysis.margins(point) for point in analysis.loop_points}
    gain_at = min(margins, key=lambda point: margins[point].gain.worst_db)
    phase_at = min(margins, key=lambda point: margins[point].phase.value_deg)
    loaded = analysis.has_load_input  # without one (an LTI model) the stiffness is not defined: null, not NaN
    low_stiffness = analysis.minimum_stiffness(LOWEST_FREQUENCY, LOWEST_FREQUENCY)[0] if loaded else None
    return {"K_v": analysis.K_v, "gain_margin_db": margins[gain_at].gain.worst_db,
            "gain_margin_frequency_rad_s": _worst_gain_frequency(margins[gain_at]), "gain_margin_at": gain_at,
            "phase_margin_deg": margins[phase_at].phase.value_deg,
            "phase_margin_frequency_rad_s": margins[phase_at].phase.frequency, "phase_margin_at": phase_at,
            "margins": {point: _margins(value) for point, value in margins.items()},
            "bandwidth_rad_s": analysis.bandwidth, "feedback_bandwidth_rad_s": analysis.feedback_bandwidth,
            "static_stiffness_N_per_m": analysis.static_stiffness if loaded else None,
            "low_frequency_stiffness_N_per_m": low_stiffness, "low_frequency_rad_s": LOWEST_FREQUENCY,
            "stable": analysis.stable}


def _worst_gain_frequency(margins: LoopMargins) -> float:
    gain = margins.gain
    return gain.frequency if gain.value_db <= gain.reduction_db else gain.reduction_frequency


def _frequency_series(analysis: LoopAnalysis, point: str = "valve_input") -> tuple[np.ndarray, np.ndarray]:
    """The loop broken at ``point`` on a grid for the figures (:func:`~workbench.analysis.plot_grid.adaptive_response`,
    centred on that point's crossovers)."""
    margins = analysis.margins(point)
    anchors = (margins.gain.frequency, margins.gain.reduction_frequency, margins.phase.frequency)
    return adaptive_response(analysis.loop.broken_at(point), anchors)


def _sensitivity(analysis: LoopAnalysis) -> dict:
    """|S| and |T| (dB) of the loop broken at the position feedback, with its peak Ms (refined as the
    ``sensitivity_peak`` spec certifies it) and its −3 dB bandwidth."""
    omega, response = _frequency_series(analysis, POSITION_FEEDBACK)
    sensitivity, complementary = 1.0 / np.abs(1.0 + response), np.abs(response / (1.0 + response))
    ms, where = peak(analysis.loop.broken_at(POSITION_FEEDBACK), lambda value: 1.0 / abs(1.0 + value))
    return {"omega_rad_s": omega, "sensitivity_db": 20 * np.log10(sensitivity),
            "complementary_db": 20 * np.log10(complementary), "point": POSITION_FEEDBACK,
            "peak_db": 20 * math.log10(ms), "peak_frequency_rad_s": where, "bandwidth_rad_s": analysis.feedback_bandwidth}


def _pole_zero(analysis: LoopAnalysis) -> dict:
    """Closed-loop poles (every state of the loop) and the zeros of reference → position, as s-plane values
    (a sampled loop's mapped by s = ln(z)/Ts)."""
    system = analysis.loop.system
    poles = to_continuous(system, system.poles())
    zeros = to_continuous(system, analysis.loop.channel("position", "reference").zeros())
    zeros = zeros[np.isfinite(zeros)]
    return {"poles_real": poles.real, "poles_imag": poles.imag, "zeros_real": zeros.real, "zeros_imag": zeros.imag,
            "sampled": bool(sample_time(system))}


def _bode(analysis: LoopAnalysis, point: str = "valve_input") -> dict:
    """ω, |L| in dB and the unwrapped phase of a loop, thinned for the figures."""
    omega, response = _frequency_series(analysis, point)
    return {"omega_rad_s": omega, "magnitude_db": 20 * np.log10(np.abs(response)),
            "phase_deg": np.degrees(np.unwrap(np.angle(response)))}


def _step_signals(nonlinear: TimeResponse, servo) -> dict:
    """The valve current and both chamber pressures of the nonlinear step, with the rated current and the supply
    pressure they are limited by (empty without a nonlinear servo)."""
    if servo is None or nonlinear is None or "pressure_a" not in nonlinear.output_names:
        return {"current_A": [], "pressure_a_Pa": [], "pressure_b_Pa": [], "rated_current_A": None,
                "supply_pressure_Pa": None}
    return {"current_A": nonlinear.output("current"), "pressure_a_Pa": nonlinear.output("pressure_a"),
            "pressure_b_Pa": nonlinear.output("pressure_b"), "rated_current_A": servo.valve.rated_current,
            "supply_pressure_Pa": servo.supply_pressure}


#: points of the ωh-over-the-stroke curve, and the share of the stroke kept from either end stop
STROKE_POINTS, STROKE_END = 201, 0.02


def _stroke(design: Design) -> dict:
    """√(K_h/M_t) over the stroke (Rydberg eq. 4-26a) with its minimum and the design's positions, when the design
    was sized or uses several positions (empty otherwise, and for a plant without a finite stroke)."""
    servo = design.servo
    if servo is None or not (design.sizing is not None or len(design.positions) > 1):
        return {"position_m": []}
    low, high = servo.actuator.position_range
    if not math.isfinite(high - low):
        return {"position_m": []}
    positions = np.linspace(low + STROKE_END * (high - low), high - STROKE_END * (high - low), STROKE_POINTS)
    omega = [math.sqrt(servo.hydraulic_spring(x) / servo.equivalent_mass(x)) for x in positions]
    lowest = servo.minimum_resonance()
    return {"position_m": positions, "omega_h_rad_s": omega, "minimum_position_m": lowest.position,
            "minimum_rad_s": lowest.omega_h, "positions_m": list(design.positions),
            "position_unit": servo.actuator.position_unit}


def series(design: Design, scenarios: tuple[Scenario, ...], analyses: list[LoopAnalysis],
           nonlinear: TimeResponse, worst: int = 0) -> dict:
    """Figure data: Bode and Nyquist of the worst scenario's loop broken at the point of its smallest gain
    margin (with that point's margins), the step (linear vs ``nonlinear``, that scenario's simulated test
    step), dynamic stiffness."""
    nominal, analysis = scenarios[worst], analyses[worst]
    point = loop_summary(analysis)["gain_margin_at"]
    _, response = _frequency_series(analysis, point)
    margins = _margins(analysis.margins(point))
    bode = {**_bode(analysis, point), "scenario": nominal.name, "point": point,
            **{key: margins[key] for key in ("phase_margin_deg", "phase_margin_frequency_rad_s")},
            "gain_margin_db": analysis.margins(point).gain.worst_db,
            "gain_margin_frequency_rad_s": _worst_gain_frequency(analysis.margins(point))}
    start = 0.0 if nominal.point is None else float(nominal.point.state[0])
    if nonlinear is None:  # an LTI plant has no nonlinear model: its step is the certificate's exact linear one
        run = linear_step(analysis, design.step, design.duration)
        times, reference, linear = run.time, run.reference, run.output("position")
    else:
        times, reference = nonlinear.time, nonlinear.reference - start
        linear = control.forced_response(analysis.loop.channel("position", "reference"), T=times,
                                         U=np.full(times.size, design.step)).outputs
    overshoot = next((s.limit for s in design.specs if s.kind == "overshoot"), None)
    stiffness_limit = next((s.limit for s in design.specs if s.kind == "static_stiffness"), None)
    stiffness_omega = np.logspace(-1, 4, 300)
    scenario_bode = []
    if len(scenarios) > 1:
        scenario_bode = [{"name": scenario.name, **_bode(other, point)} for scenario, other in zip(scenarios, analyses)]
    return {
        "bode": bode,
        "nyquist": {"real": response.real, "imag": response.imag},
        "step": {"time_s": times, "reference_m": reference, "linear_m": linear,
                 "nonlinear_m": [] if nonlinear is None else nonlinear.output("position") - start,
                 "output_unit": "m" if nominal.servo is not None else "",
                 "overshoot_limit": overshoot,
                 "settling_band": 0.02, **_step_signals(nonlinear, nominal.servo)},
        "sensitivity": _sensitivity(analysis),
        "pole_zero": _pole_zero(analysis),
        "stroke": _stroke(design),
        "stiffness": {"omega_rad_s": stiffness_omega, "stiffness_N_per_m": analysis.dynamic_stiffness(stiffness_omega),
                      "requirement_N_per_m": stiffness_limit} if analysis.has_load_input else {"omega_rad_s": []},
        "scenario_bode": scenario_bode,
    }


def _lookup(results: dict, design: Design, quantity: str):
    if design.sizing is not None and quantity in design.sizing:
        return design.sizing[quantity]
    value = results
    for part in quantity.split("."):
        if not isinstance(value, dict) or part not in value:
            return None
        value = value[part]
    return value if isinstance(value, (int, float)) else None


def reproduction(results: dict, design: Design) -> list[dict]:
    """Published vs computed rows; a row that is not ok always carries a note."""
    return [Comparison(p.quantity, p.value, _lookup(results, design, p.quantity), p.unit, p.tolerance, p.note).row()
            for p in design.published]


def comparison_block(comparison) -> dict:
    """The results' ``comparison``: cases, controllers (parameters, local margins), one row per controller and
    case, the RMS-error ratio of the design's controller over each other, and the series of the figures."""
    from workbench.analysis.comparison import comparison_series
    baseline = comparison.contenders[0].name
    return {
        "baseline": baseline,
        "cases": [{"name": c.name, "description": c.description, "duration_s": c.duration,
                   "window_start_s": c.window_start, "model_errors": c.plant is not None} for c in comparison.cases],
        "controllers": [{"name": c.name, "kind": c.kind, "parameters": c.parameters,
                         "local_margins": comparison.margins[c.name]} for c in comparison.contenders],
        "outcomes": [o.row() for o in comparison.outcomes],
        "ratios": {case.name: {c.name: comparison.ratio(baseline, c.name, case.name)
                               for c in comparison.contenders[1:]} for case in comparison.cases},
        "series": comparison_series(comparison),
    }


def _parameter(p, tolerance: float = 1e-6) -> dict:
    """A controller parameter for the results; ``at_bound`` names the bound a tuned value ended on."""
    at_bound = None
    if p.tunable:
        span = abs(p.upper - p.lower)
        if abs(p.value - p.lower) <= tolerance * max(span, abs(p.lower)):
            at_bound = "lower"
        elif abs(p.upper - p.value) <= tolerance * max(span, abs(p.upper)):
            at_bound = "upper"
    return {"name": p.name, "value": p.value, "unit": p.unit, "tunable": p.tunable, "lower": p.lower,
            "upper": p.upper, "at_bound": at_bound}


def _draw(draw) -> dict | None:
    return None if draw is None else {"index": draw.index, "parameters": draw.parameters, "passed": draw.passed,
                                      "failed": list(draw.failed), "normalized": draw.normalized}


def monte_carlo_block(study: MonteCarloResult | None, robust=None, error: str | None = None) -> dict | None:
    """The results' ``monte_carlo``: pass rate with its 95 % interval, the requirement, the worst draw, and the
    nominal design's pass rate when the design was tuned robustly."""
    if study is None and error is None:
        return None
    if study is None:
        return {"error": error, "meets_requirement": False}
    low, high = study.confidence_interval()
    block = {"draws": study.draws, "passed": study.passed, "pass_rate": study.pass_rate,
             "confidence_interval": [low, high], "required_pass_rate": study.required_pass_rate,
             "meets_requirement": study.meets_requirement, "worst_draw": _draw(study.worst_draw),
             "worst": dict(study.worst), "sensitivity": dict(study.sensitivity), "robust": None}
    if robust is not None:
        block["robust"] = {"before_pass_rate": robust.before.pass_rate, "before_passed": robust.before.passed,
                           "rounds": robust.rounds, "added": list(robust.added),
                           "training_pass_rate": robust.training_pass_rate, "message": robust.message}
    return block


def advice_block(remedies, failed: tuple[str, ...]) -> dict | None:
    """The results' ``advice``: for a design failing hard specs, each remedy tried (:mod:`workbench.advice`) with its
    certified outcome on the specs that failed."""
    if remedies is None:
        return None
    kinds = {name.split(" @ ")[0] for name in failed}
    return {"failed": list(failed), "remedies": [
        {"kind": r.kind, "change": r.change, "passed": r.passed, "still_failing": list(r.still_failing),
         "message": r.message, "values": dict(r.values),
         "verdicts": [{"kind": v.kind, "scenario": v.scenario, "value": v.value, "limit": v.limit, "unit": v.unit,
                       "passed": v.passed} for v in r.verdicts if v.hard and v.kind in kinds]}
        for r in remedies]}


def build_results(design: Design, controller, verdicts: tuple[Verdict, ...], scenarios: tuple[Scenario, ...],
                  analyses: list[LoopAnalysis], step: TimeResponse, tuning: TuningResult | None,
                  monte_carlo: MonteCarloResult | None, log: list[str], comparison=None, worst: int = 0,
                  robust=None, study_error: str | None = None, remedies=None) -> dict:
    """The results dictionary of one run (see ``workbench/report/schema.md``).

    ``worst`` is the index of the scenario the headline, the loop table and the figures show (the one
    closest to failing); ``passed`` is the worst over every scenario, loop point and Monte Carlo draw.
    """
    shown = scenarios[worst]
    servo = design.servo
    characteristics = {} if servo is None else dataclasses.asdict(servo.characteristics(shown.point))
    position, load = (0.0, 0.0) if shown.point is None else (float(shown.point.state[0]), float(shown.point.input[1]))
    parameters = [_parameter(p) for p in controller.parameters]
    monte_carlo_results = monte_carlo_block(monte_carlo, robust, study_error)
    specs_met = all(v.passed for v in verdicts if v.hard)
    results = {
        "schema": SCHEMA,
        "design": {"name": design.name, "title": design.title, "file": design.source,
                   "description": design.description},
        "plant": {"kind": "lti" if servo is None else type(servo).__name__,
                  "parameters": _lti_parameters(shown.plant) if servo is None else _parameters(servo),
                  "units": {} if servo is None else parameter_units(servo),
                  "operating_point": {"position": position, "load_force": load},
                  "characteristics": characteristics},
        "sizing": None if design.sizing is None else [dataclasses.asdict(step) for step in design.sizing.steps],
        "controller": {"kind": type(controller).__name__,
                       "structure": {"elements": [type(e).__name__ for e in controller.elements],
                                     "output_limits": controller.output_limits,
                                     "anti_windup": controller.anti_windup, "sample_time": controller.sample_time},
                       "parameters": parameters},
        "loop": {"scenario": shown.name, **loop_summary(analyses[worst])},
        "specs": [{"kind": v.kind, "scenario": v.scenario, "at": v.at, "value": v.value, "limit": v.limit,
                   "unit": v.unit, "hard": v.hard, "passed": v.passed, "normalized": v.normalized} for v in verdicts],
        "specs_met": specs_met,
        "passed": specs_met and (monte_carlo_results is None or monte_carlo_results["meets_requirement"]),
        "tuning": None if tuning is None else {
            "success": tuning.success, "iterations": tuning.iterations, "wall_time_s": tuning.wall_time_s,
            "message": tuning.message, "objective": tuning.objective,
            "active_constraints": list(tuning.active_constraints), "conflicting": list(tuning.conflicting),
            "retries": tuning.retries,
            "at_bounds": [f"{p['name']} ({p['at_bound']})" for p in parameters if p["at_bound"]]},
        "scenarios": [{"name": s.name, "position": 0.0 if s.point is None else float(s.point.state[0]),
                       "load_force": 0.0 if s.point is None else float(s.point.input[1]),
                       "worst": k == worst, "loop": loop_summary(a)} for k, (s, a) in enumerate(zip(scenarios, analyses))],
        "monte_carlo": monte_carlo_results,
        "series": series(design, scenarios, analyses, step, worst),
        "log": list(log),
        "provenance": provenance(design.sha256),
        "comparison": None if comparison is None else comparison_block(comparison),
        "advice": advice_block(remedies, tuple(f"{v.kind} @ {v.scenario}" for v in verdicts if v.hard and not v.passed)),
    }
    results["reproduction"] = reproduction(results, design)
    return results


def provenance(source_sha256: str) -> dict:
    """Versions of workbench, Python and the core dependencies, the SHA-256 of the source file and the UTC time."""
    versions = {}
    for name in DEPENDENCIES:
        try:
            versions[name] = importlib.metadata.version(name)
        except importlib.metadata.PackageNotFoundError:
            versions[name] = None
    return {"workbench": __version__, "python": platform.python_version(), "dependencies": versions,
            "design_sha256": source_sha256,
            "created": datetime.datetime.now(datetime.UTC).isoformat(timespec="seconds")}
