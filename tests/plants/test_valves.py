"""Servo valves against Rydberg ch. 1 and 3 (reference digest /work/shared/reference/rydberg_ch1-3.md).

Every reference number carries its tolerance and the digest section it comes from.
"""

import math

import casadi as ca
import control
import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from scipy.optimize import minimize_scalar

from workbench.plants import FirstOrderValve, FourWayValve, SecondOrderValve, ThreeWayValve
from workbench.plants.efficiency import (
    OPTIMAL_LOAD_PRESSURE_RATIO,
    fixed_pump_efficiency,
    variable_pump_efficiency,
)

# Synthetic consistency fixture, rydberg_ch1-3.md §3.4
CQ = 0.67            # discharge coefficient
RHO = 870.0          # kg/m^3
W = 0.0157080        # area gradient, m (fsc = 0.5, ds = 10 mm)
PS = 210e5           # Pa
XV_MAX = 0.5e-3      # m, spool stroke at rated current
UNDERLAP = 10e-6     # m, open-centre valves
I_N = 0.01           # A, rated current (free choice: the per-metre values do not depend on it)
P_LOAD = 70e5        # Pa, the fixture's operating point pL (xv = 0.25 mm)


def geometry_valve(cls, underlap=0.0, discharge_coefficient=CQ, area_gradient=W, density=RHO):
    return cls.from_geometry(discharge_coefficient=discharge_coefficient, area_gradient=area_gradient,
                             spool_stroke=XV_MAX, density=density, rated_current=I_N, underlap=underlap)


CRITICAL_4 = geometry_valve(FourWayValve)
OPEN_4 = geometry_valve(FourWayValve, UNDERLAP)
CRITICAL_3 = geometry_valve(ThreeWayValve)
OPEN_3 = geometry_valve(ThreeWayValve, UNDERLAP)

# The smoothing (0.1 bar pressure width) perturbs Kc by up to w²/Δp² ≈ 2.3e-5 at pL = 0.8·ps
# (edge drop 0.1·ps); 1e-4 still fails any wrong factor or exponent.
IDENTITY_RTOL = 1e-4


def approx(expected, rel):
    """Relative comparison only (pytest's default abs=1e-12 would swallow every Kc)."""
    return pytest.approx(expected, rel=rel, abs=0.0)


# -- §3.4 synthetic fixture, row by row -------------------------------------------------------------

