"""A boom driven through a lever whose arm varies with piston position (Rydberg §7.8, Fig 7-22).

Digest: ``rydberg_ch6-7.md`` §2.3.10 (a). The book lumps the boom mass ML at the distance L
from the joint, ``Jt = ML·L²``, and refers it to the piston through the gear ``U = L/e``::

    Mt = ML·U² = Jt/e²                      (equivalent mass at the piston rod)
    ωh = (1/U)·√(Kh/ML),  δh = U·(Kce/(2Ap))·√(βe·ML/VL),  δh·ωh = Kce·βe/(2·VL)

with one pressurised volume ``VL = VL0 + Ap·xp`` and the rod side at constant pressure. The
book states only that e "varies with xp". The geometry implemented here is the usual
cylinder triangle: the joint O, the cylinder's base pin at the distance ``a`` from O, and its
rod pin on the boom at the distance ``b`` from O. The pin-to-pin length is ``ℓ = ℓ0 + xp``.
Then, by the law of cosines, with ``c = a² + b² − ℓ²``::

    φ = arccos(c/(2ab))                      (the angle between O→base and O→rod pin, rad)
    e = dℓ/dφ = a·b·sin φ/ℓ = √(4a²b² − c²)/(2ℓ)

Because e varies with xp, the equation of motion in piston coordinates follows from the
kinetic energy ``T = ½·Jt·φ̇² = ½·M(xp)·ẋp²`` (Lagrange) [D]::

    M(xp)·ẍp + ½·M′(xp)·ẋp² = A1·pA − A2·pB − F_f(ẋp) − F_L,    M = m_rod + Jt/e²

The velocity-squared term vanishes at rest, so the linearization about a hold point is the
book's mass model with ``Mt = m_rod + ML·U(xp)²``. Gravity is not modelled: the boom's weight
referred to the piston, ``ML·g·L·sin(angle to vertical)/e``, is an external ``load_force``.
"""

from __future__ import annotations

from dataclasses import dataclass

import casadi as ca

from workbench.errors import ParameterError
from workbench.plants.servo import ValveControlledServo
from workbench.plants.validation import require_positive


@dataclass(frozen=True, kw_only=True)
class LeverLoad:
    """A boom with its mass lumped at L, driven through a cylinder triangle (§7.8, Fig 7-22).

    Attributes
    ----------
    mass : float
        Boom mass ML, kg, lumped at the centre of gravity.
    arm_length : float
        L, joint to centre of gravity, m.
    base_distance : float
        a, joint to the cylinder's base pin, m.
    rod_distance : float
        b, joint to the rod pin on the boom, m.
    retracted_length : float
        ℓ0, pin-to-pin cylinder length at xp = 0, m.

    Examples
    --------
    With the cylinder perpendicular to the boom arm (ℓ² + b² = a²) the lever arm is b:

    >>> lever = LeverLoad(mass=1000.0, arm_length=2.0, base_distance=2.0, rod_distance=1.0,
    ...                   retracted_length=3.0**0.5 - 0.5)
    >>> round(lever.lever_arm(0.5), 12), round(lever.gear_ratio(0.5), 12), round(lever.equivalent_mass(0.5), 6)
    (1.0, 2.0, 4000.0)
    """

    mass: float
    arm_length: float
    base_distance: float
    rod_distance: float
    retracted_length: float

    def __post_init__(self) -> None:
        owner = type(self).__name__
        for name, unit in (("mass", "kg"), ("arm_length", "m"), ("base_distance", "m"), ("rod_distance", "m"),
                           ("retracted_length", "m")):
            require_positive(owner, name, getattr(self, name), unit)
        if self.retracted_length <= abs(self.base_distance - self.rod_distance):
            raise ParameterError("retracted_length", self.retracted_length,
                                 f"> |a − b| = {abs(self.base_distance - self.rod_distance):g} m (the triangle closes)",
                                 owner)

    @property
    def inertia(self) -> float:
        """Jt = ML·L² about the joint, kg·m²."""
        return self.mass * self.arm_length**2

    @property
    def maximum_length(self) -> float:
        """a + b, the pin-to-pin length at which the triangle goes flat (e = 0), m."""
        return self.base_distance + self.rod_distance

    def _terms(self, position):
        length = self.retracted_length + position
        a, b = self.base_distance, self.rod_distance
        cosine_term = a**2 + b**2 - length**2
        return length, cosine_term, 4 * a**2 * b**2 - cosine_term**2

    def joint_angle(self, position):
        """φ between joint→base pin and joint→rod pin, rad."""
        _, cosine_term, _ = self._terms(position)
        return ca.acos(cosine_term / (2 * self.base_distance * self.rod_distance))

    def lever_arm(self, position):
        """e = dℓ/dφ, the cylinder's moment arm about the joint, m."""
        length, _, square = self._terms(position)
        return square**0.5 / (2 * length)

    def gear_ratio(self, position):
        """U = L/e, dimensionless."""
        return self.arm_length / self.lever_arm(position)

    def equivalent_mass(self, position):
        """Jt/e² = ML·U², kg (the boom seen at the piston)."""
        length, _, square = self._terms(position)
        return 4 * self.inertia * length**2 / square

    def equivalent_mass_slope(self, position):
        """d(Jt/e²)/dxp = 8·Jt·ℓ·(s − 2ℓ²c)/s², s = 4a²b² − c², kg/m."""
        length, cosine_term, square = self._terms(position)
        return 8 * self.inertia * length * (square - 2 * length**2 * cosine_term) / square**2

    def load_position(self, position):
        """L·φ, the arc coordinate of the centre of gravity, m."""
        return self.arm_length * self.joint_angle(position)


