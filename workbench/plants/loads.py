"""Mechanical loads on the actuator: a rigid mass (or inertia) with viscous and smooth Coulomb–Stribeck friction."""

from __future__ import annotations

from dataclasses import dataclass

import casadi as ca

from workbench.plants import smooth
from workbench.plants.validation import require_non_negative, require_positive


@dataclass(frozen=True, kw_only=True)
class MassLoad:
    """Total moving mass with friction, ``Mt·ẍ = F_hydraulic − F_friction(ẋ) − F_L`` (eq. 4-8, §8.2.4).

    For a rotary actuator read kg·m², N·m·s/rad and N·m for kg, N·s/m and N.

    Friction (smooth form, regularised below ``friction_velocity``)::

        F_f(v) = B·v + (F_C + F_S·exp(−(v/v_S)²))·tanh(v/v_reg)

    The smooth form has no true stiction: at rest the friction force is zero.

    Attributes
    ----------
    mass : float
        Mt in kg (> 0).
    viscous_damping : float
        Bp in N·s/m (≥ 0).
    coulomb_friction : float
        F_C in N (≥ 0).
    stribeck_friction : float
        Break-away excess F_S over Coulomb in N (≥ 0).
    stribeck_velocity : float
        v_S in m/s (> 0).
    friction_velocity : float
        v_reg in m/s (> 0), width of the tanh sign regularisation.
    """

    mass: float
    viscous_damping: float = 0.0
    coulomb_friction: float = 0.0
    stribeck_friction: float = 0.0
    stribeck_velocity: float = 0.01
    friction_velocity: float = 1e-3

    def __post_init__(self) -> None:
        owner = type(self).__name__
        require_positive(owner, "mass", self.mass, "kg")
        require_non_negative(owner, "viscous_damping", self.viscous_damping, "N*s/m")
        require_non_negative(owner, "coulomb_friction", self.coulomb_friction, "N")
        require_non_negative(owner, "stribeck_friction", self.stribeck_friction, "N")
        require_positive(owner, "stribeck_velocity", self.stribeck_velocity, "m/s")
        require_positive(owner, "friction_velocity", self.friction_velocity, "m/s")

    def friction_force(self, velocity):
        """Friction force opposing motion at ``velocity``, N."""
        force = self.viscous_damping * velocity
        if self.coulomb_friction or self.stribeck_friction:
            level = self.coulomb_friction + self.stribeck_friction * ca.exp(-(velocity / self.stribeck_velocity) ** 2)
            force = force + level * smooth.sign(velocity, self.friction_velocity)
        return force
