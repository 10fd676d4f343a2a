"""Rule-based designs against Rydberg's rules (§4.2, §7.2, §7.4, §7.9.1, §9.4, Appendix 1) and the certified analysis.

Reference numbers: rydberg_ch8-9_appendix.md (§2.4 [D] Takahashi illustration, §3.4 Appendix 1) and
rydberg_ch6-7.md (§2.3.4, §2.3.6, §2.3.11, §3.1 E4); Kf = 10 V/m converts the Appendix's A/V to A/m.
"""

import math
from dataclasses import replace

import pytest

from workbench.analysis import analyse_loop, analyse_position_loop, gain_margin
from workbench.errors import ParameterError
from workbench.plants import FirstOrderValve, MassLoad
from workbench.tuning.rules import (
    critical_gain,
    rydberg_pressure_feedback,
    rydberg_proportional,
    rydberg_velocity_acceleration,
    takahashi,
    worst_case_point,
    ziegler_nichols,
)

KF = 10.0      # V/m, Appendix-1 transducer
AREA = 0.002   # m², Appendix-1 piston
EXACT = 1e-6   # relative: rule and certified analysis share the exact linear model
SIX_DB = 10 ** (-6 / 20)


@pytest.fixture
def point(appendix1_servo):
    return appendix1_servo.operating_point(position=0.5)  # mid-stroke, the worst case


@pytest.fixture
def plant(appendix1_servo, point):
    return appendix1_servo.characteristics(point)


def position_loop_margin(analysis) -> float:
    """A_m of the position loop with the stabilising feedbacks closed, dB."""
    return gain_margin(analysis.loop.broken_at("position_feedback")).value_db


# -- rydberg_proportional ---------------------------------------------------------------------------------

def test_proportional_gain_matches_appendix_1(appendix1_servo, point):
    """App. 1 b3) [D]: the exact K_v,max for 6.0 dB is 12.03 1/s; K_sa = K_v·A_p/(K_qi0·K_f) ≈ 0.0463 A/V
    (the book's 0.046 is for K_v = 12 and K_qi0 rounded)."""
    design = rydberg_proportional(appendix1_servo, point)
    assert design.K_v == pytest.approx(12.03, abs=0.005)
    assert design["K_sa"] == pytest.approx(0.0463, abs=5e-5)


@pytest.fixture
def proportional(appendix1_servo, point):
    """Certified analysis of the P design at 6 dB, the baseline of the stiffness ratios."""
    return analyse_loop(appendix1_servo, rydberg_proportional(appendix1_servo, point).controller, point)


def test_proportional_certified_margin_is_the_requested_one(proportional):
    assert proportional.gain_margin.value_db == pytest.approx(6.0, abs=0.01)


def test_proportional_default_point_is_the_worst_case(appendix1_servo, point):
    """Eq. (4-26a): the lowest resonance is at mid-stroke; a gain designed there has more margin off-centre."""
    assert worst_case_point(appendix1_servo).state[0] == pytest.approx(0.5, rel=1e-6)
    design = rydberg_proportional(appendix1_servo)
    assert design.K_v == pytest.approx(rydberg_proportional(appendix1_servo, point).K_v, rel=1e-9)
    off_centre = appendix1_servo.operating_point(position=0.2)
    assert analyse_loop(appendix1_servo, design.controller, off_centre).gain_margin.value_db > 6.0


# -- rydberg_velocity_acceleration (§7.9.1) -----------------------------------------------------------------

KVFV, DAMPING = 4.0, 0.5


@pytest.fixture
def state_feedback(appendix1_servo, point):
    design = rydberg_velocity_acceleration(appendix1_servo, point, kvfv=KVFV, target_damping=DAMPING)
    return design, analyse_loop(appendix1_servo, design.controller, point)


def test_velocity_feedback_raises_the_resonance_by_root_kvfv(state_feedback, plant):
    """§7.9.1: ω′h = ωh·√Kvfv."""
    _, analysis = state_feedback
    assert analysis.omega_h == pytest.approx(plant.omega_h * math.sqrt(KVFV), rel=EXACT)


def test_acceleration_feedback_reaches_the_target_damping(state_feedback):
    """§7.9.1: δ′h = (ω′h/2)·(2δh/(ωh·Kvfv) + KfAC/Kvfv) with KfAC solved for the target."""
    _, analysis = state_feedback
    assert analysis.delta_h == pytest.approx(DAMPING, rel=EXACT)


