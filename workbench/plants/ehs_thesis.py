"""LuGre friction and a load spring on a valve-controlled servo: the nonlinear plant of the EHS thesis.

EHS bachelor thesis ("Electro-Hydraulic Servo System", Palestine Polytechnic University), ch. 3,
digest ``ehs_thesis.md`` §1.5: the piston force balance (13)/(17)::

    A_p·(P_A − P_B) = M_p·ẍ_p + B_s·ẋ_p + K_s·x_p + F_f

with ``x_p`` measured from mid-stroke. The text writes the friction as ``F_f = α₂ẋ + α₀·sign ẋ``
(eq. 12), but its Table 3.2 gives the full LuGre parameter set, so ``F_f`` here is the LuGre
model (Canudas de Wit et al., 1995; digest §1.5 [R])::

    ż   = v − σ₀·|v|·z / g(v),      g(v) = α₀ + α₁·exp(−(v/v_s)²)
    F_f = σ₀·z + σ₁·ż + α₂·v

``z`` is the bristle deflection (m), ``v = ẋ_p``. In steady sliding ``F_f`` follows the Stribeck
curve ``g(v)·sign v + α₂·v``; at rest it acts as the pre-sliding spring σ₀ with damper σ₁.
Everything else — valve port flows (7)/(8), chamber volumes (9)/(10), the pressure ODEs, spool
dynamics (5)/(16), the mass ``M_p`` and damping ``B_s`` (in its :class:`MassLoad`) — is the
:class:`~workbench.plants.servo.ValveControlledServo` that :class:`LuGreServo` wraps: the spring
and friction forces enter it as extra load force.

Regularisation: ``|v|`` is ``√(v² + w²)`` with ``w = velocity_width`` (1e-6 m/s by default), so
the model is smooth at rest. Its relative error is below ``w²/(2v²)`` (5e-5 at 0.1 mm/s); at
rest the bristle deflection relaxes at the rate ``σ₀·w/g(0)`` (0.01 1/s with Table 3.2), a slow
creep instead of true sticking. The ODE is stiff (``∂ż/∂z = −σ₀|v|/g``, about −1e4 1/s at 1 m/s
with Table 3.2): integrate it with an implicit method (the workbench's CVODES BDF).
"""

from __future__ import annotations

import functools
import math
from dataclasses import dataclass

import casadi as ca
import numpy as np

from workbench.plants import smooth
from workbench.plants.base import OperatingPoint, Plant
from workbench.plants.servo import ValveControlledServo
from workbench.plants.validation import require_non_negative, require_positive


