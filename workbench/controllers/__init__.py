"""Controllers: PID with anti-windup, feed-forward, stabilising feedbacks, pre-filter, state feedback,
backstepping sliding mode (fixed and adaptive), and model predictive control (linear QP and nonlinear)."""

from workbench.controllers.adaptive_sliding_mode import AdaptiveBacksteppingSlidingMode
from workbench.controllers.blocks import (
    PID,
    SIGNALS,
    AccelerationFeedback,
    AccelerationFeedForward,
    LinearElement,
    PreFilter,
    PressureFeedback,
    VelocityFeedback,
    VelocityFeedForward,
)
from workbench.controllers.mpc import LinearMPC, MPCLimits, MPCSettings, MPCWeights
from workbench.controllers.nonlinear_mpc import NMPCSettings, NonlinearMPC
from workbench.controllers.parameters import Parameter
from workbench.controllers.servo_controller import ServoController
from workbench.controllers.sliding_mode import BacksteppingSlidingMode
from workbench.controllers.state_feedback import ObserverWeights, StateFeedbackController

__all__ = [
    "PID", "SIGNALS", "AccelerationFeedForward", "AccelerationFeedback", "AdaptiveBacksteppingSlidingMode",
    "BacksteppingSlidingMode", "LinearElement", "LinearMPC", "MPCLimits", "MPCSettings", "MPCWeights",
    "NMPCSettings", "NonlinearMPC", "Parameter", "PreFilter", "ObserverWeights", "PressureFeedback",
    "ServoController", "StateFeedbackController", "VelocityFeedForward", "VelocityFeedback",
]
