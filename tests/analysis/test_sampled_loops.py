"""Sampled loops certified as sampled: the ZOH plant and the discrete controller at z = e^{jωTs} up to π/Ts.

The Appendix-1 P loop (rydberg_ch8-9_appendix.md §3: K_sa = 0.0462 A/V, K_f = 10 V/m, so k_p = 0.462 A/m)
sampled at Ts = 0.1 s crosses the negative real axis exactly at the Nyquist frequency, L(z = −1) = −0.529:
its gain margin is 5.53 dB there (not ``inf``), and the loop is unstable at 1.9× the gain. Every measure is
checked against python-control on the discrete loop and against the closed-loop poles.
"""

import math

import control
import numpy as np
import pytest

from workbench.analysis import analyse_loop, analyse_plant_loop
from workbench.analysis.frequency import (
    evaluate,
    frequency_grid,
    gain_margin,
    peak,
    phase_margin,
)
from workbench.controllers import PID, ServoController
from workbench.specs import DampingSpec
from workbench.specs.base import Evidence

BOOK_KP = 0.462  # A/m: K_sa·K_f = 0.0462 A/V · 10 V/m


@pytest.fixture
def point(appendix1_servo):
    return appendix1_servo.operating_point(position=0.5)


def sampled(servo, point, ts: float, kp: float = BOOK_KP):
    return analyse_loop(servo, ServoController(pid=PID(kp=kp), sample_time=ts), point)


def largest_pole_modulus(analysis) -> float:
    return float(np.max(np.abs(analysis.loop.system.poles())))


def test_appendix1_p_loop_at_100_ms_crosses_at_nyquist(appendix1_servo, point):
    """GM = −20·log10|L(−1)| = 5.53 dB at ω = π/Ts, L(−1) from python-control's own evaluation (1e-9 dB)."""
    analysis = sampled(appendix1_servo, point, 0.1)
    loop = analysis.loop.open_loop
    at_nyquist = complex(control.evalfr(loop, -1.0))
    assert at_nyquist.real == pytest.approx(-0.53, abs=0.005) and abs(at_nyquist.imag) < 1e-12
    assert analysis.gain_margin.value_db == pytest.approx(-20 * math.log10(abs(at_nyquist)), abs=1e-9)
    assert analysis.gain_margin.value_db == pytest.approx(5.53, abs=0.01)
    assert analysis.gain_margin.frequency == math.pi / 0.1


def test_nyquist_margin_puts_a_closed_loop_pole_on_the_unit_circle(appendix1_servo, point):
    """At kp·10^(GM/20) the loop has a pole at z = −1; 1 % inside it is stable, and ×1.9 is unstable."""
    margin = sampled(appendix1_servo, point, 0.1).gain_margin
    critical = sampled(appendix1_servo, point, 0.1, BOOK_KP * margin.value)
    assert largest_pole_modulus(critical) == pytest.approx(1.0, abs=1e-9)
    assert sampled(appendix1_servo, point, 0.1, BOOK_KP * margin.value * 0.99).stable
    assert not sampled(appendix1_servo, point, 0.1, BOOK_KP * 1.9).stable


def test_interior_crossover_equals_python_control(appendix1_servo, point):
    """Ts = 20 ms: the phase crossover moves inside the axis (82.1 rad/s); GM and PM as python-control's
    polynomial method on the discrete L (1e-6 dB, 1e-6°), and the critical gain has a pole on |z| = 1."""
    analysis = sampled(appendix1_servo, point, 0.02)
    gm, pm, _, w180, wc, _ = control.stability_margins(analysis.loop.open_loop, returnall=True, epsw=1e-3)
    assert analysis.gain_margin.value_db == pytest.approx(20 * math.log10(gm[0]), abs=1e-6)
    assert analysis.gain_margin.frequency == pytest.approx(w180[0], rel=1e-9)
    assert analysis.phase_margin.value_deg == pytest.approx(pm[0], abs=1e-6)
    assert analysis.phase_margin.frequency == pytest.approx(wc[0], rel=1e-9)
    critical = sampled(appendix1_servo, point, 0.02, BOOK_KP * analysis.gain_margin.value)
    assert largest_pole_modulus(critical) == pytest.approx(1.0, abs=1e-9)


def test_grid_ends_exactly_at_nyquist(appendix1_servo, point):
    loop = sampled(appendix1_servo, point, 0.1).loop.open_loop
    grid = frequency_grid(loop)
    assert grid[-1] == math.pi / 0.1 and np.all(np.diff(grid) > 0)
    assert evaluate(loop, grid[-1])[0].imag == 0.0  # z = −1 exactly: L is real there


def test_bandwidth_that_never_drops_up_to_nyquist_is_nyquist(appendix1_servo, point):
    """|T| stays above −3 dB of |T(1)| on a dense independent grid up to π/Ts (it peaks there, |T(−1)| = 1.12):
    the bandwidth is at least π/Ts, reported as π/Ts."""
    analysis = sampled(appendix1_servo, point, 0.1)
    tracking = analysis.loop.channel("position", "reference")
    omega = np.linspace(1e-3, math.pi / 0.1, 20001)
    magnitude = np.abs(control.frequency_response(tracking, omega).complex).ravel()
    assert magnitude.min() > abs(control.dcgain(tracking)) * 10 ** (-3 / 20)
    assert analysis.bandwidth == math.pi / 0.1


