"""Designs, recorded input sequences and the Python sampled law for the export tests (imported by them)."""

from __future__ import annotations

import dataclasses
import json
import tomllib
from pathlib import Path

import numpy as np
import tomli_w

from workbench.design import load_design
from workbench.run import run_design
from workbench.serialization import finite_json

DESIGNS = Path(__file__).parents[2] / "designs"
PRESSURE_FEEDBACK = DESIGNS / "rydberg_appendix1_pressure_feedback.toml"
ACCELERATION_FEEDBACK = DESIGNS / "rydberg_appendix1_acceleration_feedback.toml"
P_CONTROL = DESIGNS / "rydberg_appendix1.toml"


def as_json(results: dict) -> dict:
    """``results`` as results.json holds them (the CLI's JSON round trip)."""
    return json.loads(json.dumps(finite_json(results)))


def results_of(path: Path, tune: bool) -> dict:
    return as_json(run_design(load_design(path), tune=tune, advice=False))  # remedies do not touch the export


def variant(folder: Path, base: Path, name: str, pid: dict, controller: dict, feedforward=None, feedbacks=None,
            prefilter=None) -> Path:
    """A design file: ``base`` with extra PID and controller keys, without published values, comparison or
    Monte Carlo check (they take seconds and do not touch the controller), written to ``folder``."""
    data = tomllib.loads(base.read_text(encoding="utf-8"))
    data["design"]["name"] = name
    for heavy in ("published", "comparison", "monte_carlo"):
        data.pop(heavy, None)
    data["controller"]["pid"].update(pid)
    data["controller"].update(controller)
    if feedforward is not None:
        data["controller"]["feedforward"] = feedforward
    if feedbacks is not None:
        data["controller"]["feedbacks"] = data["controller"].get("feedbacks", []) + feedbacks
    if prefilter is not None:
        data["controller"]["prefilter"] = prefilter
    path = folder / f"{name}.toml"
    path.write_text(tomli_w.dumps(data), encoding="utf-8")
    return path


def python_controller(results: dict, sample_time: float | None = None):
    """The results' controller built by the workbench itself: the design file's, with the results' values."""
    controller = load_design(results["design"]["file"]).controller
    controller = controller.with_values({p["name"]: p["value"] for p in results["controller"]["parameters"]})
    return controller if sample_time is None else dataclasses.replace(controller, sample_time=sample_time)


def recorded_inputs(controller, samples: int = 400) -> np.ndarray:
    """A deterministic input record (rows: samples; columns: ``controller.signals``).

    The reference steps up 0.1 m, ramps at 0.3 m/s and steps back; the measured position sticks at its start
    for the first quarter (the error winds the integrator into the output limit), then follows the reference
    through a 50 ms lag with a 1 mm, 3 Hz ripple; velocity and acceleration are its differences; the load
    pressure carries a 5 Hz swing and a 3 MPa step.
    """
    ts = controller.sample_time
    k = np.arange(samples)
    t = k * ts
    reference = 0.5 + 0.1 * (k >= 20) + 0.3 * ts * np.clip(k - 150, 0, 150) - 0.2 * (k >= 330)
    position = np.empty(samples)
    position[0] = 0.5
    for j in range(1, samples):
        lag = 0.0 if j < samples // 4 else ts / 0.05
        position[j] = position[j - 1] + lag * (reference[j - 1] - position[j - 1])
    position = position + 1e-3 * np.sin(2 * np.pi * 3 * t)
    velocity = np.gradient(position, ts)
    load_pressure = 2e6 + 1e6 * np.sin(2 * np.pi * 5 * t) + 3e6 * (k >= 200)
    columns = {"reference": reference, "position": position, "velocity": velocity,
               "acceleration": np.gradient(velocity, ts), "load_pressure": load_pressure,
               "pressure_a": 1.05e7 + load_pressure / 2, "pressure_b": 1.05e7 - load_pressure / 2}
    return np.column_stack([columns[name] for name in controller.signals])


def python_law(controller, inputs: np.ndarray, start: np.ndarray | None = None) -> tuple[np.ndarray, np.ndarray]:
    """The sampled law sample by sample, as the simulator runs it: ``(x[k+1], current) = function(x[k], s[k], p)``.

    Starts from ``start`` or from ``controller.initial_state`` of the first inputs. Returns the currents (A) and
    the states before each sample.
    """
    state = np.asarray(controller.initial_state(inputs[0]) if start is None else start, dtype=float)
    parameters, function = controller.parameter_vector, controller.function
    currents, states = [], []
    for signals in inputs:
        states.append(state)
        following, current, _ = function(state, signals, parameters)
        currents.append(float(current))
        state = np.asarray(following, dtype=float).ravel()
    return np.array(currents), np.array(states)