@dataclass(frozen=True, kw_only=True)
class LuGreFriction:
    """LuGre dynamic friction (thesis Table 3.2 symbols in brackets).

    Attributes
    ----------
    bristle_stiffness : float
        σ₀, N/m (> 0).
    bristle_damping : float
        σ₁, N·s/m (≥ 0).
    coulomb_friction : float
        α₀, N (> 0, so that ``g(v) > 0``).
    stribeck_friction : float
        α₁ = F_s − F_c, N (≥ 0).
    stribeck_velocity : float
        v_s (the thesis's V_sk), m/s (> 0).
    viscous_friction : float
        α₂, N·s/m (≥ 0).
    velocity_width : float
        w of the smooth ``|v| = √(v² + w²)``, m/s (> 0); see the module docstring.

    Examples
    --------
    Table 3.2: at 0.3 m/s the Stribeck part has decayed, ``F = α₀ + α₂·v``:

    >>> friction = LuGreFriction(bristle_stiffness=5.77e6, bristle_damping=2.28e4, coulomb_friction=370.0,
    ...                          stribeck_friction=217.0, stribeck_velocity=0.032, viscous_friction=2318.0)
    >>> round(friction.steady_force(0.3), 1)
    1065.4
    """

    bristle_stiffness: float
    bristle_damping: float
    coulomb_friction: float
    stribeck_friction: float
    stribeck_velocity: float
    viscous_friction: float
    velocity_width: float = 1e-6

    def __post_init__(self) -> None:
        owner = type(self).__name__
        require_positive(owner, "bristle_stiffness", self.bristle_stiffness, "N/m")
        require_non_negative(owner, "bristle_damping", self.bristle_damping, "N*s/m")
        require_positive(owner, "coulomb_friction", self.coulomb_friction, "N")
        require_non_negative(owner, "stribeck_friction", self.stribeck_friction, "N")
        require_positive(owner, "stribeck_velocity", self.stribeck_velocity, "m/s")
        require_non_negative(owner, "viscous_friction", self.viscous_friction, "N*s/m")
        require_positive(owner, "velocity_width", self.velocity_width, "m/s")

    @property
    def breakaway_force(self) -> float:
        """α₀ + α₁, N: the Stribeck curve's limit at v → 0⁺ (without the viscous term)."""
        return self.coulomb_friction + self.stribeck_friction

    def level(self, velocity):
        """g(v) = α₀ + α₁·exp(−(v/v_s)²), N."""
        return self.coulomb_friction + self.stribeck_friction * ca.exp(-(velocity / self.stribeck_velocity) ** 2)

    def _speed(self, velocity):
        """Smooth |v| = √(v² + w²), m/s."""
        return smooth.magnitude(velocity, self.velocity_width)

    def deflection_rate(self, velocity, deflection):
        """ż = v − σ₀·|v|·z/g(v), m/s."""
        return velocity - self.bristle_stiffness * self._speed(velocity) * deflection / self.level(velocity)

    def force(self, velocity, deflection):
        """F_f = σ₀·z + σ₁·ż + α₂·v, N (opposing positive motion)."""
        rate = self.deflection_rate(velocity, deflection)
        return self.bristle_stiffness * deflection + self.bristle_damping * rate + self.viscous_friction * velocity

    def steady_deflection(self, velocity: float) -> float:
        """The deflection at which ż = 0 in steady sliding: ``v·g(v)/(σ₀·|v|)``, m (0 at rest)."""
        return velocity * float(self.level(velocity)) / (self.bristle_stiffness * float(self._speed(velocity)))

    def steady_force(self, velocity: float) -> float:
        """The steady-sliding (Stribeck) friction force ``g(v)·v/|v| + α₂·v``, N."""
        return float(self.force(velocity, self.steady_deflection(velocity)))


