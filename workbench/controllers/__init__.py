"""Controllers: PID with anti-windup, feed-forward, stabilising feedbacks, pre-filter, state feedback."""

from workbench.controllers.blocks import (
    PID, SIGNALS, AccelerationFeedback, AccelerationFeedForward, LinearElement, PreFilter, PressureFeedback,
    VelocityFeedback, VelocityFeedForward,
)
from workbench.controllers.parameters import Parameter
from workbench.controllers.servo_controller import ServoController
from workbench.controllers.state_feedback import ObserverWeights, StateFeedbackController

__all__ = [
    "PID", "SIGNALS", "AccelerationFeedForward", "AccelerationFeedback", "LinearElement", "Parameter", "PreFilter",
    "ObserverWeights", "PressureFeedback", "ServoController", "StateFeedbackController", "VelocityFeedForward",
    "VelocityFeedback",
]
