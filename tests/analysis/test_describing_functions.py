"""Describing functions and limit cycles against Rydberg ch. 8 (digest rydberg_ch8-9_appendix.md §1, §8).

Every reference number carries its tolerance and the digest section it comes from.
"""

import math
from dataclasses import dataclass, replace

import casadi as ca
import control
import numpy as np
import pytest

from workbench.analysis import analyse_position_loop, position_loop
from workbench.analysis.describing_functions import (
    CoulombFriction,
    DeadBand,
    Saturation,
    Threshold,
    numerical_describing_function,
    play_operator,
    predict_limit_cycle,
    predict_limit_cycles,
)
from workbench.errors import ParameterError

# Closed forms against Fourier analysis with 16384 samples per period: the midpoint rule is
# exact to ~1e-7 here, so 1e-4 catches any wrong factor or sign.
NUMERICAL_RTOL = 1e-4
OMEGA_H, DELTA_H = 94.3, 0.127      # Appendix-1 worst case (digest §3.9), rad/s and –
APPENDIX_GAIN = 0.0462              # Ksa for Am = 6 dB, A/V (digest §3.4)
RATED_CURRENT = 0.05                # iN, A
AMPLITUDES = [0.05, 0.2, 0.41, 1.0, 3.0, 40.0]


def dead_zone(x, half_width):
    return np.sign(x) * np.maximum(np.abs(x) - half_width, 0.0)


@dataclass(frozen=True)
class Oscillation:
    """Half peak-to-peak amplitude (unit of the signal) and frequency (rad/s) of a settled oscillation."""

    amplitude: float
    frequency: float


def settled_oscillation(time, signal, window):
    """Measure the oscillation over the last ``window`` seconds (upward crossings of its mean)."""
    late = time >= time[-1] - window
    t, y = time[late], signal[late] - signal[late].mean()
    up = np.nonzero((y[:-1] < 0) & (y[1:] >= 0))[0]
    crossings = t[up] - y[up] * (t[up + 1] - t[up]) / (y[up + 1] - y[up])
    return Oscillation((y.max() - y.min()) / 2, 2 * math.pi * (len(crossings) - 1) / (crossings[-1] - crossings[0]))


def servo_loop(loop_gain):
    """The digest §1.3.1 loop Kv/(s·(s²/ωh² + 2δh·s/ωh + 1)) at the Appendix-1 ωh, δh."""
    s = control.tf("s")
    return control.ss(loop_gain / (s * (s**2 / OMEGA_H**2 + 2 * DELTA_H * s / OMEGA_H + 1)))


# -- closed forms equal the numerical describing function ----------------------------------------

@pytest.mark.parametrize("amplitude", AMPLITUDES)
def test_saturation_equals_fourier_analysis(amplitude):
    expected = numerical_describing_function(lambda x: np.clip(x, -0.4, 0.4), amplitude)
    assert Saturation(limit=0.4).gain(amplitude) == pytest.approx(expected, rel=NUMERICAL_RTOL)


@pytest.mark.parametrize("amplitude", AMPLITUDES)
def test_dead_band_equals_fourier_analysis(amplitude):
    expected = numerical_describing_function(lambda x: dead_zone(x, 0.4), amplitude)
    assert DeadBand(half_width=0.4).gain(amplitude) == pytest.approx(expected, rel=NUMERICAL_RTOL, abs=1e-12)


@pytest.mark.parametrize("amplitude", AMPLITUDES)
def test_threshold_equals_fourier_analysis_of_a_play_operator(amplitude):
    expected = numerical_describing_function(lambda x: play_operator(x, 0.2), amplitude)
    assert Threshold(width=0.4).gain(amplitude) == pytest.approx(expected, rel=NUMERICAL_RTOL, abs=1e-12)


@pytest.mark.parametrize("amplitude", AMPLITUDES)
def test_coulomb_friction_equals_fourier_analysis(amplitude):
    expected = numerical_describing_function(lambda v: 300.0 * np.sign(v) + 2000.0 * v, amplitude)
    assert CoulombFriction(force=300.0, viscous=2000.0).gain(amplitude) == pytest.approx(expected, rel=NUMERICAL_RTOL)


