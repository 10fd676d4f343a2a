"""Nonlinear closed-loop simulation: anti-windup, feed-forward, small/large steps, references, metrics."""

import math

import control
import numpy as np
import pytest
from scipy.optimize import brentq

from workbench.analysis import analyse_loop, closed_loop
from workbench.analysis.references import Constant, Ramp, Sine, Step, TrapezoidalProfile
from workbench.analysis.simulation import simulate
from workbench.controllers import PID, PressureFeedback, ServoController, VelocityFeedForward
from workbench.errors import ParameterError

APPENDIX1_KP = 0.4619   # Ksa·Kf = 0.04619 A/V · 10 V/m (Appendix 1)
SECTION_7_1_KP = 2.5    # Ksa·Kf = 0.1 · 25, Kv = 20 1/s


def fitted_phase(response, frequency, start):
    """Phase (deg) of the fundamental of position about its mean over t ≥ start, by least squares."""
    keep = response.time >= start
    t = response.time[keep]
    basis = np.column_stack([np.sin(frequency * t), np.cos(frequency * t), np.ones_like(t)])
    a, b, _ = np.linalg.lstsq(basis, response.output("position")[keep], rcond=None)[0]
    return math.degrees(math.atan2(b, a))




def anti_windup_runs(servo):
    results = {}
    for mode in ("none", "clamping", "back-calculation"):
        controller = ServoController(pid=PID(kp=APPENDIX1_KP, ki=2.0), output_limits=(-0.05, 0.05), anti_windup=mode)
        response = simulate(servo, controller, Step(0.4, initial=0.3), 3.0)
        results[mode] = response.step_metrics(0.3, 0.7)
    return results


def test_anti_windup_reduces_overshoot_of_a_large_step(appendix1_servo):
    """PI (kp 0.46 A/m, ki 2 A/(m·s)), current limited to ±iN, 0.3 → 0.7 m step.

    Measured: overshoot 51 % without anti-windup, 4.3 % with clamping (×12 less), 14 % with
    back-calculation at Tt = Ti (×3.6 less); the test asks for at least ×8 and ×3.
    """
    metrics = anti_windup_runs(appendix1_servo)
    assert metrics["none"].overshoot > 0.4
    assert metrics["clamping"].overshoot < metrics["none"].overshoot / 8
    assert metrics["back-calculation"].overshoot < metrics["none"].overshoot / 3
    assert metrics["clamping"].settling_time < metrics["none"].settling_time


def test_velocity_feedforward_removes_the_sine_tracking_lag(section_7_1_servo):
    """Rydberg §9.2 (rydberg_ch8-9_appendix.md §2.2 [D]): at 1 Hz the lag is 17.5° without and 0.07° with
    Gff = s/Kv (Kv = 20, ωf = 1000 rad/s). Measured on the nonlinear loop: 17.5° and < 0.1°."""
    sine = Sine(amplitude=1e-3, frequency=2 * math.pi, offset=0.2)
    plain = ServoController(pid=PID(kp=SECTION_7_1_KP))
    with_ff = ServoController(pid=PID(kp=SECTION_7_1_KP),
                              feedforward=(VelocityFeedForward.from_loop_gain(SECTION_7_1_KP, 20.0, 1000.0),))
    lags = [-fitted_phase(simulate(section_7_1_servo, c, sine, 3.0, output_interval=1e-3), 2 * math.pi, 1.0)
            for c in (plain, with_ff)]
    assert lags[0] == pytest.approx(17.5, abs=0.3)
    assert abs(lags[1]) < 0.3
    assert abs(lags[1]) < lags[0] / 50


@pytest.mark.parametrize("make_controller", [
    lambda: ServoController(pid=PID(kp=APPENDIX1_KP)),
    lambda: ServoController(pid=PID(kp=APPENDIX1_KP, ki=1.0),
                            feedbacks=(PressureFeedback(gain=2e-10, high_pass_time=0.05),)),
    lambda: ServoController(pid=PID(kp=APPENDIX1_KP, ki=1.0), sample_time=1e-3),
], ids=["P", "PI+dynamic-pressure-feedback", "sampled-PI"])
def test_small_step_of_nonlinear_loop_matches_linear_loop(appendix1_servo, make_controller):
    """A 0.1 mm step at mid-stroke: nonlinear minus linear position stays within 1 % of the step."""
    controller = make_controller()
    step = 1e-4
    point = appendix1_servo.operating_point(position=0.5)
    response = simulate(appendix1_servo, controller, Step(step, initial=0.5), 0.6, initial=point,
                        output_interval=1e-3)
    system = closed_loop(appendix1_servo, controller, point).channel("position", "reference")
    linear = control.forced_response(system, T=response.time, U=np.full(response.time.size, step)).outputs
    assert np.max(np.abs(response.output("position") - 0.5 - linear)) <= 0.01 * step


def test_large_step_is_limited_by_valve_flow_saturation(appendix1_servo):
    """With the current saturated at iN the piston moves at about qN·√(ps/ΔpN)/Ap = 1.30 m/s (no load)."""
    response = simulate(appendix1_servo, ServoController(pid=PID(kp=APPENDIX1_KP)), Step(0.4, initial=0.3), 1.5)
    limit = 0.0015 * math.sqrt(21e6 / 70e5) / 0.002
    velocity = response.output("velocity")
    saturated = np.abs(response.output("current")) > 0.999 * 0.05
    assert np.max(velocity) == pytest.approx(limit, rel=0.01)
    assert np.median(velocity[saturated]) == pytest.approx(limit, rel=0.005)


