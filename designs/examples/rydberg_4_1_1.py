"""Rydberg example 4.1.1: resonance over the stroke of an asymmetric cylinder with line volumes (Fig. 4-4).

Digest ``rydberg_ch4-5.md`` §1.2 and §3.1. The book gives A1 = 0.02 m², A2 = 0.75·A1,
xp,max = 1 m, VL1 = VL2 = k·A1·xp,max and βe = 1000 MPa, and plots ωh/ωh,min against xp for
k = 0.05 and k = 0.10; it prints no number, so the rows check the digest's values derived from the
book's formula (marked "derived, not printed") and the book's two claims. Mt is not given and
cancels from the ratio; 1000 kg is used. ωh is √(K_h/Mt) of the plant model (eq. 4-26a) and, in
the figure, also the exact hydraulic pole pair of its linearization.
"""

from __future__ import annotations

import functools
import math

import numpy as np

from workbench.plants import AsymmetricCylinder, Fluid, FourWayValve, MassLoad, ValveControlledServo
from workbench.reproduction import Comparison

AREA, RATIO, STROKE, BULK = 0.02, 0.75, 1.0, 1.0e9  # [T] §3.1
MASS = 1000.0  # kg, not given: it cancels from ωh/ωh,min
LINE_FACTORS = (0.05, 0.10)  # k of Fig. 4-4 [T]
POSITIONS = np.linspace(0.0, STROKE, 11)  # the digest's 0.1 m table


def servo(k: float) -> ValveControlledServo:
    """The example's cylinder with line volumes VL1 = VL2 = k·A1·xp,max (the valve does not enter K_h)."""
    return ValveControlledServo(
        valve=FourWayValve(rated_flow=0.01, rated_current=0.1, centre_leakage=1e-12),
        actuator=AsymmetricCylinder(piston_area=AREA, area_ratio=RATIO, stroke=STROKE,
                                    line_volume_a=k * AREA * STROKE, line_volume_b=k * AREA * STROKE),
        load=MassLoad(mass=MASS), fluid=Fluid(bulk_modulus=BULK), supply_pressure=21e6)


@functools.cache
def resonance_ratio(k: float, positions: tuple[float, ...]) -> np.ndarray:
    """ωh/ωh,min = √(K_h(xp)/K_h,min) at ``positions`` (m)."""
    plant = servo(k)
    minimum = plant.minimum_resonance()
    return np.array([math.sqrt(plant.hydraulic_spring(x) / minimum.K_h) for x in positions])


def analytic_minimum(k: float) -> float:
    """ξ_min = (k(1 − α^3/2) + α)/(α + α^3/2), from dK_h/dxp = 0 (digest §1.2 [R])."""
    return (k * (1 - RATIO**1.5) + RATIO) / (RATIO + RATIO**1.5) * STROKE


def comparisons() -> list[Comparison]:
    derived = "digest §3.1 [D], derived from the book's K_h formula, not printed"
    table = {0.05: (0.5484, 6.2365e7, 2.5767, 1.9782, (4.1406e8, 6.2834e7, 2.4405e8)),
             0.10: (0.5609, 5.6466e7, 1.9433, 1.5213, (2.1324e8, 5.7018e7, 1.3068e8))}
    rows = []
    for k, (where, spring, start, end, springs) in table.items():
        plant = servo(k)
        minimum = plant.minimum_resonance()
        ratios = resonance_ratio(k, (0.0, STROKE))
        rows += [
            Comparison(f"k = {k:g}: xp at ωh,min", where, minimum.position, "m", tolerance=1e-4, note=derived),
            Comparison(f"k = {k:g}: xp at ωh,min against the analytic ξ_min", analytic_minimum(k), minimum.position,
                       "m", tolerance=1e-7, note="digest §1.2 [R] closed form of dK_h/dxp = 0"),
            Comparison(f"k = {k:g}: K_h,min", spring, minimum.K_h, "N/m", tolerance=1e-4, note=derived),
            Comparison(f"k = {k:g}: ωh/ωh,min at xp = 0", start, ratios[0], tolerance=1e-4, note=derived),
            Comparison(f"k = {k:g}: ωh/ωh,min at xp = 1 m", end, ratios[1], tolerance=1e-4, note=derived),
        ]
        rows += [Comparison(f"k = {k:g}: K_h at xp = {x:g} m", value, plant.hydraulic_spring(x), "N/m",
                            tolerance=1e-4, note=derived) for x, value in zip((0.0, 0.5, 1.0), springs)]
    dense = tuple(np.linspace(0.0, STROKE, 201))
    high, low = resonance_ratio(0.05, dense), resonance_ratio(0.10, dense)
    crossing = np.asarray(dense)[high < low]
    rows += [
        Comparison.claim("Fig. 4-4: 'k = 0.05 the highest curve' everywhere on the stroke", bool(np.all(high >= low)),
                         note="the book's caption; false near the minimum, where the normalised curves cross "
                              f"({crossing.min():.2f} < xp < {crossing.max():.2f} m; the digest's own table has "
                              "1.0038 < 1.0049 at 0.5 m): true everywhere the ratio exceeds 1.03"),
        Comparison.claim("Fig. 4-4: 'k = 0.05 the highest curve' where either ratio exceeds 1.03",
                         bool(np.all((high > low)[np.maximum(high, low) > 1.03])), note="the caption's reading"),
        Comparison.claim("§4.1.1: 'much stiffer when the piston is close to end positions' (max at an end, ≥ 1.5)",
                         all(min(r[0], r[-1]) >= 1.5 and np.argmax(r) in (0, len(r) - 1) for r in (high, low)),
                         note="the book's text; both curves are highest at xp = 0, the small bore-side volume"),
    ]
    return rows


def figures() -> list:
    """Fig. 4-4: ωh/ωh,min over the stroke for both line-volume factors, from K_h and from the linearization."""
    from workbench.report.figures import Curve, Panel, panels_figure
    dense = tuple(np.linspace(0.0, STROKE, 201))
    coarse = np.linspace(0.02, 0.98, 25)
    curves = []
    for k, style in zip(LINE_FACTORS, ("-", "--")):
        curves.append(Curve(f"k = {k:g}: √(K_h/K_h,min)", dense, resonance_ratio(k, dense), style))
        plant = servo(k)
        minimum = plant.minimum_resonance()
        modal = [plant.characteristics(plant.operating_point(position=x)).omega_h / minimum.omega_h for x in coarse]
        curves.append(Curve(f"k = {k:g}: exact pole pair of the linearization", coarse, modal, "o"))
    return [("ωh over the stroke of the asymmetric cylinder, ωh/ωh,min (Fig. 4-4)",
             panels_figure([Panel("ωh/ωh,min", curves)], "piston displacement xp [m]"))]


if __name__ == "__main__":
    for comparison in comparisons():
        row = comparison.row()
        print(f"{row['quantity']:78s} {row['published']:10.4g} {row['computed']:10.4g} {'ok' if row['ok'] else 'NO'}")
