"""Hydraulic fluid properties."""

from __future__ import annotations

from dataclasses import dataclass

from workbench.plants.validation import require_positive


@dataclass(frozen=True)
class Fluid:
    """Properties of the hydraulic fluid at the operating temperature.

    Attributes
    ----------
    bulk_modulus : float
        Effective bulk modulus βe in Pa, including hose and air compliance (Rydberg §4.1).
    density : float
        Density ρ in kg/m³ (mineral oil ≈ 870).
    dynamic_viscosity : float
        Dynamic viscosity µ in Pa·s (ISO VG 32 at 40 °C ≈ 0.028); laminar leakage ∝ 1/µ (eq. 3-15).

    Examples
    --------
    >>> Fluid(bulk_modulus=1.0e9).density
    870.0
    """

    bulk_modulus: float
    density: float = 870.0
    dynamic_viscosity: float = 0.028

    def __post_init__(self) -> None:
        require_positive("Fluid", "bulk_modulus", self.bulk_modulus, "Pa")
        require_positive("Fluid", "density", self.density, "kg/m^3")
        require_positive("Fluid", "dynamic_viscosity", self.dynamic_viscosity, "Pa*s")
