"""results.json: the certified outcome of a design run, documented in ``workbench/report/schema.md``.

Everything here is computed from the final design by the independent analysis (and the
nonlinear simulation for the step response); the report renders this dictionary and nothing else.
"""

from __future__ import annotations

import dataclasses
import datetime
import importlib.metadata
import platform

import control
import numpy as np

from workbench import __version__
from workbench.analysis.closed_loop import LoopAnalysis
from workbench.analysis.frequency import sampled_response
from workbench.analysis.simulation import TimeResponse
from workbench.design import Design
from workbench.reproduction import Comparison
from workbench.specs.base import Verdict
from workbench.tuning.problem import Scenario, TuningResult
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


def loop_summary(analysis: LoopAnalysis) -> dict:
    return {"K_v": analysis.K_v, "gain_margin_db": analysis.gain_margin.value_db,
            "gain_margin_frequency_rad_s": analysis.gain_margin.frequency,
            "phase_margin_deg": analysis.phase_margin.value_deg,
            "phase_margin_frequency_rad_s": analysis.phase_margin.frequency,
            "bandwidth_rad_s": analysis.bandwidth, "static_stiffness_N_per_m": analysis.static_stiffness,
            "stable": analysis.stable}


def _frequency_series(analysis: LoopAnalysis) -> tuple[np.ndarray, np.ndarray]:
    """The open loop on the analysis grid, thinned to about 400 points for the figures."""
    grid, response = sampled_response(analysis.loop.open_loop)
    step = max(1, grid.size // 400)
    return grid[::step], response[::step]


def _bode(analysis: LoopAnalysis) -> dict:
    """ω, |L| in dB and the unwrapped phase of a loop, thinned for the figures."""
    omega, response = _frequency_series(analysis)
    return {"omega_rad_s": omega, "magnitude_db": 20 * np.log10(np.abs(response)),
            "phase_deg": np.degrees(np.unwrap(np.angle(response)))}


def series(design: Design, scenarios: tuple[Scenario, ...], analyses: list[LoopAnalysis],
           nonlinear: TimeResponse) -> dict:
    """Figure data: Bode and Nyquist of the nominal loop, the step (linear vs ``nonlinear``, the nominal
    scenario's simulated test step), dynamic stiffness."""
    nominal, analysis = scenarios[0], analyses[0]
    _, response = _frequency_series(analysis)
    summary = loop_summary(analysis)
    bode = {**_bode(analysis), **{key: summary[key] for key in (
        "gain_margin_db", "gain_margin_frequency_rad_s", "phase_margin_deg", "phase_margin_frequency_rad_s")}}
    start = float(nominal.point.state[0])
    channel = analysis.loop.channel("position", "reference")
    times = nonlinear.time
    linear = control.forced_response(channel, T=times, U=np.full(times.size, design.step)).outputs
    overshoot = next((s.limit for s in design.specs if s.kind == "overshoot"), None)
    stiffness_limit = next((s.limit for s in design.specs if s.kind == "static_stiffness"), None)
    stiffness_omega = np.logspace(-1, 4, 300)
    scenario_bode = []
    if len(scenarios) > 1:
        scenario_bode = [{"name": scenario.name, **_bode(other)} for scenario, other in zip(scenarios, analyses)]
    return {
        "bode": bode,
        "nyquist": {"real": response.real, "imag": response.imag},
        "step": {"time_s": times, "reference_m": nonlinear.reference - start, "linear_m": linear,
                 "nonlinear_m": nonlinear.output("position") - start, "overshoot_limit": overshoot,
                 "settling_band": 0.02},
        "stiffness": {"omega_rad_s": stiffness_omega, "stiffness_N_per_m": analysis.dynamic_stiffness(stiffness_omega),
                      "requirement_N_per_m": stiffness_limit},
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


def build_results(design: Design, controller, verdicts: tuple[Verdict, ...], scenarios: tuple[Scenario, ...],
                  analyses: list[LoopAnalysis], step: TimeResponse, tuning: TuningResult | None,
                  monte_carlo: MonteCarloResult | None, log: list[str], comparison=None) -> dict:
    """The results dictionary of one run (see ``workbench/report/schema.md``)."""
    nominal = scenarios[0]
    characteristics = dataclasses.asdict(design.servo.characteristics(nominal.point))
    results = {
        "schema": SCHEMA,
        "design": {"name": design.name, "title": design.title, "file": design.source,
                   "description": design.description},
        "plant": {"kind": type(design.servo).__name__, "parameters": _parameters(design.servo),
                  "operating_point": {"position": float(nominal.point.state[0]),
                                      "load_force": float(nominal.point.input[1])},
                  "characteristics": characteristics},
        "sizing": None if design.sizing is None else [dataclasses.asdict(step) for step in design.sizing.steps],
        "controller": {"kind": type(controller).__name__,
                       "structure": {"elements": [type(e).__name__ for e in controller.elements],
                                     "output_limits": controller.output_limits,
                                     "anti_windup": controller.anti_windup, "sample_time": controller.sample_time},
                       "parameters": [{"name": p.name, "value": p.value, "unit": p.unit, "tunable": p.tunable,
                                       "lower": p.lower, "upper": p.upper} for p in controller.parameters]},
        "loop": loop_summary(analyses[0]),
        "specs": [{"kind": v.kind, "scenario": v.scenario, "value": v.value, "limit": v.limit, "unit": v.unit,
                   "hard": v.hard, "passed": v.passed, "normalized": v.normalized} for v in verdicts],
        "passed": all(v.passed for v in verdicts if v.hard),
        "tuning": None if tuning is None else {
            "success": tuning.success, "iterations": tuning.iterations, "wall_time_s": tuning.wall_time_s,
            "message": tuning.message, "objective": tuning.objective,
            "active_constraints": list(tuning.active_constraints), "conflicting": list(tuning.conflicting),
            "retries": tuning.retries},
        "scenarios": [{"name": s.name, "position": float(s.point.state[0]), "load_force": float(s.point.input[1]),
                       "loop": loop_summary(a)} for s, a in zip(scenarios, analyses)],
        "monte_carlo": None if monte_carlo is None else {"draws": monte_carlo.draws, "passed": monte_carlo.passed,
                                                         "pass_rate": monte_carlo.pass_rate},
        "series": series(design, scenarios, analyses, step),
        "log": list(log),
        "provenance": provenance(design.sha256),
        "comparison": None if comparison is None else comparison_block(comparison),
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
            "created": datetime.datetime.now(datetime.timezone.utc).isoformat(timespec="seconds")}
