"""Tuning: rule-based designs, the CasADi tuner with certified verdicts, robust scenarios and studies."""

from workbench.tuning.casadi_tuner import CasadiTuner
from workbench.tuning.problem import Objective, Scenario, TuningProblem, TuningResult
from workbench.tuning.rules import (
    CriticalGain, RuleDesign, critical_gain, rydberg_pressure_feedback, rydberg_proportional,
    rydberg_velocity_acceleration, takahashi, worst_case_point, ziegler_nichols,
)

__all__ = [
    "CasadiTuner", "CriticalGain", "Objective", "RuleDesign", "Scenario", "TuningProblem", "TuningResult",
    "critical_gain", "rydberg_pressure_feedback", "rydberg_proportional", "rydberg_velocity_acceleration",
    "takahashi", "worst_case_point", "ziegler_nichols",
]
