"""ServoController: structure, parameters, linear form against the textbook transfer functions, bad input."""

import math

import control
import numpy as np
import pytest

from workbench.analysis import evaluate
from workbench.controllers import (
    PID,
    AccelerationFeedback,
    AccelerationFeedForward,
    PreFilter,
    PressureFeedback,
    ServoController,
    VelocityFeedback,
    VelocityFeedForward,
)
from workbench.errors import ParameterError

OMEGA = np.logspace(-1, 4, 40)


def channel(controller, signal):
    system = controller.to_statespace()
    index = list(system.input_labels).index(signal)
    return control.ss(system.A, system.B[:, [index]], system.C, system.D[:, [index]], dt=system.dt)


def test_pid_parallel_form_on_the_error():
    """u = (kp + ki/s + kd·s/(1 + Tf·s))·e with unit set-point weights (derivative on the error)."""
    pid = PID(kp=0.5, ki=3.0, kd=0.01, derivative_filter_time=0.002, derivative_weight=1.0)
    s = 1j * OMEGA
    expected = 0.5 + 3.0 / s + 0.01 * s / (1 + 0.002 * s)
    controller = ServoController(pid=pid)
    np.testing.assert_allclose(evaluate(channel(controller, "reference"), OMEGA), expected, rtol=1e-10)
    np.testing.assert_allclose(evaluate(channel(controller, "position"), OMEGA), -expected, rtol=1e-10)


def test_book_pid_derivative_acts_on_feedback_only():
    """Rydberg 9.3.4: with c = 0 the reference sees kp·b + ki/s only, the feedback the full PID."""
    pid = PID(kp=0.5, ki=3.0, kd=0.01, derivative_filter_time=0.002, setpoint_weight=0.6)
    s = 1j * OMEGA
    controller = ServoController(pid=pid)
    np.testing.assert_allclose(evaluate(channel(controller, "reference"), OMEGA), 0.3 + 3.0 / s, rtol=1e-10)
    np.testing.assert_allclose(evaluate(channel(controller, "position"), OMEGA),
                               -(0.5 + 3.0 / s + 0.01 * s / (1 + 0.002 * s)), rtol=1e-10)


def test_feedforward_and_feedback_elements():
    """Gff = gain·s/(1 + s/ωf) (§9.2), s²/(1+s/ωf)², −Kv·v, −Ka·a, −Kp·τs/(1+τs)·pL (§7.2–7.4)."""
    controller = ServoController(
        pid=PID(kp=1.0),
        feedforward=(VelocityFeedForward(gain=0.1, filter_bandwidth=500.0),
                     AccelerationFeedForward(gain=0.002, filter_bandwidth=800.0)),
        feedbacks=(VelocityFeedback(gain=0.3), AccelerationFeedback(gain=1e-3),
                   PressureFeedback(gain=2e-9, high_pass_time=0.05)))
    s = 1j * OMEGA
    np.testing.assert_allclose(evaluate(channel(controller, "reference"), OMEGA),
                               1.0 + 0.1 * s / (1 + s / 500.0) + 0.002 * s**2 / (1 + s / 800.0) ** 2, rtol=1e-9)
    np.testing.assert_allclose(evaluate(channel(controller, "velocity"), OMEGA), -0.3, rtol=1e-12)
    np.testing.assert_allclose(evaluate(channel(controller, "acceleration"), OMEGA), -1e-3, rtol=1e-12)
    np.testing.assert_allclose(evaluate(channel(controller, "load_pressure"), OMEGA),
                               -2e-9 * 0.05 * s / (1 + 0.05 * s), rtol=1e-9)


def test_prefilter_shapes_the_reference():
    controller = ServoController(pid=PID(kp=2.0), prefilter=PreFilter(bandwidth=30.0, damping=0.8))
    s = 1j * OMEGA
    np.testing.assert_allclose(evaluate(channel(controller, "reference"), OMEGA),
                               2.0 * 900.0 / (s**2 + 48.0 * s + 900.0), rtol=1e-9)