FIXTURE_ROWS = [
    # rydberg_ch1-3.md §3.4: qLmax (no load, xvmax) = 8.1755e-4 m³/s
    pytest.param(lambda: CRITICAL_4.reference_flow(1.0, 0.0, PS), 8.1755e-4, 1e-4, id="qLmax"),
    # rydberg_ch1-3.md §3.4: qN at 70 bar (xvmax) = 4.7201e-4 m³/s
    pytest.param(lambda: CRITICAL_4.rated_flow, 4.7201e-4, 1e-4, id="qN"),
    # rydberg_ch1-3.md §3.4: critical centre at xv = 0.25 mm, pL = 70e5: qL = 3.3376e-4 m³/s
    pytest.param(lambda: CRITICAL_4.reference_flow(0.5, P_LOAD, PS), 3.3376e-4, 1e-4, id="qL"),
    # rydberg_ch1-3.md §3.4: same point, Kq = 1.33505 m²/s
    pytest.param(lambda: CRITICAL_4.coefficients(0.5 * I_N, P_LOAD, PS).K_q, 1.33505, 1e-5, id="Kq"),
    # rydberg_ch1-3.md §3.4: same point, Kc = 1.19201e-11 m⁵/(N·s)
    pytest.param(lambda: CRITICAL_4.coefficients(0.5 * I_N, P_LOAD, PS).K_c, 1.19201e-11, 1e-5, id="Kc"),
    # rydberg_ch1-3.md §3.4: same point, Kp = 1.12e11 Pa/m (= 2(ps − pL)/xv exactly)
    pytest.param(lambda: CRITICAL_4.coefficients(0.5 * I_N, P_LOAD, PS).K_p, 1.12e11, 1e-5, id="Kp"),
    # rydberg_ch1-3.md §3.4: Kq0, critical centre = 1.63510 m²/s
    pytest.param(lambda: CRITICAL_4.null_coefficients(PS).K_q, 1.63510, 1e-5, id="critical-Kq0"),
    # rydberg_ch1-3.md §3.4: open centre, U = 10 µm: Kq0 = 3.27020 m²/s
    pytest.param(lambda: OPEN_4.null_coefficients(PS).K_q, 3.27020, 1e-5, id="open-Kq0"),
    # rydberg_ch1-3.md §3.4: open centre, U = 10 µm: Kc0 = 7.7862e-13 m⁵/(N·s)
    pytest.param(lambda: OPEN_4.null_coefficients(PS).K_c, 7.7862e-13, 1e-4, id="open-Kc0"),
    # rydberg_ch1-3.md §3.4: open centre, U = 10 µm: Kp0 = 4.2e12 Pa/m (= 2·ps/U exactly)
    pytest.param(lambda: OPEN_4.null_coefficients(PS).K_p, 4.2e12, 1e-9, id="open-Kp0"),
    # rydberg_ch1-3.md §3.4: open centre, U = 10 µm: qc = 3.2702e-5 m³/s
    pytest.param(lambda: OPEN_4.centre_flow(PS), 3.2702e-5, 1e-4, id="open-qc"),
    # rydberg_ch1-3.md §3.4: qc equal to 2·ps·Kc0 (both closed forms)
    pytest.param(lambda: OPEN_4.centre_flow(PS) / (2 * PS * OPEN_4.null_coefficients(PS).K_c), 1.0, 1e-12,
                 id="open-qc-is-2psKc0"),
    # rydberg_ch1-3.md §3.4: three-way open centre, U = 10 µm: Kq0 = 3.27020 m²/s
    pytest.param(lambda: OPEN_3.null_coefficients(PS).K_q, 3.27020, 1e-5, id="three-way-open-Kq0"),
    # rydberg_ch1-3.md §3.4: three-way open centre, U = 10 µm: Kc0 = 1.55724e-12 m⁵/(N·s)
    pytest.param(lambda: OPEN_3.null_coefficients(PS).K_c, 1.55724e-12, 1e-5, id="three-way-open-Kc0"),
    # rydberg_ch1-3.md §3.4: three-way open centre, U = 10 µm: Kp0 = 2.1e12 Pa/m (= ps/U exactly)
    pytest.param(lambda: OPEN_3.null_coefficients(PS).K_p, 2.1e12, 1e-9, id="three-way-open-Kp0"),
    # rydberg_ch1-3.md §3.4: three-way critical at xv = 0.25 mm, pc = ps/2: Kp = 8.4e10 Pa/m = ps/xv
    pytest.param(lambda: CRITICAL_3.coefficients(0.5 * I_N, PS / 2, PS).K_p, 8.4e10, 1e-5, id="three-way-Kp"),
    # rydberg_ch1-3.md §3.4: ... half of the four-way 1.68e11 Pa/m at pL = 0
    pytest.param(lambda: CRITICAL_4.coefficients(0.5 * I_N, 0.0, PS).K_p, 1.68e11, 1e-5, id="four-way-Kp-pL0"),
]


@pytest.mark.parametrize("quantity, expected, rel", FIXTURE_ROWS)
def test_synthetic_fixture(quantity, expected, rel):
    assert quantity() == approx(expected, rel)


@pytest.mark.parametrize("valve, null_pressure", [
    pytest.param(CRITICAL_4, 0.0, id="four-way-critical"),
    pytest.param(OPEN_4, 0.0, id="four-way-open"),
    pytest.param(CRITICAL_3, PS / 2, id="three-way-critical"),
    pytest.param(OPEN_3, PS / 2, id="three-way-open"),
])
def test_exact_derivative_at_null_matches_closed_form(valve, null_pressure):
    # rydberg_ch1-3.md §2.10 null table; the smoothing widths give errors ~1e-7, so rtol 1e-5
    exact = valve.coefficients(0.0, null_pressure, PS)
    closed = valve.null_coefficients(PS)
    assert exact.K_qi == approx(closed.K_qi, 1e-5)
    assert exact.K_ci == approx(closed.K_ci, 1e-5)
    assert exact.K_pi == approx(closed.K_pi, 1e-5)


# -- [D] identities of §2.6 --------------------------------------------------------------------------

openings = st.floats(min_value=0.1, max_value=1.0)              # xv/xvmax, 10-100 % of stroke
load_ratios = st.floats(min_value=-0.8, max_value=0.8)          # pL/ps


@settings(max_examples=30, deadline=None)
@given(opening=openings, load_ratio=load_ratios)
def test_flow_pressure_coefficient_identity(opening, load_ratio):
    # rydberg_ch1-3.md §2.6 [D]: Kc = qL/(2(ps − pL))
    p_load = load_ratio * PS
    q_load = CRITICAL_4.reference_flow(opening, p_load, PS)
    k_c = CRITICAL_4.coefficients(opening * I_N, p_load, PS).K_c
    assert k_c == approx(q_load / (2 * (PS - p_load)), IDENTITY_RTOL)


