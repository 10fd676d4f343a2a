"""Hydraulic actuators: symmetric and asymmetric cylinders, rotary actuators and motors.

Every actuator has two chambers A and B and exposes the same small interface: the
displacement of each chamber per unit motion (piston areas A1, A2 in m², or motor displacement
Dm in m³/rad), the chamber volumes at a position (including line volumes), the leakage flows,
and the range of valid positions. Position is measured from the retracted end for cylinders
(0 ≤ xp ≤ stroke, Rydberg example 4.1.1) and is unbounded for motors.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from workbench.errors import OperatingPointError
from workbench.plants.validation import require_in_range, require_non_negative, require_positive


@dataclass(frozen=True, kw_only=True)
class Actuator:
    """Leakage and naming shared by all actuators; use a concrete subclass.

    Attributes
    ----------
    internal_leakage : float
        Cross-port leakage coefficient Cip (A → B), m⁵/(N·s).
    external_leakage : float
        Leakage coefficient of each chamber to drain Cep, m⁵/(N·s).
    """

    internal_leakage: float = 0.0
    external_leakage: float = 0.0

    position_unit = "m"

    def __post_init__(self) -> None:
        owner = type(self).__name__
        require_non_negative(owner, "internal_leakage", self.internal_leakage, "m^5/(N*s)")
        require_non_negative(owner, "external_leakage", self.external_leakage, "m^5/(N*s)")

    def leakage_flows(self, pressure_a, pressure_b):
        """Leakage out of chamber A and into chamber B, m³/s."""
        internal = self.internal_leakage * (pressure_a - pressure_b)
        return internal + self.external_leakage * pressure_a, internal - self.external_leakage * pressure_b

    @property
    def displacements(self) -> tuple[float, float]:
        """Chamber volume swept per unit motion (A1, A2) in m² or m³/rad."""
        raise NotImplementedError

    def chamber_volumes(self, position):
        """Volumes (V1, V2) of the two chambers including lines, m³."""
        raise NotImplementedError

    @property
    def position_range(self) -> tuple[float, float]:
        """Valid positions (closed interval)."""
        return -math.inf, math.inf

    def check_position(self, position: float) -> None:
        """Raise :class:`OperatingPointError` unless both chambers hold oil at ``position``."""
        low, high = self.position_range
        owner = type(self).__name__
        if not low <= position <= high:
            raise OperatingPointError("position", position, f"in [{low:g}, {high:g}] {self.position_unit}", owner)
        for chamber, volume in zip("AB", self.chamber_volumes(position)):
            if volume <= 0:
                raise OperatingPointError(
                    "position", position,
                    f"a position where chamber {chamber} is not empty (V{chamber} = {volume:g} m^3 there); "
                    f"add a line volume or move inside the stroke", owner)


@dataclass(frozen=True, kw_only=True)
class Cylinder(Actuator):
    """Base of the linear cylinders: volumes ``V1 = VL1 + A1·xp``, ``V2 = VL2 + A2·(stroke − xp)`` (ex. 4.1.1)."""

    stroke: float

    def _check_cylinder(self, line_volumes: dict[str, float]) -> None:
        owner = type(self).__name__
        require_positive(owner, "stroke", self.stroke, "m")
        for name, volume in line_volumes.items():
            require_non_negative(owner, name, volume, "m^3")

    @property
    def line_volumes(self) -> tuple[float, float]:
        raise NotImplementedError

    def chamber_volumes(self, position):
        area_a, area_b = self.displacements
        line_a, line_b = self.line_volumes
        return line_a + area_a * position, line_b + area_b * (self.stroke - position)

    @property
    def position_range(self) -> tuple[float, float]:
        return 0.0, self.stroke

    @property
    def total_volume(self) -> float:
        """Vt = V1 + V2 at mid-stroke, m³."""
        return sum(self.chamber_volumes(self.stroke / 2))


@dataclass(frozen=True, kw_only=True)
class SymmetricCylinder(Cylinder):
    """Double-rod (equal-area) cylinder, Rydberg §4.2.

    Attributes
    ----------
    piston_area : float
        Ap in m² (both sides).
    stroke : float
        m.
    line_volume : float
        Volume of the line and dead space on each side, m³ (≥ 0).

    Examples
    --------
    >>> SymmetricCylinder(piston_area=0.002, stroke=1.0).total_volume
    0.002
    """

    piston_area: float
    line_volume: float = 0.0

    def __post_init__(self) -> None:
        super().__post_init__()
        require_positive(type(self).__name__, "piston_area", self.piston_area, "m^2")
        self._check_cylinder({"line_volume": self.line_volume})

    @property
    def displacements(self) -> tuple[float, float]:
        return self.piston_area, self.piston_area

    @property
    def line_volumes(self) -> tuple[float, float]:
        return self.line_volume, self.line_volume


@dataclass(frozen=True, kw_only=True)
class AsymmetricCylinder(Cylinder):
    """Single-rod (differential) cylinder with line volumes, Rydberg §4.1 and example 4.1.1.

    Attributes
    ----------
    piston_area : float
        Full-bore area A1 in m² (chamber A).
    area_ratio : float
        α = A2/A1 in (0, 1] (annulus over bore).
    stroke : float
        m.
    line_volume_a, line_volume_b : float
        Line and dead volumes VL1, VL2 in m³ (≥ 0).
    """

    piston_area: float
    area_ratio: float
    line_volume_a: float = 0.0
    line_volume_b: float = 0.0

    def __post_init__(self) -> None:
        super().__post_init__()
        owner = type(self).__name__
        require_positive(owner, "piston_area", self.piston_area, "m^2")
        require_in_range(owner, "area_ratio", self.area_ratio, 0.0, 1.0, "(A2/A1)", open_low=True)
        self._check_cylinder({"line_volume_a": self.line_volume_a, "line_volume_b": self.line_volume_b})

    @property
    def displacements(self) -> tuple[float, float]:
        return self.piston_area, self.area_ratio * self.piston_area

    @property
    def line_volumes(self) -> tuple[float, float]:
        return self.line_volume_a, self.line_volume_b


@dataclass(frozen=True, kw_only=True)
class RotaryActuator(Actuator):
    """Hydraulic motor or rotary actuator with constant chamber volumes, Rydberg §5.1.

    Attributes
    ----------
    displacement : float
        Dm in m³/rad.
    chamber_volume : float
        Volume of each side (motor half plus line), m³; ``Vt = 2·chamber_volume``.
    angle_range : tuple of float
        Valid shaft angles in rad (unbounded for a motor; e.g. ±1.5 rad for a vane actuator).
    """

    displacement: float
    chamber_volume: float
    angle_range: tuple[float, float] = (-math.inf, math.inf)

    position_unit = "rad"

    def __post_init__(self) -> None:
        super().__post_init__()
        owner = type(self).__name__
        require_positive(owner, "displacement", self.displacement, "m^3/rad")
        require_positive(owner, "chamber_volume", self.chamber_volume, "m^3")
        low, high = self.angle_range
        if not low < high:
            raise OperatingPointError("angle_range", self.angle_range, "a (low, high) pair with low < high", owner)

    @property
    def displacements(self) -> tuple[float, float]:
        return self.displacement, self.displacement

    def chamber_volumes(self, position):
        return self.chamber_volume, self.chamber_volume

    @property
    def position_range(self) -> tuple[float, float]:
        return self.angle_range