def test_velocity_acceleration_loop_gain_is_set_by_the_new_mode(state_feedback, plant):
    """K′v = 2δ′h·ω′h·10^(−Am/20) = (δh·ωh + KfAC·ωh²/2)·2·10^(−Am/20) ([D] identity, independent of Kvfv)."""
    design, analysis = state_feedback
    assert analysis.K_v == pytest.approx(2 * DAMPING * plant.omega_h * math.sqrt(KVFV) * SIX_DB, rel=EXACT)
    identity = 2 * SIX_DB * (plant.delta_h * plant.omega_h + design["K_fAC"] * plant.omega_h**2 / 2)
    assert design.K_v == pytest.approx(identity, rel=1e-12)


def test_velocity_acceleration_stiffness_ratio(state_feedback, proportional, plant):
    """§7.9.1 [D]: Sc,va/Sc = Kvfv·(1 + KfAC·ωh/(2δh)), against the P design at the same margin."""
    design, analysis = state_feedback
    ratio = KVFV * (1 + design["K_fAC"] * plant.omega_h / (2 * plant.delta_h))
    assert analysis.static_stiffness / proportional.static_stiffness == pytest.approx(ratio, rel=EXACT)
    assert design["stiffness_ratio"] == pytest.approx(ratio, rel=1e-12)


@pytest.mark.parametrize("margin_db", [6.0, 10.0])
def test_velocity_acceleration_position_loop_margin(appendix1_servo, point, margin_db):
    """The requested Am at the position-feedback break, inner loops closed (static valve: within 0.05 dB)."""
    design = rydberg_velocity_acceleration(appendix1_servo, point, kvfv=KVFV, kfac=0.002,
                                           amplitude_margin_db=margin_db)
    analysis = analyse_loop(appendix1_servo, design.controller, point)
    assert position_loop_margin(analysis) == pytest.approx(margin_db, abs=0.05)


def test_target_damping_and_kfac_give_the_same_design(appendix1_servo, point, state_feedback):
    by_target, _ = state_feedback
    by_gain = rydberg_velocity_acceleration(appendix1_servo, point, kvfv=KVFV, kfac=by_target["K_fAC"])
    assert by_gain.controller.values() == pytest.approx(by_target.controller.values(), rel=1e-12)


def test_velocity_feedback_alone_matches_section_7_4(section_7_1_servo):
    """§7.4 / E4 (Kvfv = 10, §7.1 servo): ωhv = 408.25 rad/s, δhv = 0.04899 [D]; Kvv = Kv of the P design; Sc ×Kvfv."""
    point = section_7_1_servo.operating_point(position=0.2)
    design = rydberg_velocity_acceleration(section_7_1_servo, point, kvfv=10.0)
    analysis = analyse_loop(section_7_1_servo, design.controller, point)
    proportional = analyse_loop(section_7_1_servo, rydberg_proportional(section_7_1_servo, point).controller, point)
    assert analysis.omega_h == pytest.approx(408.25, rel=1e-4)   # E4 rounds to 5 figures
    assert analysis.delta_h == pytest.approx(0.04899, rel=1e-3)  # E4 rounds to 4 figures
    assert analysis.K_v == pytest.approx(proportional.K_v, rel=EXACT)
    assert analysis.static_stiffness == pytest.approx(10.0 * proportional.static_stiffness, rel=EXACT)


# -- rydberg_pressure_feedback (§7.2) ---------------------------------------------------------------------

def designed_pressure_feedback(servo, point, high_pass_time):
    design = rydberg_pressure_feedback(servo, point, target_damping=DAMPING, high_pass_time=high_pass_time)
    return design, analyse_loop(servo, design.controller, point)


@pytest.fixture
def proportional_pressure(appendix1_servo, point):
    """δ′h = 0.5 by proportional pressure feedback, and its analysis."""
    return designed_pressure_feedback(appendix1_servo, point, None)


@pytest.fixture
def dynamic_pressure(appendix1_servo, point):
    """δ′h = 0.5 by dynamic pressure feedback, τ = 0.1 s (1/τ ≈ ωh/9.4), and its analysis."""
    return designed_pressure_feedback(appendix1_servo, point, 0.1)


def test_proportional_pressure_feedback_reaches_the_target_damping(proportional_pressure):
    _, analysis = proportional_pressure
    assert analysis.delta_h == pytest.approx(DAMPING, rel=1e-4)


def test_proportional_pressure_feedback_position_loop_margin(proportional_pressure):
    _, analysis = proportional_pressure
    assert position_loop_margin(analysis) == pytest.approx(6.0, abs=0.01)