@settings(max_examples=30, deadline=None)
@given(opening=openings, load_ratio=load_ratios)
def test_flow_gain_identity(opening, load_ratio):
    # rydberg_ch1-3.md §2.6 [D]: Kq = qL/xv
    p_load = load_ratio * PS
    q_load = CRITICAL_4.reference_flow(opening, p_load, PS)
    k_q = CRITICAL_4.coefficients(opening * I_N, p_load, PS).K_q
    assert k_q == approx(q_load / (opening * XV_MAX), IDENTITY_RTOL)


@settings(max_examples=30, deadline=None)
@given(opening=openings, load_ratio=load_ratios,
       discharge_coefficient=st.floats(0.6, 0.75), area_gradient=st.floats(1e-3, 5e-2),
       density=st.floats(800.0, 1000.0))
def test_pressure_sensitivity_independent_of_geometry(opening, load_ratio, discharge_coefficient, area_gradient,
                                                       density):
    # rydberg_ch1-3.md §2.6 [D]: Kp = Kq/Kc = 2(ps − pL)/xv, independent of Cq, w and rho
    valve = geometry_valve(FourWayValve, discharge_coefficient=discharge_coefficient,
                           area_gradient=area_gradient, density=density)
    p_load = load_ratio * PS
    k_p = valve.coefficients(opening * I_N, p_load, PS).K_p
    assert k_p == approx(CRITICAL_4.coefficients(opening * I_N, p_load, PS).K_p, 1e-9)
    assert k_p == approx(2 * (PS - p_load) / (opening * XV_MAX), IDENTITY_RTOL)


@settings(max_examples=30, deadline=None)
@given(supply=st.floats(20e5, 350e5))
def test_null_flow_gain_scales_with_root_supply(supply):
    # rydberg_ch1-3.md §2.6 [D]: Kq0 ∝ √ps (exact derivatives at null; the smoothing error grows to
    # w²/(4·(ps/2)²) = 2.5e-5 at ps = 20 bar, see test_flow_law_meets_documented_accuracy)
    ratio = CRITICAL_4.coefficients(0.0, 0.0, supply).K_q / CRITICAL_4.coefficients(0.0, 0.0, PS).K_q
    assert ratio == approx(math.sqrt(supply / PS), IDENTITY_RTOL)


@pytest.mark.parametrize("edge_drop, bound", [(10e5, 2.5e-5), (50e5, 1e-6)])
def test_flow_law_meets_documented_accuracy(edge_drop, bound):
    # valves.py module docstring: relative flow error width²/(4Δp²) = 2.5e-5 at 10 bar, 1e-6 at 50 bar per edge
    # Four-way critical centre (two edges in series) against eq. (3-1) (rydberg_ch1-3.md §2.4)
    textbook = CQ * W * XV_MAX * math.sqrt(2 * edge_drop / RHO)
    assert CRITICAL_4.reference_flow(1.0, PS - 2 * edge_drop, PS) == approx(textbook, rel=1.01 * bound)


# -- catalogue rating, §2.7 and Appendix 1 ----------------------------------------------------------

APPENDIX1_VALVE = FourWayValve(rated_flow=0.0015, rated_current=0.05)
APPENDIX1_PS = 21e6


def test_rated_valve_null_flow_gain():
    # rydberg_ch1-3.md §2.7 and §3.3 X3: Kqi0 = (qN/iN)·√(ps/70 bar) = 0.03·√3 = 0.05196 m³/(s·A)
    k_qi0 = APPENDIX1_VALVE.null_coefficients(APPENDIX1_PS).K_qi
    assert k_qi0 == approx(0.03 * math.sqrt(3.0), 1e-9)
    assert k_qi0 == approx(0.052, 1e-3)    # the book's rounded 0.052, within 0.1 %


def test_rated_valve_delivers_rated_flow_at_70_bar_drop():
    # rydberg_ch1-3.md §2.7: qL = qN at iv = iN and ps − pL = 70 bar (smoothing error ~2e-6)
    q_load = APPENDIX1_VALVE.reference_flow(1.0, APPENDIX1_PS - 70e5, APPENDIX1_PS)
    assert q_load == approx(0.0015, 1e-5)


# -- centre-type ratios, §3.6 N15 and §3.7 N17 -------------------------------------------------------

def test_open_centre_doubles_null_flow_gain():
    # rydberg_ch1-3.md §3.2 N15: open-centre null flow gain = 2 × critical-centre (exact derivatives)
    ratio = OPEN_4.coefficients(0.0, 0.0, PS).K_q / CRITICAL_4.coefficients(0.0, 0.0, PS).K_q
    assert ratio == approx(2.0, 1e-5)


