"""Rydberg §7.8: the boom through a lever (LeverLoad/LeverServo) and the pLmax cylinder design.

Reference numbers: rydberg_ch6-7.md §2.3.10, §3.2 N8/N9, §3.4 (fixture), §6.1 (Mt/ML misprint).
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest

from workbench.errors import ParameterError
from workbench.plants.base import OperatingPoint
from workbench.plants.checks import assert_exact_jacobian_matches_finite_differences
from workbench.plants.lever_load import LeverLoad, LeverServo

EXAMPLE = Path(__file__).parents[2] / "designs" / "examples" / "rydberg_7_8.py"


@pytest.fixture(scope="module")
def design(example):
    """The 100-bar design of §2.3.10 b (digest §3.4 fixture) and its full-stroke design position."""
    return example.designed_for(100e5)


def test_lever_geometry_closed_forms():
    lever = LeverLoad(mass=1000.0, arm_length=2.0, base_distance=1.5, rod_distance=0.8, retracted_length=1.0)
    x, h = 0.3, 1e-6
    phi = lambda p: float(lever.joint_angle(p))  # noqa: E731
    length = lever.retracted_length + x
    # law of cosines, and e = dℓ/dφ = a·b·sin φ/ℓ (rtol 1e-12 / 1e-8 for the central difference)
    assert length**2 == pytest.approx(1.5**2 + 0.8**2 - 2 * 1.5 * 0.8 * math.cos(phi(x)), rel=1e-12)
    assert float(lever.lever_arm(x)) == pytest.approx(1.5 * 0.8 * math.sin(phi(x)) / length, rel=1e-12)
    assert float(lever.lever_arm(x)) == pytest.approx(2 * h / (phi(x + h) - phi(x - h)), rel=1e-8)
    assert float(lever.equivalent_mass(x)) == pytest.approx(1000.0 * float(lever.gear_ratio(x)) ** 2, rel=1e-12)
    slope = (float(lever.equivalent_mass(x + h)) - float(lever.equivalent_mass(x - h))) / (2 * h)
    assert float(lever.equivalent_mass_slope(x)) == pytest.approx(slope, rel=1e-7)


def test_lever_validation(design):
    with pytest.raises(ParameterError):
        LeverLoad(mass=1000.0, arm_length=2.0, base_distance=1.5, rod_distance=0.8, retracted_length=0.5)  # ≤ a − b
    with pytest.raises(ParameterError):
        LeverLoad(mass=-1.0, arm_length=2.0, base_distance=1.5, rod_distance=0.8, retracted_length=1.0)
    servo, _ = design
    short = LeverLoad(**{**servo.lever.__dict__, "base_distance": servo.lever.rod_distance * 0.7})
    with pytest.raises(ParameterError):  # ℓ0 + stroke reaches a + b: the lever arm would vanish
        LeverServo(**{**{name: getattr(servo, name) for name in ("valve", "actuator", "load", "fluid",
                                                                   "supply_pressure", "transducer_gain")},
                      "lever": short})


@pytest.mark.parametrize("fraction, velocity, current, force", [(1.0, 0.0, 1e-3, 0.0), (0.4, 0.05, 3e-3, 2e4),
                                                                 (0.7, -0.08, -5e-3, -1e4)])
def test_exact_jacobian_matches_finite_differences(design, fraction, velocity, current, force):
    """rtol 1e-6 on scaled states; the moving points exercise the ½·M′(xp)·ẋp² term.

    The current is kept off 0, where the critical-centre switch (smooth.step, width 1e-5) is
    curved on the finite-difference step.
    """
    servo, full = design
    state = np.array([fraction * full, velocity, 0.55 * servo.supply_pressure])
    assert_exact_jacobian_matches_finite_differences(servo, OperatingPoint(state, np.array([current, force])))


def test_equation_of_motion_is_the_joint_torque_balance(design):
    """Jt·φ̈ = e·F (m_rod → 0): φ̈ = φ″·v² + φ′·a with φ′ = 1/e; rtol 1e-5 (m_rod/Mt = 2.5e-7, FD of φ′)."""
    servo, full = design
    x, v, h = 0.4 * full, 0.05, 1e-6
    state, inputs = np.array([x, v, 0.6 * servo.supply_pressure]), np.array([0.0, 1e4])
    acceleration = servo.outputs(state, inputs)[servo.output_names.index("acceleration")]
    lever, (area_a, area_b) = servo.lever, servo.actuator.displacements
    force = area_a * state[2] - area_b * servo.supply_pressure - inputs[1]
    curvature = (1 / float(lever.lever_arm(x + h)) - 1 / float(lever.lever_arm(x - h))) / (2 * h)
    angular = curvature * v**2 + acceleration / float(lever.lever_arm(x))
    assert lever.inertia * angular == pytest.approx(float(lever.lever_arm(x)) * force, rel=1e-5)


def test_outputs_include_the_boom(design, example):
    servo, full = design
    outputs = dict(zip(servo.output_names, servo.outputs([full, 0.0, 0.5 * servo.supply_pressure], [0.0, 0.0])))
    # perpendicular at full stroke: cos φ = b/a = 1/2 (rtol 1e-12)
    assert outputs["joint_angle"] == pytest.approx(math.pi / 3, rel=1e-12)
    assert outputs["load_position"] == pytest.approx(example.ARM * math.pi / 3, rel=1e-12)


def test_textbook_closed_forms_at_the_design_point(design, example):
    """§2.3.10 b on the model: ωh, δh, δh·ωh, Kce = 1e-11 (rtol 1e-6; m_rod/Mt = 2.5e-7)."""
    servo, full = design
    values, book = example.measured(servo, full), example.closed_forms(100e5)
    assert values["K_ce"] == pytest.approx(example.KCE, rel=1e-9)
    assert values["gear"] == pytest.approx(example.GEAR, rel=1e-12)
    for key in ("omega_h", "delta_h", "product"):
        assert values[key] == pytest.approx(book[key], rel=1e-6)


def test_minimum_resonance_over_the_stroke(design):
    """The lowest √(K_h/Mt(xp)) lies at full stroke (largest VL, U stationary there); rtol 1e-6."""
    servo, _ = design
    grid = np.linspace(0.01, servo.actuator.stroke * (1 - 1e-6), 400)
    lowest = min(math.sqrt(servo.hydraulic_spring(x) / servo.equivalent_mass(x)) for x in grid)
    assert servo.minimum_resonance().omega_h == pytest.approx(lowest, rel=1e-6)


@pytest.mark.parametrize("gear", [1.0, 3.0])
def test_gear_scaling_laws(gear, example):
    """§2.3.10 a: ωh·U, δh/U and δh·ωh unchanged by the gear (fixed cylinder and VL); rtol 1e-6."""
    area, stroke = 1.962e-3, 0.25
    base, other = (example.measured(example.boom(area, stroke, u), stroke) for u in (2.0, gear))
    assert other["omega_h"] * gear == pytest.approx(base["omega_h"] * 2.0, rel=1e-6)
    assert other["delta_h"] / gear == pytest.approx(base["delta_h"] / 2.0, rel=1e-6)
    assert other["product"] == pytest.approx(base["product"], rel=1e-6)


def test_pressure_scaling_laws(example):
    """§2.3.10 b, N8/N9: ωh ∝ pLmax^−½, δh ∝ pLmax^3/2, δh·ωh ∝ pLmax (log-log slopes, abs 1e-6)."""
    values = [example.measured(*example.designed_for(p)) for p in example.PRESSURES]
    logs = np.log(np.array(example.PRESSURES))
    for key, power in (("omega_h", -0.5), ("delta_h", 1.5), ("product", 1.0)):
        slope = np.polyfit(logs, np.log([v[key] for v in values]), 1)[0]
        assert slope == pytest.approx(power, abs=1e-6)


def test_fixture_numbers(rows):
    """Digest §3.4 (two to four significant figures, tolerance 5e-3) and N9 ratios (1e-3)."""
    assert rows["§3.4 fixture 100 bar: ωh"]["computed"] == pytest.approx(31.32, rel=5e-3)
    assert rows["§3.4 fixture 300 bar: δh"]["computed"] == pytest.approx(0.846, rel=5e-3)
    assert rows["N8/N9 300/100 bar: δh ratio (∝ pLmax^3/2)"]["computed"] == pytest.approx(5.196, rel=1e-3)


def test_every_row_is_ok_except_the_printed_mt(rows, example):
    failing = [name for name, row in rows.items() if not row["ok"]]
    assert failing and all("printed Mt" in name for name in failing)
    for name in failing:  # the misprint is off by exactly U² = 4
        assert rows[name]["computed"] / rows[name]["published"] == pytest.approx(example.GEAR**2, rel=1e-6)


def test_fig_7_25_claims(rows):
    for name in ("Fig 7-25: fewer oscillations as pLmax rises 100 → 200 → 300 bar (linear)",
                 "Fig 7-25: fewer oscillations as pLmax rises 100 → 200 → 300 bar (nonlinear simulation)"):
        assert rows[name]["ok"], rows[name]["note"]