def test_gain_is_vectorised_over_amplitudes():
    threshold = Threshold(width=0.4)
    gains = threshold.gain(np.array(AMPLITUDES))
    assert gains.shape == (len(AMPLITUDES),)
    assert gains == pytest.approx([threshold.gain(a) for a in AMPLITUDES], rel=1e-15)


# -- the digest's tables ---------------------------------------------------------------------------

@pytest.mark.parametrize("ratio, gain, inverse", [
    (1.0, 1.000, -1.00), (0.8, 0.896, -1.12), (0.6, 0.715, -1.40), (0.5, 0.609, -1.64),
    (0.4, 0.495, -2.02), (0.2, 0.253, -3.95), (0.1, 0.127, -7.87),
])
def test_saturation_table(ratio, gain, inverse):
    """Digest §1.3 [D] table, eq. (8-4); printed to 3 and 2 decimals (±0.0005, ±0.005)."""
    value = Saturation(limit=ratio).gain(1.0)
    assert value.real == pytest.approx(gain, abs=5e-4)
    assert (-1 / value).real == pytest.approx(inverse, abs=5e-3)


def test_saturation_slide_point():
    """Digest §1.3: "S/M = 0,4 ⇒ Gdf = 0,5", recomputed 0.4954 (±0.00005)."""
    assert Saturation(limit=0.4).gain(1.0).real == pytest.approx(0.4954, abs=5e-5)


def test_saturation_is_one_below_the_limit():
    """Eq. (8-4): Gdf = 1 for S ≥ M."""
    assert Saturation(limit=0.4).gain(np.array([0.1, 0.4])) == pytest.approx([1.0, 1.0], rel=1e-15)


@pytest.mark.parametrize("ratio, gain", [(0.5, 0.391), (0.2, 0.747), (0.1, 0.873)])
def test_dead_band_examples(ratio, gain):
    """Digest §1.4 [R]: dead-zone DF examples D/M → Gdf (±0.0005)."""
    assert DeadBand(half_width=ratio).gain(1.0).real == pytest.approx(gain, abs=5e-4)


def test_dead_band_passes_nothing_inside_the_band():
    assert DeadBand(half_width=0.4).gain(0.3) == 0


def test_backlash_example():
    """Digest §1.5 [R]: b/M = 0.1 gives |G| = 0.955 (±0.0005) at −6.89° (±0.005°)."""
    value = Threshold(width=0.2).gain(1.0)
    assert abs(value) == pytest.approx(0.955, abs=5e-4)
    assert math.degrees(np.angle(value)) == pytest.approx(-6.89, abs=5e-3)


@pytest.mark.parametrize("amplitude_percent, lag_deg", [(100, 0.36), (25, 1.44), (17.9, 2.0), (10, 3.5), (5, 6.9)])
def test_threshold_phase_lag(amplitude_percent, lag_deg):
    """Digest §1.5 [D]: Δi_TH = 1 % iN full width (b = 0.5 % iN), lag at amplitudes in % iN (±0.05° as printed)."""
    value = Threshold(width=0.01 * RATED_CURRENT).gain(amplitude_percent / 100 * RATED_CURRENT)
    assert -math.degrees(np.angle(value)) == pytest.approx(lag_deg, abs=0.05)


def test_threshold_output_is_stuck_below_half_the_width():
    """A reversal smaller than the play never moves the output: N = 0 for a ≤ b."""
    assert Threshold(width=0.4).gain(0.2) == 0


# -- limit cycles of the §1.3.1 servo with saturation -------------------------------------------

def test_no_limit_cycle_below_the_stability_limit():
    """§1.3.1: at Kv < 2δhωh (here Kv = 12, Am = 6 dB) L(jωh) > −1, no intersection with −1/Gdf ≤ −1."""
    assert predict_limit_cycle(servo_loop(12.0), Saturation(limit=0.1), amplitude_range=(1e-4, 1e3)) is None


