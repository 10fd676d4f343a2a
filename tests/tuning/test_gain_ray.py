"""The start on the gain ray: the margin-limited loop-gain factor and the linearity check (workbench.tuning.gain_ray)."""

import math

import casadi as ca
import control
import numpy as np
import pytest

from workbench.analysis.frequency import gain_margin, phase_margin
from workbench.controllers import PID, AccelerationFeedback, ServoController
from workbench.tuning.gain_ray import margin_limited_factor, scales_linearly
from workbench.tuning.symbolic_loop import symbolic_loop


def test_phase_limited_factor_of_a_type_one_loop():
    """100/(s(s + 10)) has φm = 45° where ω = 10 rad/s, |L| = 1/√2: the factor is √2, from below within two
    grid steps (200 points per decade: |L| ∝ ω^-1.5 there, 1.7 % a step), so k·L keeps the margin."""
    loop = control.ss(control.tf([100.0], [1.0, 10.0, 0.0]))
    factor = margin_limited_factor(loop, None, 45.0)
    assert math.sqrt(2.0) * (1 - 0.035) <= factor <= math.sqrt(2.0)
    assert phase_margin(factor * loop).value_deg >= 45.0


def test_gain_limited_factor_is_exact():
    """K/(s(s + 1)(s + 2)) has its phase crossover at √2 rad/s, A_m = 20·log10(6/K): k·L keeps 6 dB for k ≤ 6/(2K)."""
    loop = control.ss(control.tf([1.0], [1.0, 3.0, 2.0, 0.0]))
    factor = margin_limited_factor(loop, 6.0, None)
    assert factor == pytest.approx(6.0 * 10 ** (-6.0 / 20), rel=1e-9)
    assert gain_margin(factor * loop).value_db == pytest.approx(6.0, abs=1e-6)


def test_no_limit_leaves_the_factor_unbounded():
    loop = control.ss(control.tf([1.0], [1.0, 1.0]))
    assert margin_limited_factor(loop, 6.0, 45.0) == math.inf  # first order: no crossover short of margin


def _loop(controller, servo):
    p = ca.SX.sym("p", len(controller.parameters))
    point = servo.operating_point(position=0.5)
    return symbolic_loop(servo.linearize(point), controller, p, controller.parameter_vector), p


def test_feedback_gains_scale_the_loop(appendix1_servo):
    controller = ServoController(pid=PID(kp=0.2, bounds={"kp": (0.01, 10.0)}),
                                 feedbacks=(AccelerationFeedback(gain=1e-4, bounds={"gain": (1e-6, 1e-1)}),))
    loop, p = _loop(controller, appendix1_servo)
    tunable = [k for k, q in enumerate(controller.parameters) if q.tunable]
    assert scales_linearly(loop, p, controller.parameter_vector, tunable, np.logspace(-1, 3, 5))


def test_a_fixed_feedback_gain_breaks_the_scaling(appendix1_servo):
    """With the acceleration gain fixed, doubling kp alone does not double L: no ray start."""
    controller = ServoController(pid=PID(kp=0.2, bounds={"kp": (0.01, 10.0)}),
                                 feedbacks=(AccelerationFeedback(gain=1e-3),))
    loop, p = _loop(controller, appendix1_servo)
    tunable = [k for k, q in enumerate(controller.parameters) if q.tunable]
    assert not scales_linearly(loop, p, controller.parameter_vector, tunable, np.logspace(-1, 3, 5))
