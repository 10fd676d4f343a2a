"""Controllers: PID with anti-windup, feed-forward, stabilising feedbacks, pre-filter, state feedback."""

from workbench.controllers.blocks import (
    PID, SIGNALS, AccelerationFeedback, AccelerationFeedForward, LinearElement, PreFilter, PressureFeedback,
    VelocityFeedback, VelocityFeedForward,
)
from workbench.controllers.parameters import Parameter
from workbench.controllers.servo_controller import ServoController

__all__ = [
    "PID", "SIGNALS", "AccelerationFeedForward", "AccelerationFeedback", "LinearElement", "Parameter", "PreFilter",
    "PressureFeedback", "ServoController", "VelocityFeedForward", "VelocityFeedback",
]
