"""Tuning: rule-based designs, the CasADi tuner with certified verdicts, robust scenarios and studies; the
rollout tuner (nonlinear closed loop in CasADi) and the simulation search (MPC weights and horizon)."""

from workbench.tuning.casadi_tuner import CasadiTuner
from workbench.tuning.problem import Objective, Scenario, TuningProblem, TuningResult
from workbench.tuning.rollout_tuner import RolloutResult, RolloutTuner
from workbench.tuning.rules import (
    CriticalGain,
    RuleDesign,
    critical_gain,
    rydberg_pressure_feedback,
    rydberg_proportional,
    rydberg_velocity_acceleration,
    takahashi,
    worst_case_point,
    ziegler_nichols,
)

__all__ = [
    "CasadiTuner", "CriticalGain", "Objective", "RolloutResult", "RolloutTuner", "RuleDesign", "Scenario",
    "TuningProblem", "TuningResult",
    "critical_gain", "rydberg_pressure_feedback", "rydberg_proportional", "rydberg_velocity_acceleration",
    "takahashi", "worst_case_point", "ziegler_nichols",
]