def test_limit_cycle_above_the_stability_limit_is_at_omega_h():
    """§1.3.1 [R]: at Kv > 2δhωh the loop crosses −1/Gdf at ω = ωh with Gdf(a) = 2δhωh/Kv."""
    loop_gain = 1.7 * 2 * DELTA_H * OMEGA_H
    saturation = Saturation(limit=0.1)
    cycle = predict_limit_cycle(servo_loop(loop_gain), saturation, amplitude_range=(1e-4, 1e3))
    assert cycle.frequency == pytest.approx(OMEGA_H, rel=1e-9)
    assert saturation.gain(cycle.amplitude).real == pytest.approx(2 * DELTA_H * OMEGA_H / loop_gain, rel=1e-9)


def test_saturation_limit_cycle_is_stable():
    """§1.3.1: "the oscillations will still continue": growing a moves −1/Gdf out of the encircled region."""
    cycle = predict_limit_cycle(servo_loop(2.0 * 2 * DELTA_H * OMEGA_H), Saturation(limit=0.1), (1e-4, 1e3))
    assert cycle.stable


def test_sampling_lowers_the_limit_cycle_frequency():
    """The §1.3.1 loop sampled with a zero-order hold at Ts = 1 ms: the hold's lag ωh·Ts/2 moves
    the phase crossover down by about (ωh·Ts/2)·δh·ωh = 0.565 rad/s (the resonance's phase slope
    is 1/(δh·ωh)); measured 0.560 rad/s, asserted ±5 %. The limit cycle stays stable."""
    sample_time = 1e-3
    loop = control.c2d(servo_loop(2.0 * 2 * DELTA_H * OMEGA_H), sample_time, "zoh")
    cycle = predict_limit_cycle(loop, Saturation(limit=0.1), amplitude_range=(1e-4, 1e3))
    assert OMEGA_H - cycle.frequency == pytest.approx(OMEGA_H * sample_time / 2 * DELTA_H * OMEGA_H, rel=0.05)
    assert cycle.stable


def test_dead_band_limit_cycle_in_an_unstable_loop_is_unstable():
    """Dead band: Gdf grows from 0 to 1 with a, so −1/Gdf moves into the encircled region (small
    oscillations die out, large ones grow); predict_limit_cycle returns only stable ones."""
    loop = servo_loop(2.0 * 2 * DELTA_H * OMEGA_H)
    cycles = predict_limit_cycles(loop, DeadBand(half_width=0.1), amplitude_range=(1e-4, 1e3))
    assert [cycle.stable for cycle in cycles] == [False]
    assert predict_limit_cycle(loop, DeadBand(half_width=0.1), amplitude_range=(1e-4, 1e3)) is None


# -- limit cycles with a threshold (complex describing function) ----------------------------------

def test_threshold_does_not_make_the_appendix_servo_hunt(appendix1_servo):
    """Appendix 1 c4: Δi_TH = 0.5 % iN at Ksa = 0.0462 A/V (Am = 6 dB) only gives a position error:
    in the third quadrant Re L(jω) ≥ −0.51 while −1/N lies at Re ≤ −1, so no limit cycle."""
    point = appendix1_servo.operating_point(position=0.5)
    loop = position_loop(appendix1_servo, APPENDIX_GAIN, point).open_loop
    threshold = Threshold(width=0.005 * RATED_CURRENT)
    assert predict_limit_cycles(loop, threshold, amplitude_range=(1e-6, 1.0)) == ()


def test_threshold_gives_an_unstable_and_a_stable_limit_cycle():
    """Backlash in the stable loop 1.5/(s·(1 + s)²): as a falls, −1/N leaves −1 (not encircled),
    enters the region encircled by L and leaves it again: two intersections, the larger one
    stable (0.119 at 0.279 rad/s unstable, 0.574 at 0.814 rad/s stable)."""
    s = control.tf("s")
    cycles = predict_limit_cycles(control.ss(1.5 / (s * (1 + s) ** 2)), Threshold(width=0.2), (1e-3, 1e3))
    assert [cycle.stable for cycle in cycles] == [False, True]


