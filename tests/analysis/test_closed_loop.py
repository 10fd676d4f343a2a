"""Assembled closed loops against Rydberg's feedback formulas (§7.2, §7.4, §7.9.1) and sampling theory."""

import math

import numpy as np
import pytest
from scipy.optimize import brentq

from workbench.analysis import analyse_loop, analyse_position_loop, evaluate, gain_margin
from workbench.controllers import (
    PID,
    AccelerationFeedback,
    PressureFeedback,
    ServoController,
    VelocityFeedback,
    VelocityFeedForward,
)

# §7.1 servo (rydberg_ch6-7.md §3.1 E1): Ap, Kqi, Kce, ωh, δh; Bp = 0, static valve
AP, KQI, KCE = 2.5e-3, 0.02, 1.0e-11
OMEGA_H, DELTA_H = 129.0994, 0.154919
KP = 2.5  # A/m = Ksa·Kf = 0.1·25, so Kv = KP·Kqi/Ap = 20 1/s
MODEL = 1e-6  # relative tolerance: the valve's √Δp smoothing lowers Kqi by 2.3e-7


@pytest.fixture
def point(section_7_1_servo):
    return section_7_1_servo.operating_point(position=0.2)


def test_velocity_and_acceleration_feedback_match_section_7_9_1(section_7_1_servo, point):
    """ω′h = ωh√Kvfv, δ′h = (ω′h/2)(2δh/(ωh·Kvfv) + KfAC/Kvfv), K′v = KP·Kqi/(Ap·Kvfv), Sc = K′v·Kvfv·Ap²/Kce."""
    velocity_gain, acceleration_gain = 0.375, 2.5e-4  # Ksa·Kfv (A·s/m), Ksa·Kfv·Kac (A·s²/m)
    kvfv = 1 + velocity_gain * KQI / AP             # = 4
    kfac = acceleration_gain * KQI / AP              # = 0.002 s
    controller = ServoController(pid=PID(kp=KP), feedbacks=(VelocityFeedback(gain=velocity_gain),
                                                           AccelerationFeedback(gain=acceleration_gain)))
    analysis = analyse_loop(section_7_1_servo, controller, point)
    omega = OMEGA_H * math.sqrt(kvfv)
    assert analysis.omega_h == pytest.approx(omega, rel=MODEL)
    assert analysis.delta_h == pytest.approx(omega / 2 * (2 * DELTA_H / (OMEGA_H * kvfv) + kfac / kvfv), rel=1e-5)
    assert analysis.K_v == pytest.approx(KP * KQI / (AP * kvfv), rel=MODEL)
    assert analysis.static_stiffness == pytest.approx(analysis.K_v * kvfv * AP**2 / KCE, rel=MODEL)


def test_velocity_feedback_alone_matches_section_7_4(section_7_1_servo, point):
    """§7.4: ωhv = ωh√Kvfv, δhv = δh/√Kvfv; stiffness ×Kvfv at Ksav = Ksa·Kvfv (same Kv, same Am).

    The book's Am is that of the position loop with the velocity loop closed; at the valve input
    (all loops broken) the velocity feedback's lead keeps the phase above −180° with a static valve.
    """
    kvfv = 10.0
    velocity_gain = (kvfv - 1) * AP / KQI
    controller = ServoController(pid=PID(kp=KP * kvfv), feedbacks=(VelocityFeedback(gain=velocity_gain),))
    analysis = analyse_loop(section_7_1_servo, controller, point)
    plain = analyse_position_loop(section_7_1_servo, 0.1, point)
    assert analysis.omega_h == pytest.approx(408.25, rel=1e-4)   # E4 [D]: 408.25 rad/s
    assert analysis.delta_h == pytest.approx(0.04899, rel=1e-3)  # E4 [D]: 0.04899
    assert analysis.K_v == pytest.approx(plain.K_v, rel=MODEL)
    outer = gain_margin(analysis.loop.broken_at("position_feedback"))
    assert outer.value_db == pytest.approx(plain.gain_margin.value_db, abs=1e-5)
    assert math.isinf(analysis.gain_margin.value_db)
    assert analysis.static_stiffness == pytest.approx(kvfv * plain.static_stiffness, rel=MODEL)


def test_proportional_pressure_feedback_matches_section_7_2(section_7_1_servo, point):
    """K′ce = Kce + Kpf·Ksa·Kqi: δ′h = δh·K′ce/Kce, ωh unchanged, Kv unchanged, Sc(0) = Kv·Ap²/K′ce."""
    gain = 1.0e-9  # A/Pa = Ksa·Kpf
    kce = KCE + gain * KQI
    controller = ServoController(pid=PID(kp=KP), feedbacks=(PressureFeedback(gain=gain),))
    analysis = analyse_loop(section_7_1_servo, controller, point)
    assert analysis.omega_h == pytest.approx(OMEGA_H, rel=1e-6)
    assert analysis.delta_h == pytest.approx(DELTA_H * kce / KCE, rel=1e-5)
    assert analysis.K_v == pytest.approx(KP * KQI / AP, rel=MODEL)
    assert analysis.static_stiffness == pytest.approx(KP * KQI / AP * AP**2 / kce, rel=MODEL)


