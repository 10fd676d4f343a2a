"""Viscosity of MIL-PRF-5606H (MIL-H-5606) hydraulic fluid versus temperature, from a table.

Source: the rotary vane actuator paper (Reddy), digest ``rotary_vane_paper.md`` §2, "MIL-PRF-5606H
properties table": kinematic viscosity at −54, −40, 40 and 100 °C for the specification limit and
two typical products. The paper tabulates no density and no bulk modulus; both are parameters here.

Interpolation: piecewise linear in the ASTM D341 (Walther) coordinates::

    W = log10(log10(ν + 0.7)),   X = log10(T + 273.15)        (ν in mm²/s, T in °C)

Why this and not the two laws the brief names:

* a single law (Merritt's ``µ = µ0·exp(−λ(T − T0))``, or one Walther line through 40/100 °C) does
  not fit this VI-improved fluid: both predict 50–210 mm²/s at −40 °C against 384–600 in the
  table (digest §3), so the table has to be interpolated;
* log-linear in ν (Merritt's exponential per interval) bows the wrong way: real oils are curved
  upwards in ``ln ν`` against ``T``, so it overestimates inside the wide −40…40 °C interval
  (89 against 52 mm²/s at 0 °C for the specification column);
* a monotone cubic (PCHIP) in ``ln ν`` passes through the points but cannot be extrapolated to
  the 135 °C upper service temperature: its end slope turns the curve back up (4.9 → 7.0 mm²/s
  from 100 to 135 °C for the specification column), i.e. it stops being monotone;
* straight lines on the ASTM D341 chart are the standard's own rule for interpolating and
  extrapolating between measured viscosities, the result passes through every table point, and it
  is monotone because the transform is. The price is a kink of dν/dT at the inner table points,
  harmless since temperature is a parameter here, never a differentiated state.

Above 100 °C the 40–100 °C line is extended (ASTM D341 extrapolation); below −54 °C nothing is
allowed. The 0.7 offset is D341's constant for ν ≥ 2 mm²/s; the extrapolation reaches 3.3 mm²/s.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from workbench.errors import ParameterError
from workbench.plants.fluid import Fluid
from workbench.plants.validation import require_in_range, require_positive

#: ASTM D341 offset, mm²/s, valid for ν ≥ 2 mm²/s
WALTHER_OFFSET = 0.7
#: 0 °C in K
ZERO_CELSIUS = 273.15


def _walther(viscosity):
    """ASTM D341 ordinate of a kinematic viscosity in m²/s."""
    return np.log10(np.log10(np.asarray(viscosity) * 1e6 + WALTHER_OFFSET))


def _abscissa(temperature):
    return np.log10(np.asarray(temperature) + ZERO_CELSIUS)


@dataclass(frozen=True)
class ViscosityTable:
    """Kinematic viscosity of a hydraulic fluid at a few temperatures, interpolated (ASTM D341 lines).

    Attributes
    ----------
    name : str
        What the column is (e.g. the specification limit or a product).
    temperatures : tuple of float
        Table temperatures in °C, strictly increasing (at least two).
    kinematic_viscosities : tuple of float
        ν at those temperatures in m²/s, strictly decreasing, each ≥ 2e-6 m²/s (the D341 range).
    service_range : tuple of float
        (lowest, highest) temperature in °C at which the table may be evaluated; the lowest must be
        the first table temperature, above the last one the last line is extended.

    Examples
    --------
    >>> round(MIL_PRF_5606H_LIMIT.kinematic_viscosity(40.0) * 1e6, 6)
    13.2
    >>> round(MIL_PRF_5606H_LIMIT.kinematic_viscosity(135.0) * 1e6, 2)
    3.3
    """

    name: str
    temperatures: tuple[float, ...]
    kinematic_viscosities: tuple[float, ...]
    service_range: tuple[float, float]

    def __post_init__(self) -> None:
        owner = type(self).__name__
        temperatures, viscosities = np.asarray(self.temperatures, float), np.asarray(self.kinematic_viscosities, float)
        if temperatures.ndim != 1 or temperatures.size < 2 or temperatures.shape != viscosities.shape:
            raise ParameterError("temperatures", self.temperatures,
                                 "at least two temperatures, one per kinematic viscosity", owner)
        if not np.all(np.isfinite(temperatures)) or np.any(np.diff(temperatures) <= 0):
            raise ParameterError("temperatures", self.temperatures, "finite and strictly increasing °C", owner)
        for value in self.kinematic_viscosities:
            require_in_range(owner, "kinematic_viscosities", value, 2e-6, math.inf, "m^2/s (ASTM D341 range)")
        if np.any(np.diff(viscosities) >= 0):
            raise ParameterError("kinematic_viscosities", self.kinematic_viscosities,
                                 "strictly decreasing with temperature", owner)
        low, high = self.service_range
        if low != temperatures[0] or not high >= temperatures[-1]:
            raise ParameterError("service_range", self.service_range,
                                 f"({temperatures[0]:g}, T_max) °C with T_max >= {temperatures[-1]:g}", owner)

    def kinematic_viscosity(self, temperature: float) -> float:
        """ν at ``temperature`` (°C, inside :attr:`service_range`), m²/s.

        Raises
        ------
        ParameterError
            Outside the service range.
        """
        low, high = self.service_range
        require_in_range(type(self).__name__, "temperature", temperature, low, high, "°C")
        x, w = _abscissa(self.temperatures), _walther(self.kinematic_viscosities)
        here = _abscissa(temperature)
        if here <= x[-1]:
            ordinate = np.interp(here, x, w)
        else:  # ASTM D341 extrapolation of the last line
            ordinate = w[-1] + (w[-1] - w[-2]) / (x[-1] - x[-2]) * (here - x[-1])
        return float((10 ** (10 ** ordinate) - WALTHER_OFFSET) * 1e-6)

    def dynamic_viscosity(self, temperature: float, density: float) -> float:
        """µ = ρ·ν at ``temperature`` (°C) for a density in kg/m³, Pa·s."""
        require_positive(type(self).__name__, "density", density, "kg/m^3")
        return density * self.kinematic_viscosity(temperature)


def _table(name: str, viscosities_mm2_s: tuple[float, ...]) -> ViscosityTable:
    """A MIL-PRF-5606H column of the paper's table (−54, −40, 40, 100 °C), service range −54…135 °C."""
    return ViscosityTable(name, (-54.0, -40.0, 40.0, 100.0), tuple(v * 1e-6 for v in viscosities_mm2_s),
                          (-54.0, 135.0))