@dataclass(frozen=True, kw_only=True)
class LeverServo(ValveControlledServo):
    """A :class:`ValveControlledServo` whose load is a boom seen through a :class:`LeverLoad` (§7.8).

    ``load`` (a :class:`~workbench.plants.loads.MassLoad`) holds the piston-and-rod mass and the
    piston friction; the boom adds ``Jt/e(xp)²``. For the book's single pressurised volume use a
    :class:`~workbench.plants.valves.ThreeWayValve` (the rod side held at supply pressure).
    Outputs are those of :class:`ValveControlledServo` plus ``joint_angle`` (rad) and
    ``load_position`` (m, arc at the centre of gravity).

    Attributes
    ----------
    lever : LeverLoad
    """

    lever: LeverLoad

    def __post_init__(self) -> None:
        super().__post_init__()
        longest = self.lever.retracted_length + self.actuator.position_range[1]
        if not longest < self.lever.maximum_length:
            raise ParameterError("lever", self.lever,
                                 f"a triangle with ℓ0 + stroke = {longest:g} m < a + b = "
                                 f"{self.lever.maximum_length:g} m (the lever arm vanishes there)", type(self).__name__)

    output_names = ValveControlledServo.output_names + ("joint_angle", "load_position")

    def equivalent_mass(self, position):
        """Mt(xp) = m_rod + Jt/e(xp)², kg."""
        return self.load.mass + self.lever.equivalent_mass(position)

    def _lever_acceleration(self, x, u):
        position, velocity, pressure_a, pressure_b, _ = self._unpack(x)
        inertial = 0.5 * self.lever.equivalent_mass_slope(position) * velocity**2
        return (self._net_force(velocity, pressure_a, pressure_b, u[1]) - inertial) / self.equivalent_mass(position)

    def ode(self, x, u) -> list:
        derivatives = super().ode(x, u)
        derivatives[1] = self._lever_acceleration(x, u)
        return derivatives

    def output(self, x, u) -> list:
        outputs = super().output(x, u)
        outputs[2] = self._lever_acceleration(x, u)
        return outputs + [self.lever.joint_angle(x[0]), self.lever.load_position(x[0])]