def test_three_way_critical_has_four_way_null_flow_gain():
    # rydberg_ch1-3.md §3.2 N17 and §2.9: same flow gain as a four-way critical-centre valve
    three_way = CRITICAL_3.coefficients(0.0, PS / 2, PS).K_q
    assert three_way == approx(CRITICAL_4.coefficients(0.0, 0.0, PS).K_q, 1e-5)


@pytest.mark.parametrize("opening", [0.1, 0.5, 1.0])
def test_three_way_critical_has_half_the_pressure_sensitivity(opening):
    # rydberg_ch1-3.md §3.2 N17 and §2.9 [D]: three-way Kp = ps/xv (pc = ps/2), four-way 2ps/xv (pL = 0)
    three_way = CRITICAL_3.coefficients(opening * I_N, PS / 2, PS).K_p
    four_way = CRITICAL_4.coefficients(opening * I_N, 0.0, PS).K_p
    assert three_way / four_way == approx(0.5, 1e-5)


# -- laminar centre leakage, §2.7 and Appendix 1 (X4) ------------------------------------------------

LEAKY_VALVE = FourWayValve(rated_flow=0.0015, rated_current=0.05, centre_leakage=1.2e-11)


def test_centre_leakage_sets_null_flow_pressure_coefficient():
    # rydberg_ch1-3.md §3.3 X4: Kc0 = 1.2e-11 m⁵/(N·s); the laminar term is linear, so exact
    assert LEAKY_VALVE.null_coefficients(APPENDIX1_PS).K_ci == approx(1.2e-11, 1e-12)
    assert LEAKY_VALVE.coefficients(0.0, 0.0, APPENDIX1_PS).K_ci == approx(1.2e-11, 1e-9)


def test_laminar_centre_flow():
    # rydberg_ch1-3.md §3.3 X4: qc = Kc0·ps = 1.2e-11 · 21e6 = 2.52e-4 m³/s; book "0.00025" (2 digits)
    q_c = LEAKY_VALVE.centre_flow(APPENDIX1_PS)
    assert q_c == approx(2.52e-4, 1e-12)
    assert q_c == approx(0.00025, 1e-2)


@pytest.mark.parametrize("cls", [FourWayValve, ThreeWayValve])
@pytest.mark.parametrize("underlap_ratio", [0.0, 0.02])
def test_centre_flow_is_supply_edge_flow_of_the_model(cls, underlap_ratio):
    # centre_flow is documented as "supply flow at null with blocked ports"; the metering law gives it
    # directly: port pressure ps/2, flow through the supply edge(s) only (tank drop 0). Two supply
    # edges feed a four-way valve, one a three-way valve (rydberg_ch1-3.md §2.10, last column).
    valve = cls(rated_flow=0.0015, rated_current=0.05, centre_leakage=1.2e-11, underlap_ratio=underlap_ratio)
    edges = 2 if cls is FourWayValve else 1
    supply_flow = edges * valve.metering_flow(0.0, APPENDIX1_PS / 2, 0.0)
    assert valve.centre_flow(APPENDIX1_PS) == approx(supply_flow, 1e-6)


# -- efficiency, §3.1 E1-E3 --------------------------------------------------------------------------

def test_e1_fixed_pump_optimum_load_pressure():
    # rydberg_ch1-3.md §3.1 E1: maximum at pL/ps = 0.66667, tol 1e-4
    best = minimize_scalar(lambda r: -fixed_pump_efficiency(r), bounds=(0.0, 1.0), method="bounded",
                           options={"xatol": 1e-9})
    assert best.x == pytest.approx(0.66667, abs=1e-4)
    assert OPTIMAL_LOAD_PRESSURE_RATIO == pytest.approx(best.x, abs=1e-4)


def test_e1_fixed_pump_maximum_efficiency():
    # rydberg_ch1-3.md §3.1 E1: "max valve efficiency is 38,5 %", tol 5e-4
    best = minimize_scalar(lambda r: -fixed_pump_efficiency(r), bounds=(0.0, 1.0), method="bounded",
                           options={"xatol": 1e-9})
    assert -best.fun == pytest.approx(0.385, abs=5e-4)


def test_e2_e3_variable_pump_at_nominal_point():
    # rydberg_ch1-3.md §3.1 E2/E3: ps = 210 bar, 70 bar valve drop: ηsv = 140/210 = 0.67, losses 0.33, tol 5e-3
    eta = variable_pump_efficiency(140e5 / 210e5)
    assert eta == pytest.approx(0.67, abs=5e-3)
    assert 1.0 - eta == pytest.approx(0.33, abs=5e-3)