def test_threshold_limit_cycle_satisfies_the_harmonic_balance():
    """Eq. (8-3): L(jω) = −1/N(a) at the predicted (a, ω), to the solver tolerance."""
    s = control.tf("s")
    loop, threshold = control.ss(1.5 / (s * (1 + s) ** 2)), Threshold(width=0.2)
    cycle = predict_limit_cycle(loop, threshold, (1e-3, 1e3))
    value = loop(1j * cycle.frequency)
    assert 1 + threshold.gain(cycle.amplitude) * value == pytest.approx(0, abs=1e-9)


def test_threshold_limit_cycle_matches_a_play_operator_simulation():
    """Loop 1.5/(s·(1 + s)²) with a play of half-width 0.1 in negative feedback, simulated in exact
    zero-order-hold steps of 10 ms for 300 s. Measured: amplitude 0.597 vs predicted 0.574 (+4.0 %),
    frequency 0.817 vs 0.814 rad/s (+0.4 %); asserted within 10 %."""
    s = control.tf("s")
    loop = control.ss(1.5 / (s * (1 + s) ** 2))
    cycle = predict_limit_cycle(loop, Threshold(width=0.2), (1e-3, 1e3))
    step, count = 0.01, 30000
    discrete = control.c2d(loop, step, "zoh")
    a, b, c = (np.asarray(m, dtype=float) for m in (discrete.A, discrete.B, discrete.C))
    x, output, error = np.zeros(a.shape[0]), 0.0, np.empty(count)
    for k in range(count):
        error[k] = -(c @ x)[0] + (1.5 * cycle.amplitude if k == 0 else 0.0)  # kick above the cycle
        output = min(max(output, error[k] - 0.1), error[k] + 0.1)
        x = a @ x + b[:, 0] * output
    measured = settled_oscillation(np.arange(count) * step, error, window=90.0)
    assert measured.amplitude == pytest.approx(cycle.amplitude, rel=0.1)
    assert measured.frequency == pytest.approx(cycle.frequency, rel=0.1)


# -- the Appendix-1 servo: prediction against the nonlinear simulation ---------------------------

def simulate_position_loop(servo, amplifier_gain, point, duration=3.0):
    """Nonlinear closed loop ``i = Ksa·Kf·(x_ref − x)`` (the valve saturates i), from a 0.1 mm offset.

    CVODES in scaled states; returns the oscillation of the current command over the last 0.25 s,
    after checking that it equals the one over the 0.25 s before (settled).
    """
    scale = servo.state_scale
    x = ca.SX.sym("x", len(servo.state_names))
    reference = point.state[0]
    command = amplifier_gain * servo.transducer_gain * (reference - x[0] * scale[0])
    derivative, _ = servo.function(x * scale, ca.vertcat(command, 0.0))
    time = np.linspace(0.0, duration, int(duration * 4000) + 1)
    integrator = ca.integrator("closed_loop", "cvodes", {"x": x, "ode": derivative / scale}, 0.0, time,
                               {"abstol": 1e-10, "reltol": 1e-8})
    start = point.state + np.eye(len(scale))[0] * 1e-4
    states = np.asarray(integrator(x0=start / scale)["xf"]).T * scale
    current = amplifier_gain * servo.transducer_gain * (reference - states[:, 0])
    earlier = time <= duration - 0.25
    previous = settled_oscillation(time[earlier], current[earlier], window=0.25)
    last = settled_oscillation(time, current, window=0.25)
    assert last.amplitude == pytest.approx(previous.amplitude, rel=1e-3), "oscillation has not settled"
    return last


@pytest.fixture
def unstable_gain(appendix1_servo):
    """1.5 × the critical Ksa (Am = 0 dB): 0.0462·10^(Am/20) = 0.09238 A/V, from the exact margin."""
    point = appendix1_servo.operating_point(position=0.5)
    margin = analyse_position_loop(appendix1_servo, APPENDIX_GAIN, point).gain_margin
    assert APPENDIX_GAIN * margin.value == pytest.approx(0.0925, abs=5e-4)
    return 1.5 * APPENDIX_GAIN * margin.value