def test_proportional_pressure_feedback_stiffness(proportional_pressure, proportional):
    """§7.2: Sc(0) = Kv·Ap²/K′ce — with Kv re-tuned to δ′h·ωh that is the P design's stiffness (§2.4 table [D])."""
    design, analysis = proportional_pressure
    assert analysis.static_stiffness == pytest.approx(design.K_v * AREA**2 / design["K_ce_prime"], rel=EXACT)
    assert analysis.static_stiffness == pytest.approx(proportional.static_stiffness, rel=EXACT)


def test_dynamic_pressure_feedback_keeps_the_static_stiffness(dynamic_pressure, plant):
    """§7.2, App. 1 c3): Sc(0) = Kv·Ap²/Kce with the raised Kv: 15.8e6 N/m, above the required 5e6 N/m (c2)."""
    design, analysis = dynamic_pressure
    assert analysis.static_stiffness == pytest.approx(design.K_v * AREA**2 / plant.K_ce, rel=EXACT)
    assert analysis.static_stiffness > 5.0e6


def test_dynamic_pressure_feedback_damps_about_as_much(dynamic_pressure):
    """Measured δ′h is 3.6 % above the target (the high-pass adds phase lead at ωh); 5 % allowed."""
    _, analysis = dynamic_pressure
    assert analysis.delta_h == pytest.approx(DAMPING, rel=0.05)


def test_pressure_feedback_with_viscous_friction_scales_only_the_valve_damping(appendix1_servo):
    """Bp = 5000 N·s/m (δh = 0.156): K′ce from the §2.3.1 model still gives δ′h exactly (the book's
    K′ce = Kce·δ′h/δh, which scales the friction share too, would be 16 % short in K′ce)."""
    servo = replace(appendix1_servo, load=MassLoad(mass=900.0, viscous_damping=5000.0))
    point = servo.operating_point(position=0.5)
    _, analysis = designed_pressure_feedback(servo, point, None)
    assert analysis.delta_h == pytest.approx(DAMPING, rel=1e-4)


# -- critical_gain ---------------------------------------------------------------------------------------

def test_critical_gain_of_appendix_servo(appendix1_servo, point):
    """ch8-9 §2.4 [D]: K_v,crit = 24.0 1/s, K_C = 0.0924 A/V, T_C = 0.0666 s (3 figures: 1 %)."""
    critical = critical_gain(appendix1_servo, point)
    assert critical.K_v == pytest.approx(24.0, rel=0.01)
    assert critical.gain / KF == pytest.approx(0.0924, rel=0.01)
    assert critical.period == pytest.approx(0.0666, rel=0.01)


def test_critical_gain_of_ideal_valve_is_the_closed_form(appendix1_servo, point, plant):
    """Eq. (4-25) at Am = 0: K_v,crit = 2δh·ωh, oscillation at ωh."""
    critical = critical_gain(appendix1_servo, point)
    assert critical.K_v == pytest.approx(2 * plant.delta_h * plant.omega_h, rel=EXACT)
    assert critical.frequency == pytest.approx(plant.omega_h, rel=EXACT)


def test_critical_gain_counts_valve_dynamics(appendix1_servo):
    """ωv = 200 rad/s: the P loop at the measured K_C has 0 dB margin; the lag moves ω180 below ωh."""
    servo = replace(appendix1_servo, valve=replace(appendix1_servo.valve, dynamics=FirstOrderValve(bandwidth=200.0)))
    point = servo.operating_point(position=0.5)
    critical = critical_gain(servo, point)
    assert analyse_position_loop(servo, critical.gain / KF, point).gain_margin.value_db == pytest.approx(0.0, abs=1e-6)
    assert critical.frequency < servo.characteristics(point).omega_h


# -- takahashi (§9.4) ------------------------------------------------------------------------------------

@pytest.fixture
def takahashi_design(appendix1_servo, point):
    return takahashi(appendix1_servo, point, sample_time=1e-3)


def test_takahashi_gains_match_digest(takahashi_design):
    """ch8-9 §2.4 [D], Ts = 1 ms: T_D = 4.62e-4 A·s/V, 1/T_I = 1.66 A/(V·s), K_P = 0.0546 A/V (3 figures: 1 %)."""
    pid = takahashi_design.controller.pid
    assert pid.kd / KF == pytest.approx(4.62e-4, rel=0.01)
    assert pid.ki / KF == pytest.approx(1.66, rel=0.01)
    assert pid.kp / KF == pytest.approx(0.0546, rel=0.01)


def test_takahashi_proportional_part_matches_digest(appendix1_servo, point, takahashi_design):
    """ch8-9 §2.4 [D]: K_v = 14.2 1/s and a P-only Am of 4.6 dB (measured 4.57; 1 %)."""
    assert takahashi_design.K_v == pytest.approx(14.2, rel=0.01)
    p_only = analyse_position_loop(appendix1_servo, takahashi_design.controller.pid.kp / KF, point)
    assert p_only.gain_margin.value_db == pytest.approx(4.6, rel=0.01)