#: specification limits (max at −54/−40 °C, min at 40/100 °C): the envelope of thickest-cold, thinnest-hot
MIL_PRF_5606H_LIMIT = _table("MIL-PRF-5606H specification limits", (2500.0, 600.0, 13.2, 4.90))
#: typical product A of the paper's table
MIL_PRF_5606H_PRODUCT_A = _table("MIL-PRF-5606H product A", (1450.0, 384.0, 15.68, 6.13))
#: typical product B of the paper's table
MIL_PRF_5606H_PRODUCT_B = _table("MIL-PRF-5606H product B", (2300.0, 491.0, 14.1, 5.30))


def fluid_at(temperature: float, *, bulk_modulus: float, density: float = Fluid.density,
             table: ViscosityTable = MIL_PRF_5606H_LIMIT) -> Fluid:
    """The :class:`~workbench.plants.Fluid` at ``temperature``: µ = ρ·ν(T) from ``table``.

    Parameters
    ----------
    temperature : float
        °C, inside ``table.service_range`` (−54…135 °C for MIL-PRF-5606H, its service range).
    bulk_modulus : float
        Effective bulk modulus βe, Pa (the paper gives none; 1.38e9 is the usual MIL-H-5606 value).
    density : float
        kg/m³, taken constant (the paper tabulates none); default :class:`Fluid`'s 870.
    table : ViscosityTable
        Default the specification limits.

    Examples
    --------
    >>> round(fluid_at(-54.0, bulk_modulus=1.38e9).dynamic_viscosity, 4)
    2.175
    """
    return Fluid(bulk_modulus=bulk_modulus, density=density,
                 dynamic_viscosity=table.dynamic_viscosity(temperature, density))


__all__ = ["MIL_PRF_5606H_LIMIT", "MIL_PRF_5606H_PRODUCT_A", "MIL_PRF_5606H_PRODUCT_B", "ViscosityTable",
           "fluid_at"]