def test_current_saturation_limit_cycle_matches_nonlinear_simulation(appendix1_servo, unstable_gain):
    """Acceptance check: Appendix-1 servo at 1.5 × the critical Ksa, current limited at 1 % iN.

    Predicted with Saturation(0.5 mA) on L = position_loop(...).open_loop (broken at the valve
    current): 0.904 mA at 94.28 rad/s. The full nonlinear servo (CVODES) settles at 0.853 mA
    (−5.6 %) and 94.26 rad/s (−0.02 %). The rest of the error is the valve's flow law, which the
    DF leaves out (Kc grows with spool opening, Kqi falls as the load pressure swings, 0.12·ps
    here); it grows with the limit: −1.1 % at 0.2 % iN, −2.2 % at 0.4 % iN, −11 % at 2 % iN.
    At the default limit iN the DF does not apply at all (next test).
    """
    limit = 0.01 * RATED_CURRENT
    servo = replace(appendix1_servo, valve=replace(appendix1_servo.valve, current_limit=limit))
    point = servo.operating_point(position=0.5)
    loop = position_loop(servo, unstable_gain, point).open_loop
    cycle = predict_limit_cycle(loop, Saturation(limit=limit), amplitude_range=(1e-6, 1.0))
    measured = simulate_position_loop(servo, unstable_gain, point)
    assert measured.amplitude == pytest.approx(cycle.amplitude, rel=0.1)
    assert measured.frequency == pytest.approx(cycle.frequency, rel=0.1)


def test_rated_current_saturation_does_not_limit_the_appendix_oscillation(appendix1_servo, unstable_gain):
    """With the default limit iN the saturation DF predicts 90.4 mA, but the nonlinear servo settles
    at 4.72 mA (94.25 rad/s), far below iN: the valve's flow law limits the oscillation first. Its
    Kc rises with spool opening (1.2e-11 at null, 1.8e-11 m⁵/(N·s) at 5 mA: +50 % damping) and its
    Kqi falls as the load pressure swings (peak 0.65·ps here; −28 % at ps/2). (1.2 × critical:
    69.1 mA predicted, 2.09 mA simulated; 2 ×: 124 mA, 8.43 mA.)
    """
    point = appendix1_servo.operating_point(position=0.5)
    loop = position_loop(appendix1_servo, unstable_gain, point).open_loop
    cycle = predict_limit_cycle(loop, Saturation(limit=RATED_CURRENT), amplitude_range=(1e-6, 1.0))
    measured = simulate_position_loop(appendix1_servo, unstable_gain, point)
    assert cycle.amplitude > RATED_CURRENT
    assert measured.amplitude < 0.2 * RATED_CURRENT


# -- bad input ---------------------------------------------------------------------------------------

@pytest.mark.parametrize("make", [
    lambda v: Saturation(limit=v), lambda v: DeadBand(half_width=v), lambda v: Threshold(width=v),
    lambda v: CoulombFriction(force=v),
], ids=["saturation", "dead_band", "threshold", "coulomb"])
@pytest.mark.parametrize("value", [0.0, -1.0, math.nan])
def test_non_positive_parameter_is_rejected(make, value):
    with pytest.raises(ParameterError):
        make(value)


def test_negative_viscous_friction_is_rejected():
    with pytest.raises(ParameterError):
        CoulombFriction(force=1.0, viscous=-1.0)


@pytest.mark.parametrize("amplitude", [0.0, -1.0, math.inf, np.array([1.0, 0.0])])
def test_non_positive_amplitude_is_rejected(amplitude):
    with pytest.raises(ParameterError):
        Saturation(limit=1.0).gain(amplitude)


def test_numerical_describing_function_rejects_non_positive_amplitude():
    with pytest.raises(ParameterError):
        numerical_describing_function(np.tanh, 0.0)


@pytest.mark.parametrize("amplitude_range", [(0.0, 1.0), (1.0, 1.0), (2.0, 1.0)])
def test_bad_amplitude_range_is_rejected(amplitude_range):
    with pytest.raises(ParameterError):
        predict_limit_cycles(servo_loop(12.0), Saturation(limit=0.1), amplitude_range)


def test_multivariable_loop_is_rejected(appendix1_servo):
    plant = position_loop(appendix1_servo, APPENDIX_GAIN, appendix1_servo.operating_point(position=0.5)).plant
    with pytest.raises(ParameterError):
        predict_limit_cycles(plant, Saturation(limit=0.1), (1e-3, 1.0))