def test_takahashi_controller_is_sampled_and_stable(appendix1_servo, point, takahashi_design):
    """Sampled at Ts (measured Am 4.74 dB, φm 36.9° with the ZOH plant)."""
    assert takahashi_design.controller.sample_time == 1e-3
    analysis = analyse_loop(appendix1_servo, takahashi_design.controller, point)
    assert analysis.stable
    assert analysis.gain_margin.value_db > 0


def test_takahashi_derivative_filter(takahashi_design):
    """T_f = T_d/N with the ISA derivative time T_d = T_D/K_P and N = 10."""
    pid = takahashi_design.controller.pid
    assert pid.derivative_filter_time == pytest.approx(pid.kd / pid.kp / 10, rel=1e-12)


def test_takahashi_without_sampling_is_ziegler_nichols(appendix1_servo, point):
    """ch8-9 §2.4 [R]: the rules are closed-loop Z–N PID plus a sampling correction K_P = 0.6·K_C·(1 − Ts/T_C)."""
    sampled = takahashi(appendix1_servo, point, sample_time=1e-7).controller.pid
    continuous = ziegler_nichols(appendix1_servo, point, kind="PID").controller.pid
    expected = (continuous.kp, continuous.ki, continuous.kd)
    assert (sampled.kp, sampled.ki, sampled.kd) == pytest.approx(expected, rel=1e-5)


# -- ziegler_nichols ---------------------------------------------------------------------------------------

def test_ziegler_nichols_p_is_the_six_db_rule(appendix1_servo, point):
    """Kp = 0.5·K_C is Am = 20·log10(2) = 6.02 dB (eq. 4-25 with Kv = δh·ωh)."""
    design = ziegler_nichols(appendix1_servo, point, kind="P")
    analysis = analyse_loop(appendix1_servo, design.controller, point)
    assert analysis.gain_margin.value_db == pytest.approx(20 * math.log10(2), abs=1e-6)


@pytest.mark.parametrize("kind, ratios", [("P", (0.5, 0.0, 0.0)), ("PI", (0.45, 0.45 * 1.2, 0.0)),
                                          ("PID", (0.6, 1.2, 0.075))])
def test_ziegler_nichols_parallel_gains(appendix1_servo, point, kind, ratios):
    """kp = a·K_C, ki = kp/T_i, kd = kp·T_d as multiples of K_C, K_C/T_C and K_C·T_C."""
    critical = critical_gain(appendix1_servo, point)
    pid = ziegler_nichols(appendix1_servo, point, kind=kind).controller.pid
    expected = (ratios[0] * critical.gain, ratios[1] * critical.gain / critical.period,
                ratios[2] * critical.gain * critical.period)
    assert (pid.kp, pid.ki, pid.kd) == pytest.approx(expected, rel=1e-12, abs=1e-15)


# -- validation ----------------------------------------------------------------------------------------------

@pytest.mark.parametrize("design, options", [
    (rydberg_proportional, {"amplitude_margin_db": -1.0}),
    (rydberg_velocity_acceleration, {"kvfv": 0.5}),
    (rydberg_velocity_acceleration, {"kvfv": 4.0, "kfac": -0.001}),
    (rydberg_velocity_acceleration, {"kvfv": 4.0, "kfac": 0.002, "target_damping": 0.5}),
    (rydberg_velocity_acceleration, {"kvfv": 4.0, "target_damping": 0.05}),  # below δh/√Kvfv = 0.064
    (rydberg_velocity_acceleration, {"kvfv": 4.0, "amplitude_margin_db": -3.0}),
    (rydberg_pressure_feedback, {"target_damping": 0.1}),                  # below δh = 0.127
    (rydberg_pressure_feedback, {"target_damping": 0.5, "high_pass_time": 0.0}),
    (takahashi, {"sample_time": 0.0}),
    (takahashi, {"sample_time": 0.1}),                                     # beyond T_C = 0.0666 s
    (takahashi, {"sample_time": 1e-3, "derivative_filter_factor": 0.0}),
    (ziegler_nichols, {"kind": "PD"}),
])
def test_invalid_inputs_raise_parameter_error(appendix1_servo, point, design, options):
    with pytest.raises(ParameterError):
        design(appendix1_servo, point, **options)


def test_unknown_quantity_names_the_known_ones(appendix1_servo, point):
    with pytest.raises(KeyError, match="K_sa"):
        rydberg_proportional(appendix1_servo, point)["K_C"]
