"""Analysis of linearized servo loops: margins, bandwidth, stiffness, error budgets, simulation."""

from workbench.analysis.closed_loop import (
    ClosedLoop,
    LoopAnalysis,
    LoopMargins,
    analyse_loop,
    analyse_plant_loop,
    closed_loop,
    connect,
    loop_points,
    static_gain,
    velocity_constant,
)
from workbench.analysis.frequency import GainMargin, PhaseMargin, bandwidth, evaluate, gain_margin, phase_margin
from workbench.analysis.position_loop import (
    ErrorBudget,
    analyse_position_loop,
    error_budget,
    position_loop,
    proportional_controller,
    threshold_current_for_error,
    threshold_position_error,
)

__all__ = [
    "ClosedLoop", "ErrorBudget", "GainMargin", "LoopAnalysis", "LoopMargins", "PhaseMargin", "analyse_loop", "analyse_plant_loop",
    "connect",
    "analyse_position_loop", "bandwidth", "closed_loop", "error_budget", "evaluate", "gain_margin", "loop_points",
    "phase_margin", "position_loop", "proportional_controller", "static_gain", "threshold_current_for_error",
    "threshold_position_error", "velocity_constant",
]