@pytest.mark.parametrize("method, transform", [
    ("tustin", lambda z, ts: 2 / ts * (z - 1) / (z + 1)),
    ("backward-euler", lambda z, ts: (z - 1) / (ts * z)),
])
def test_discrete_elements_use_the_stated_transform(method, transform):
    """The sampled PID integral and filtered derivative equal the continuous law with s → Tustin / backward Euler."""
    ts = 1e-3
    pid = PID(kp=0.5, ki=3.0, kd=0.01, derivative_filter_time=0.004, derivative_weight=1.0)
    controller = ServoController(pid=pid, sample_time=ts, discretization=method)
    omega = np.logspace(-1, math.log10(0.9 * math.pi / ts), 30)
    s = transform(np.exp(1j * omega * ts), ts)
    expected = 0.5 + 3.0 / s + 0.01 * s / (1 + 0.004 * s)
    np.testing.assert_allclose(evaluate(channel(controller, "reference"), omega), expected, rtol=1e-8)


def test_parameters_are_qualified_and_round_trip():
    controller = ServoController(pid=PID(kp=0.5, ki=1.0, bounds={"kp": (0.1, 5.0)}),
                                 feedbacks=(AccelerationFeedback(gain=1e-3, bounds={"gain": (0.0, 1e-2)}),))
    names = [p.name for p in controller.parameters]
    assert names == ["pid.kp", "pid.ki", "pid.kd", "acceleration_feedback.gain"]
    assert [p.name for p in controller.parameters if p.tunable] == ["pid.kp", "acceleration_feedback.gain"]
    changed = controller.with_values({"pid.kp": 0.8, "acceleration_feedback.gain": 2e-3})
    assert changed.values()["pid.kp"] == 0.8 and changed.feedbacks[0].gain == 2e-3
    assert changed.with_values(controller.values()) == controller


def test_unknown_parameter_name_is_rejected():
    with pytest.raises(ParameterError, match="pid.kq"):
        ServoController(pid=PID(kp=1.0)).with_values({"pid.kq": 1.0})


@pytest.mark.parametrize("build, name", [
    (lambda: PID(kp=1.0, kd=0.01), "derivative_filter_time"),             # not proper
    (lambda: PID(kp=1.0, kd=0.01, derivative_filter_time=-1e-3), "derivative_filter_time"),
    (lambda: PID(kp=-1.0), "kp"),
    (lambda: PID(kp=1.0, bounds={"kp": (2.0, 1.0)}), "bounds"),
    (lambda: PID(kp=1.0, bounds={"kx": (0.0, 1.0)}), "bounds"),
    (lambda: VelocityFeedForward(gain=0.1, filter_bandwidth=0.0), "filter_bandwidth"),
    (lambda: PressureFeedback(gain=1e-9, high_pass_time=-0.01), "high_pass_time"),
    (lambda: PreFilter(bandwidth=10.0, damping=-0.5), "damping"),
    (lambda: ServoController(pid=PID(kp=1.0), output_limits=(0.05, -0.05)), "output_limits"),
    (lambda: ServoController(pid=PID(kp=1.0), output_limits=(0.05, 0.05)), "output_limits"),
    (lambda: ServoController(pid=PID(kp=1.0), sample_time=0.0), "sample_time"),
    (lambda: ServoController(pid=PID(kp=1.0), anti_windup="magic"), "anti_windup"),
    (lambda: ServoController(pid=PID(kp=1.0), discretization="euler"), "discretization"),
    (lambda: ServoController(pid=PID(kp=1.0), feedbacks=(VelocityFeedback(gain=0.1), VelocityFeedback(gain=0.2))),
     "elements"),
])
def test_bad_settings_raise_parameter_errors(build, name):
    with pytest.raises(ParameterError, match=name):
        build()
