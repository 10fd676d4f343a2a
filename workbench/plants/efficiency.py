"""Servo-valve efficiency, Rydberg §1.5.1 (eqs. 1-1 to 1-6)."""

from __future__ import annotations

import math

from workbench.plants.validation import require_in_range

#: load-pressure ratio pL/ps of maximum efficiency with a fixed pump, eq. (1-5)
OPTIMAL_LOAD_PRESSURE_RATIO = 2.0 / 3.0


def fixed_pump_efficiency(load_pressure_ratio: float) -> float:
    """ηsv = (pL/ps)·√(1 − pL/ps) for a fixed pump sized to the no-load valve flow (eq. 1-4).

    Maximum 2/(3√3) ≈ 0.385 at pL = 2/3·ps (eq. 1-5).
    """
    require_in_range("fixed_pump_efficiency", "load_pressure_ratio", load_pressure_ratio, 0.0, 1.0, "(pL/ps)")
    return load_pressure_ratio * math.sqrt(1.0 - load_pressure_ratio)


def variable_pump_efficiency(load_pressure_ratio: float, leakage_fraction: float = 0.0) -> float:
    """ηsv = pL/ps for a pressure-controlled variable pump, qs = qL (eq. 1-6).

    ``leakage_fraction`` (valve leakage over load flow; §1.5.1 quotes 2 % single-stage, up to
    5 % multi-stage) lowers it to ``(pL/ps)/(1 + leakage_fraction)``.
    """
    require_in_range("variable_pump_efficiency", "load_pressure_ratio", load_pressure_ratio, 0.0, 1.0, "(pL/ps)")
    require_in_range("variable_pump_efficiency", "leakage_fraction", leakage_fraction, 0.0, 1.0, "(qleak/qL)")
    return load_pressure_ratio / (1.0 + leakage_fraction)