def test_sampled_bandwidth_below_nyquist_equals_dense_evaluation(appendix1_servo, point):
    """Ts = 5 ms: −3 dB crossing found by bisection on python-control's response (1e-6 relative)."""
    analysis = sampled(appendix1_servo, point, 0.005)
    tracking = analysis.loop.channel("position", "reference")
    level = abs(control.dcgain(tracking)) * 10 ** (-3 / 20)
    low, high = 1.0, 100.0
    for _ in range(60):
        middle = math.sqrt(low * high)
        above = abs(complex(control.evalfr(tracking, np.exp(1j * middle * 0.005)))) > level
        low, high = (middle, high) if above else (low, middle)
    assert analysis.bandwidth == pytest.approx(low, rel=1e-6)


def test_sensitivity_peak_at_nyquist_is_the_end_value(appendix1_servo, point):
    """At 1.8× the book's gain (Ts = 0.1 s) the locus comes closest to −1 at z = −1 (L = −0.95): the peak is
    1/|1 + L(−1)| = 20.8 at ω = π/Ts exactly, the end of the axis."""
    loop = sampled(appendix1_servo, point, 0.1, 1.8 * BOOK_KP).loop.open_loop
    value, omega = peak(loop, lambda value: 1.0 / abs(1.0 + value))
    assert omega == math.pi / 0.1
    assert value == pytest.approx(1.0 / abs(1.0 + complex(control.evalfr(loop, -1.0))), rel=1e-12)


def test_zoh_keeps_the_loop_gain_and_static_stiffness(appendix1_servo, point):
    """A ZOH plant has the continuous plant's DC gain and integrator gain: K_v and the stiffness of the P loop are
    unchanged by sampling (1e-9), and the stiffness equals −1/dcgain of python-control's discrete compliance."""
    continuous = analyse_loop(appendix1_servo, ServoController(pid=PID(kp=BOOK_KP)), point)
    analysis = sampled(appendix1_servo, point, 0.1)
    assert analysis.K_v == pytest.approx(continuous.K_v, rel=1e-9)
    assert analysis.static_stiffness == pytest.approx(continuous.static_stiffness, rel=1e-9)
    compliance = analysis.loop.channel("position", "load_force")
    assert analysis.static_stiffness == pytest.approx(-1.0 / control.dcgain(compliance), rel=1e-9)


def test_velocity_constant_is_the_discrete_limit(appendix1_servo, point):
    """K_v = lim_{z→1} (z − 1)/Ts · L(z) with L broken at the position feedback, from python-control at z → 1."""
    analysis = sampled(appendix1_servo, point, 0.02)
    loop = analysis.loop.broken_at("position_feedback")
    z = 1.0 + 1e-7
    assert analysis.K_v == pytest.approx(((z - 1) / 0.02 * complex(control.evalfr(loop, z))).real, rel=1e-5)


def test_damping_comes_from_the_discrete_poles(appendix1_servo, point):
    """ζ of the closed-loop poles mapped by s = ln(z)/Ts, as python-control's ``damp`` (1e-12)."""
    analysis = sampled(appendix1_servo, point, 0.02)
    _, zeta, poles = control.damp(analysis.loop.system, doprint=False)
    oscillatory = zeta[np.abs(np.angle(poles)) > 0]
    assert DampingSpec(limit=0.1).measure(Evidence(analysis=analysis)) == pytest.approx(oscillatory.min(), abs=1e-12)


def test_sampled_negative_dc_gain_is_a_crossover_at_z_equal_one():
    """The open-loop unstable type-0 loop 4(s + 1)/((s − 1)(s/10 + 1)³) sampled at 10 ms keeps L(z = 1) = −4:
    a gain-reduction margin of 12.04 dB at ω = 0; at 1/4 of the gain the closed loop has a pole at z = 1."""
    s = control.tf("s")
    loop = control.sample_system(control.ss(4 * (s + 1) / ((s - 1) * (s / 10 + 1) ** 3)), 0.01, method="zoh")
    margin = gain_margin(loop)
    assert margin.reduction_frequency == 0.0
    assert margin.reduction_db == pytest.approx(20 * math.log10(4.0), abs=1e-9)
    poles = control.feedback(loop * 10 ** (-margin.reduction_db / 20), 1).poles()
    assert np.max(np.abs(poles)) == pytest.approx(1.0, abs=1e-9)


def test_sampled_lti_plant_loop_margins_match_python_control():
    """Any LTI plant: 50/(s(s/20 + 1)) with a sampled P controller at 10 ms, phase margin and the certified
    gain margin against python-control on the ZOH loop."""
    s = control.tf("s")
    plant = control.ss(50 / (s * (s / 20 + 1)), inputs=["current"], outputs=["position"])
    analysis = analyse_plant_loop(plant, ServoController(pid=PID(kp=1.0), sample_time=0.01))
    gm, pm, _, _, _, _ = control.stability_margins(analysis.loop.open_loop, returnall=True, epsw=1e-3)
    assert analysis.phase_margin.value_deg == pytest.approx(pm[0], abs=1e-6)
    assert analysis.gain_margin.value_db == pytest.approx(20 * math.log10(gm[0]), abs=1e-6)
    assert phase_margin(analysis.loop.open_loop) == analysis.phase_margin