@dataclass(frozen=True, kw_only=True)
class LuGreServo(Plant):
    """A :class:`ValveControlledServo` with LuGre friction and a load spring (thesis eq. 13/17).

    States are the servo's followed by ``bristle_deflection`` (m); inputs are the servo's
    (``current`` A, ``load_force`` N); outputs the servo's followed by ``friction_force`` (N).
    The servo's ``load`` holds ``M_p`` and ``B_s``; the spring ``K_s·(x_p − x_mid)`` and ``F_f`` are
    added to the external load force.

    Attributes
    ----------
    servo : ValveControlledServo
    friction : LuGreFriction
    spring_stiffness : float
        K_s, N/m (≥ 0), relaxed at mid-stroke (at 0 for an actuator without a finite stroke).

    Examples
    --------
    >>> from workbench.plants import FourWayValve, SymmetricCylinder, MassLoad, Fluid
    >>> servo = ValveControlledServo(
    ...     valve=FourWayValve(rated_flow=5e-4, rated_current=0.01, centre_leakage=1e-15),
    ...     actuator=SymmetricCylinder(piston_area=6.54e-4, stroke=0.1),
    ...     load=MassLoad(mass=9.0, viscous_damping=2000.0), fluid=Fluid(bulk_modulus=1.4e9),
    ...     supply_pressure=21e6)
    >>> friction = LuGreFriction(bristle_stiffness=5.77e6, bristle_damping=2.28e4, coulomb_friction=370.0,
    ...                          stribeck_friction=217.0, stribeck_velocity=0.032, viscous_friction=2318.0)
    >>> plant = LuGreServo(servo=servo, friction=friction, spring_stiffness=10.0)
    >>> point = plant.operating_point(position=0.05, velocity=0.3)
    >>> round(point.value(plant, "bristle_deflection") * 1e6, 2)   # α₀/σ₀ in µm
    64.12
    """

    servo: ValveControlledServo
    friction: LuGreFriction
    spring_stiffness: float = 0.0

    def __post_init__(self) -> None:
        owner = type(self).__name__
        if not isinstance(self.servo, ValveControlledServo):
            raise TypeError(f"{owner}.servo must be a ValveControlledServo, not {type(self.servo).__name__}")
        if not isinstance(self.friction, LuGreFriction):
            raise TypeError(f"{owner}.friction must be a LuGreFriction, not {type(self.friction).__name__}")
        require_non_negative(owner, "spring_stiffness", self.spring_stiffness, "N/m")

    # -- naming and scaling ----------------------------------------------------------------------
    @functools.cached_property
    def state_names(self) -> tuple[str, ...]:
        return self.servo.state_names + ("bristle_deflection",)

    @property
    def input_names(self) -> tuple[str, ...]:
        return self.servo.input_names

    @property
    def output_names(self) -> tuple[str, ...]:
        return self.servo.output_names + ("friction_force",)

    @property
    def amplifier_gain(self) -> float | None:
        """The wrapped servo's amplifier gain (``None``: the first input is the valve current)."""
        return self.servo.amplifier_gain

    @property
    def state_scale(self) -> np.ndarray:
        return np.append(self.servo.state_scale, self.friction.breakaway_force / self.friction.bristle_stiffness)

    @property
    def input_scale(self) -> np.ndarray:
        return self.servo.input_scale

    @property
    def spring_rest_position(self) -> float:
        """Where the spring is relaxed: mid-stroke (0 without a finite stroke), m."""
        low, high = self.servo.actuator.position_range
        return (low + high) / 2 if math.isfinite(high - low) else 0.0

    # -- the single nonlinear source ---------------------------------------------------------------
    def _forces(self, x, u):
        """Servo states, the servo's input vector with spring and friction in the load, and F_f."""
        states, deflection = list(x[:-1]), x[-1]
        friction = self.friction.force(states[1], deflection)
        spring = self.spring_stiffness * (states[0] - self.spring_rest_position)
        return states, [u[0], u[1] + spring + friction], friction

    def ode(self, x, u) -> list:
        states, inputs, _ = self._forces(x, u)
        return self.servo.ode(states, inputs) + [self.friction.deflection_rate(states[1], x[-1])]

    def output(self, x, u) -> list:
        states, inputs, friction = self._forces(x, u)
        return self.servo.output(states, inputs) + [friction]

    # -- operating points ------------------------------------------------------------------------------
    def operating_point(self, position: float, load_force: float = 0.0, velocity: float = 0.0) -> OperatingPoint:
        """Steady operating point at ``position`` (moving at ``velocity``) holding ``load_force``.

        The bristles sit at their steady deflection; the servo then holds the load, spring and
        steady friction force (:meth:`ValveControlledServo.operating_point`).

        Raises
        ------
        OperatingPointError
            As the servo's, for the total force.
        """
        deflection = self.friction.steady_deflection(velocity)
        total = (load_force + self.friction.steady_force(velocity)
                 + self.spring_stiffness * (position - self.spring_rest_position))
        point = self.servo.operating_point(position=position, load_force=total, velocity=velocity)
        return OperatingPoint(state=np.append(point.state, deflection),
                              input=np.array([point.input[0], load_force], dtype=float))

    def check_operating_point(self, point: OperatingPoint) -> None:
        self.servo.actuator.check_position(float(point.state[0]))


__all__ = ["LuGreFriction", "LuGreServo"]