@pytest.mark.parametrize("leakage, expected", [(0.02, 0.654), (0.05, 0.635)])
def test_variable_pump_with_leakage(leakage, expected):
    # rydberg_ch1-3.md §2.3 [D]: 0.667/1.02 = 0.654, 0.667/1.05 = 0.635 (3 digits, tol 5e-4)
    assert variable_pump_efficiency(140e5 / 210e5, leakage) == pytest.approx(expected, abs=5e-4)


# -- typical null pressure gain, §3.1 E4 -------------------------------------------------------------

def test_e4_typical_null_pressure_gain():
    # rydberg_ch1-3.md §3.1 E4: Kpi0 = 0.8·ps/(0.01·ivmax) = 5.6e10 Pa/A for ps = 350 bar, ivmax = 50 mA;
    # realised through Kpi0 = Kqi0/Kci0 (eq. 3-6) with Kqi0 = (qN/iN)·√(ps/70 bar) (§2.7)
    supply, rated_current, rated_flow = 350e5, 0.05, 0.0015
    k_pi0 = 0.8 * supply / (0.01 * rated_current)
    assert k_pi0 == approx(5.6e10, 1e-9)
    k_qi0 = rated_flow / rated_current * math.sqrt(supply / 70e5)
    valve = FourWayValve(rated_flow=rated_flow, rated_current=rated_current, centre_leakage=k_qi0 / k_pi0)
    assert valve.null_coefficients(supply).K_pi == approx(5.6e10, 1e-9)


# -- current saturation ------------------------------------------------------------------------------

def test_spool_command_saturates_at_rated_current():
    # default current_limit = rated current; smooth corner of width 1e-5
    assert CRITICAL_4.spool_command(2 * I_N) == pytest.approx(1.0, abs=1e-4)
    assert CRITICAL_4.spool_command(-2 * I_N) == pytest.approx(-1.0, abs=1e-4)


def test_spool_command_linear_inside_limit():
    assert CRITICAL_4.spool_command(0.5 * I_N) == pytest.approx(0.5, abs=1e-8)


def test_infinite_current_limit_disables_saturation():
    valve = FourWayValve(rated_flow=0.0015, rated_current=0.05, current_limit=math.inf)
    assert valve.spool_command(2 * 0.05) == pytest.approx(2.0, rel=1e-12)


# -- valve dynamics, §2.11 ---------------------------------------------------------------------------

def test_first_order_valve_at_rest_when_spool_equals_command():
    assert FirstOrderValve(bandwidth=200.0).derivatives([0.3], 0.3) == [0.0]


def test_second_order_valve_at_rest_when_spool_equals_command():
    assert SecondOrderValve(natural_frequency=600.0).derivatives([0.3, 0.0], 0.3) == [0.0, 0.0]


def linear_spool_model(dynamics):
    """command → spool position, linearised exactly (casadi) from ``dynamics.derivatives``."""
    x = ca.SX.sym("x", len(dynamics.state_names))
    u = ca.SX.sym("u")
    f = ca.vertcat(*dynamics.derivatives([x[k] for k in range(x.shape[0])], u))
    a, b = (np.asarray(ca.Function("ab", [x, u], [m])(0.0, 0.0)) for m in (ca.jacobian(f, x), ca.jacobian(f, u)))
    c = np.zeros((1, x.shape[0]))
    c[0, 0] = 1.0
    return control.ss(a, b, c, 0.0)


@pytest.mark.parametrize("damping", [0.3, 0.7, 1.2])
def test_second_order_valve_phase_is_minus_90_at_natural_frequency(damping):
    # rydberg_ch1-3.md §2.11 [D]: phase exactly −90° at ω = ωsv (the book's bandwidth definition, N19)
    omega_v = 2 * math.pi * 100.0
    model = linear_spool_model(SecondOrderValve(natural_frequency=omega_v, damping=damping))
    assert np.angle(model(1j * omega_v), deg=True) == pytest.approx(-90.0, abs=1e-9)
    assert model.dcgain() == pytest.approx(1.0, rel=1e-12)


def test_first_order_valve_phase_is_minus_45_at_bandwidth():
    # rydberg_ch1-3.md §2.11 [D]: first-order model −45° at ω = ωsv
    model = linear_spool_model(FirstOrderValve(bandwidth=200.0))
    assert np.angle(model(200j), deg=True) == pytest.approx(-45.0, abs=1e-9)