def test_dynamic_pressure_feedback_keeps_static_stiffness(section_7_1_servo, point):
    """§7.2: the high-pass filtered feedback damps like the proportional one near ωh (1/τ = ωh/10: within
    10 %) but leaves the static stiffness Kv·Ap²/Kce."""
    gain = 1.0e-9
    dynamic = ServoController(pid=PID(kp=KP), feedbacks=(PressureFeedback(gain=gain, high_pass_time=10 / OMEGA_H),))
    proportional = ServoController(pid=PID(kp=KP), feedbacks=(PressureFeedback(gain=gain),))
    high_pass = analyse_loop(section_7_1_servo, dynamic, point)
    flat = analyse_loop(section_7_1_servo, proportional, point)
    assert high_pass.static_stiffness == pytest.approx(20.0 * AP**2 / KCE, rel=MODEL)
    assert high_pass.static_stiffness > 2 * flat.static_stiffness
    assert high_pass.delta_h == pytest.approx(flat.delta_h, rel=0.1)


def test_feedforward_does_not_change_margins(section_7_1_servo, point):
    """§9.2: "its action is like a pre-filter, which does not affect the control loop gain and the stability margins"."""
    with_ff = ServoController(pid=PID(kp=KP), feedforward=(VelocityFeedForward.from_loop_gain(KP, 20.0),))
    plain = analyse_position_loop(section_7_1_servo, 0.1, point)
    analysis = analyse_loop(section_7_1_servo, with_ff, point)
    assert analysis.gain_margin.value_db == pytest.approx(plain.gain_margin.value_db, abs=1e-9)
    assert analysis.K_v == pytest.approx(plain.K_v, rel=1e-9)


PID_CORE = PID(kp=2.0, ki=4.0, kd=0.002, derivative_filter_time=0.002)


def test_discrete_pid_at_small_sample_time_matches_continuous(section_7_1_servo, point):
    continuous = analyse_loop(section_7_1_servo, ServoController(pid=PID_CORE), point)
    sampled = analyse_loop(section_7_1_servo, ServoController(pid=PID_CORE, sample_time=1e-5), point)
    assert sampled.gain_margin.value_db == pytest.approx(continuous.gain_margin.value_db, abs=0.01)
    assert sampled.phase_margin.value_deg == pytest.approx(continuous.phase_margin.value_deg, abs=0.01)
    assert sampled.bandwidth == pytest.approx(continuous.bandwidth, rel=1e-3)
    assert sampled.stable


@pytest.mark.parametrize("method", ["tustin", "backward-euler"])
def test_coarse_sampling_loses_half_a_sample_of_phase(section_7_1_servo, point, method):
    """ZOH ≈ delay Ts/2: phase-margin loss ≈ ωc·Ts/2 (Tustin: measured within 0.5 %, backward Euler within 5 %);
    gain margin ≈ that of L(jω)·e^(−jωTs/2) (within 0.1 dB Tustin, 0.2 dB backward Euler)."""
    ts = 2e-3
    continuous = analyse_loop(section_7_1_servo, ServoController(pid=PID_CORE), point)
    sampled = analyse_loop(section_7_1_servo, ServoController(pid=PID_CORE, sample_time=ts, discretization=method),
                           point)
    estimate = math.degrees(continuous.phase_margin.frequency * ts / 2)
    loss = continuous.phase_margin.value_deg - sampled.phase_margin.value_deg
    assert loss == pytest.approx(estimate, rel=0.005 if method == "tustin" else 0.05)
    loop = continuous.loop.open_loop
    delayed = lambda w: evaluate(loop, w)[0] * np.exp(-1j * w * ts / 2)  # noqa: E731
    w180 = brentq(lambda w: delayed(w).imag, 0.5 * continuous.gain_margin.frequency,
                  continuous.gain_margin.frequency * 1.01)
    expected = -20 * math.log10(abs(delayed(w180)))
    assert sampled.gain_margin.value_db == pytest.approx(expected, abs=0.1 if method == "tustin" else 0.2)


def test_integral_action_gives_infinite_static_stiffness(section_7_1_servo, point):
    analysis = analyse_loop(section_7_1_servo, ServoController(pid=PID_CORE), point)
    assert math.isinf(analysis.static_stiffness)
    assert math.isinf(analysis.K_v)
    assert analysis.dynamic_stiffness(0.01)[0] > 100 * analyse_position_loop(section_7_1_servo, 0.08, point).static_stiffness
