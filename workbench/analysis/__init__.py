"""Analysis of linearized servo loops: margins, bandwidth, stiffness and error budgets."""

from workbench.analysis.frequency import GainMargin, PhaseMargin, bandwidth, evaluate, gain_margin, phase_margin
from workbench.analysis.position_loop import (
    ErrorBudget, PositionLoop, PositionLoopAnalysis, analyse_position_loop, error_budget, position_loop,
    threshold_current_for_error, threshold_position_error, velocity_constant,
)

__all__ = [
    "ErrorBudget", "GainMargin", "PhaseMargin", "PositionLoop", "PositionLoopAnalysis", "analyse_position_loop",
    "bandwidth", "error_budget", "evaluate", "gain_margin", "phase_margin", "position_loop",
    "threshold_current_for_error", "threshold_position_error", "velocity_constant",
]
