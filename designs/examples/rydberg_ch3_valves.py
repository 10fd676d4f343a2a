"""Rydberg ch. 1 and 3: valve efficiency and the valve examples (rydberg_ch1-3.md §3.1, §3.2).

Every computed number comes from the valve models of :mod:`workbench.plants`; run
``workbench reproduce rydberg_ch3_valves`` or ``python designs/examples/rydberg_ch3_valves.py``.
"""

from __future__ import annotations

from scipy.optimize import minimize_scalar

from workbench.plants import FourWayValve, ThreeWayValve
from workbench.plants.efficiency import fixed_pump_efficiency, variable_pump_efficiency
from workbench.reproduction import Comparison

SUPPLY = 210e5           # ps = 210 bar (§1.5.1)
RATED_DROP = 70e5        # catalogue valve drop (§1.5.1)
#: the digest's synthetic geometry (§3.4): Cq = 0.67, ρ = 870 kg/m³, w = 15.708 mm, xv,max = 0.5 mm
GEOMETRY = dict(discharge_coefficient=0.67, area_gradient=0.0157080, spool_stroke=0.5e-3, density=870.0,
                rated_current=0.01)


def comparisons() -> list[Comparison]:
    best = minimize_scalar(lambda r: -fixed_pump_efficiency(r), bounds=(0.0, 1.0), method="bounded",
                           options={"xatol": 1e-10})
    load_ratio = (SUPPLY - RATED_DROP) / SUPPLY
    critical = FourWayValve.from_geometry(**GEOMETRY)
    open_centre = FourWayValve.from_geometry(**GEOMETRY, underlap=10e-6)
    three_way = ThreeWayValve.from_geometry(**GEOMETRY)
    opening = 0.5 * GEOMETRY["rated_current"]
    four = critical.coefficients(opening, 0.0, SUPPLY)
    three = three_way.coefficients(opening, SUPPLY / 2, SUPPLY)
    return [
        Comparison("E1: load-pressure ratio of maximum fixed-pump efficiency", 2 / 3, float(best.x),
                   note="eq. (1-5): pL = 2/3·ps"),
        Comparison("E1: maximum fixed-pump efficiency", 0.385, -float(best.fun), tolerance=0.002,
                   note="the book prints 38,5 %; 2/(3√3) = 0.3849"),
        Comparison("E2: valve loss at nominal flow (fraction of input power)", 0.33,
                   1 - variable_pump_efficiency(load_ratio), tolerance=0.015,
                   note="70/210 = 1/3, printed as 33 % (two-digit rounding: 1.5 %)"),
        Comparison("E3: variable-pump efficiency at nominal load flow", 0.67, variable_pump_efficiency(load_ratio),
                   note="140/210 = 0.667, printed as 0,67"),
        Comparison("N15: open-centre / critical-centre null flow gain", 2.0,
                   open_centre.null_coefficients(SUPPLY).K_q / critical.null_coefficients(SUPPLY).K_q),
        Comparison("N17: three-way / four-way flow gain at equal opening", 1.0, three.K_q / four.K_q,
                   tolerance=0.01, note="\"the same flow gain\" (three-way at pc = ps/2, four-way at pL = 0)"),
        Comparison("N17: three-way / four-way pressure sensitivity at equal opening", 0.5, three.K_p / four.K_p,
                   note="\"half the pressure sensitivity\", hence twice the static error"),
    ]


if __name__ == "__main__":
    for comparison in comparisons():
        row = comparison.row()
        print(f"{row['quantity']:64s} {row['published']:9.4g} {row['computed']:9.4g} {'ok' if row['ok'] else 'NO'}")
