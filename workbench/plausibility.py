"""The numbers a verdict rests on, checked after a run: no NaN, and no infinity the loop cannot have.

A PASS claims numbers: the plant's characteristic quantities, the loop measures of every
scenario and each verdict's measured value. Where the analysis breaks down (a degenerate plant
the sanity checks of :mod:`workbench.plants.sanity` did not foresee) those numbers become NaN or
infinite, and a spec compared with them may still "pass" (``inf >= 6 dB``). This module names
every such number; :func:`workbench.cli.command_run` refuses a passing run that has one (exit 2)
and lists them as warnings of a failing one.

Infinities that are answers, not breakdowns: a margin without a crossover (its frequency is then
NaN), and ``K_v`` or the static stiffness of a loop with integral action (``pid.ki > 0``).
"""

from __future__ import annotations

import math
from collections.abc import Mapping

from workbench.serialization import restore_json

#: plant characteristics that are finite for every real plant (K_pi = K_qi/K_ce is infinite without leakage)
CHARACTERISTICS = ("omega_h", "delta_h", "K_h", "omega_h_spring", "K_qi", "K_ce")
#: loop measures and the margin whose absence (inf) lets them be NaN
MARGIN_FREQUENCIES = {"gain_margin_frequency_rad_s": "gain_margin_db",
                      "phase_margin_frequency_rad_s": "phase_margin_deg"}
#: loop measures that are infinite only with integral action
INTEGRAL_ACTION = ("K_v", "static_stiffness_N_per_m")


def _value(value) -> float | None:
    """A number of the results (non-finite ones may be the strings "inf", "nan"), or None for anything else."""
    value = restore_json(value)
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        return None
    return float(value)


def _integral_action(results: Mapping) -> bool:
    parameters = results.get("controller", {}).get("parameters", [])
    return any(p.get("name", "").endswith(".ki") and (_value(p.get("value")) or 0.0) > 0 for p in parameters)


def _loop(loop: Mapping, where: str, integral: bool) -> list[str]:
    found = []
    values = {key: _value(value) for key, value in loop.items()}
    for key in ("K_v", "gain_margin_db", "phase_margin_deg", "bandwidth_rad_s", "static_stiffness_N_per_m",
                *MARGIN_FREQUENCIES):
        value = values.get(key)
        if value is None or math.isfinite(value):
            continue
        margin = MARGIN_FREQUENCIES.get(key)
        if math.isnan(value) and margin is not None and values.get(margin) == math.inf:
            continue  # no crossover: the margin is infinite and has no frequency
        if value == math.inf and (key in ("gain_margin_db", "phase_margin_deg") or (key in INTEGRAL_ACTION
                                                                                     and integral)):
            continue
        reason = "not a number" if math.isnan(value) else (
            "infinite without integral action (pid.ki = 0)" if key in INTEGRAL_ACTION else "not finite")
        found.append(f"{where}.{key} = {value}: {reason}")
    return found


def implausible_numbers(results: Mapping) -> list[str]:
    """``"key.path = value: why"`` for every claimed number that is NaN or an impossible infinity.

    Examples
    --------
    >>> implausible_numbers({"plant": {"characteristics": {"omega_h": 94.3, "delta_h": "nan"}},
    ...                      "loop": {"K_v": "inf", "gain_margin_db": "inf", "gain_margin_frequency_rad_s": "nan"},
    ...                      "controller": {"parameters": [{"name": "pid.kp", "value": 0.2}]}, "specs": []})
    ['plant.characteristics.delta_h = nan: not a number', 'loop.K_v = inf: infinite without integral action (pid.ki = 0)']
    """
    found = []
    characteristics = results.get("plant", {}).get("characteristics", {})
    for key in CHARACTERISTICS:
        value = _value(characteristics.get(key))
        if value is not None and not math.isfinite(value):
            found.append(f"plant.characteristics.{key} = {value}: {'not a number' if math.isnan(value) else 'infinite'}")
    integral = _integral_action(results)
    found += _loop(results.get("loop", {}), "loop", integral)
    for k, scenario in enumerate(results.get("scenarios", [])):
        found += _loop(scenario.get("loop", {}), f"scenarios[{k}].loop", integral)
    for k, spec in enumerate(results.get("specs", [])):
        value = _value(spec.get("value"))
        if value is not None and math.isnan(value):
            found.append(f"specs[{k}].value ({spec.get('kind')} at {spec.get('scenario')}) = nan: not a number")
    study = results.get("monte_carlo") or {}
    rate = _value(study.get("pass_rate"))
    if rate is not None and math.isnan(rate):
        found.append("monte_carlo.pass_rate = nan: not a number")
    return found