def test_trapezoidal_profile_and_load_step(appendix1_servo):
    """A 0.2 m move at ≤ 0.5 m/s, then a 10 kN load step under P control.

    The offset equals the nonlinear static equilibrium (i = kp·(r − x) holding 10 kN), 2.86 mm —
    larger than the linear-at-null ΔF/Sc = 2.5 mm (Appendix 1, Sc = 4.0e6 N/m) because the valve's
    Kc grows and Kqi falls away from null.
    """
    profile = TrapezoidalProfile(distance=0.2, max_velocity=0.5, max_acceleration=5.0, initial=0.4)
    response = simulate(appendix1_servo, ServoController(pid=PID(kp=APPENDIX1_KP)), profile, 3.0,
                        load_force=Step(1e4, time=1.5))
    assert response.output("velocity").max() == pytest.approx(0.5, rel=0.05)
    offset = 0.6 - response.output("position")[-1]
    held = lambda x: appendix1_servo.operating_point(position=x, load_force=1e4).input[0] - APPENDIX1_KP * (0.6 - x)  # noqa: E731
    equilibrium = 0.6 - brentq(held, 0.59, 0.6)
    assert offset == pytest.approx(equilibrium, rel=1e-3)
    assert offset == pytest.approx(1e4 / 4.0e6, rel=0.15)


def test_ramp_following_error_is_velocity_over_kv(section_7_1_servo):
    """Type-1 loop: e_ss = v/Kv (rydberg_ch8-9_appendix.md §2.2 [R]); 0.05 m/s at Kv = 20 → 2.5 mm, Kv from the
    certified analysis of the same loop."""
    controller = ServoController(pid=PID(kp=SECTION_7_1_KP))
    k_v = analyse_loop(section_7_1_servo, controller, section_7_1_servo.operating_point(position=0.1)).K_v
    response = simulate(section_7_1_servo, controller, Ramp(0.05, initial=0.1), 1.0)
    error = response.reference[-1] - response.output("position")[-1]
    assert error == pytest.approx(0.05 / k_v, rel=0.01)


def test_step_metrics_of_a_first_order_like_response(appendix1_servo):
    controller = ServoController(pid=PID(kp=APPENDIX1_KP))
    k_v = analyse_loop(appendix1_servo, controller, appendix1_servo.operating_point(position=0.5)).K_v
    response = simulate(appendix1_servo, controller, Step(1e-3, initial=0.5), 1.0)
    metrics = response.step_metrics(0.5, 0.501)
    # Kv = 12: rise 10→90 % ≈ ln 9/Kv = 0.183 s for the dominant pole (resonance speeds it up slightly)
    assert metrics.rise_time == pytest.approx(math.log(9) / k_v, rel=0.2)
    assert metrics.overshoot < 0.01
    assert abs(metrics.steady_state_error) < 1e-6


def test_sample_time_longer_than_horizon_is_rejected(appendix1_servo):
    controller = ServoController(pid=PID(kp=APPENDIX1_KP), sample_time=0.5)
    with pytest.raises(ParameterError, match="sample_time"):
        simulate(appendix1_servo, controller, Constant(0.5), 0.1)


def test_profiles_on_numbers():
    assert Step(2.0, time=1.0, initial=1.0).value(0.5) == 1.0
    assert Step(2.0, time=1.0, initial=1.0).value(1.5) == 3.0
    assert float(Ramp(0.5, time=1.0).value(3.0)) == pytest.approx(1.0)
    profile = TrapezoidalProfile(distance=-0.2, max_velocity=0.5, max_acceleration=5.0, initial=0.4)
    assert profile.phases == pytest.approx((0.1, 0.3, 0.1))
    assert float(profile.value(10.0)) == pytest.approx(0.2)
    triangular = TrapezoidalProfile(distance=0.01, max_velocity=1.0, max_acceleration=1.0)
    assert triangular.peak_velocity == pytest.approx(0.1)


def test_sampled_pi_with_clamping_leaves_saturation_without_a_bump(appendix1_servo):
    """Bumpless: after the current leaves its ±iN limit, successive 1 kHz samples change by < 2 % of iN."""
    controller = ServoController(pid=PID(kp=APPENDIX1_KP, ki=2.0), output_limits=(-0.05, 0.05),
                                 anti_windup="clamping", sample_time=1e-3)
    response = simulate(appendix1_servo, controller, Step(0.4, initial=0.3), 1.5)
    current = response.output("current")
    saturated = np.nonzero(np.abs(current) >= 0.05 - 1e-12)[0]
    assert saturated.size > 100  # the step saturates the valve for a while
    after = current[saturated[-1]:]
    assert np.max(np.abs(np.diff(after))) < 0.02 * 0.05


@pytest.mark.parametrize("sample_time", [None, 1e-3])
def test_controller_filters_start_charged_so_a_servo_at_rest_stays_at_rest(appendix1_servo, sample_time):
    """A derivative filter on the measured position and a feed-forward filter on the reference start in
    equilibrium with x = 0.5 m: no kick at t = 0 (with zero filter states the first current is −kd/Tf·0.5 m ≫ iN)."""
    controller = ServoController(
        pid=PID(kp=0.5, ki=0.5, kd=0.01, derivative_filter_time=1e-3), sample_time=sample_time,
        feedforward=(VelocityFeedForward(gain=0.01),), output_limits=(-0.05, 0.05))
    response = simulate(appendix1_servo, controller, Constant(0.5), 0.2)
    assert np.max(np.abs(response.inputs[:, 0])) < 1e-6  # A
    assert np.max(np.abs(response.output("position") - 0.5)) < 1e-9  # m
