"""One valve-controlled joint of the n-DOF serial hydraulic manipulator (thesis ch. 3 §3.3.2).

Digest ``manipulator_bsmc.md`` §1. The per-chamber joint model (3.8)–(3.12) — chamber pressures
with position-dependent volumes, internal leakage ∝ P₁ − P₂ (Assumption 3-1) and the
direction-switched orifice law — is :class:`~workbench.plants.servo.ValveControlledServo` with a
:class:`~workbench.plants.valves.FourWayValve` (its ``s(x_sv)`` switch is the valve's tanh step)
and either a cylinder or the :class:`SweptRotaryActuator` below; the joint inertia and friction
are its :class:`~workbench.plants.loads.MassLoad`, the external force/torque (gravity, impacts) its
``load_force`` input. This module adds what the servo lacks:

* :class:`HystereticSecondOrderValve`, the valve dynamics (3.14) with the hysteresis term and the
  rate and acceleration limits (3.15);
* :class:`SweptRotaryActuator`, the rotary joint with ``V₁,₂ = V⁰ ± A_r·q`` (3.9)–(3.10);
* :func:`load_force_dynamics`, the single-joint form ``ẋ₃ = f₃ + g₃·u`` of §1.6;
* :func:`supply_power`, eq. (3.13).

The spool limit ``|x_sv| ≤ x_sv,max`` of (3.15) is the valve's ``current_limit`` (it saturates the
command; with the unity-DC-gain form of (3.14) the steady spool then stays inside the limit).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from workbench.plants import smooth
from workbench.plants.actuators import RotaryActuator
from workbench.plants.servo import ValveControlledServo
from workbench.plants.validation import require_in_range, require_non_negative, require_positive
from workbench.plants.valve_dynamics import SecondOrderValve

#: width of the smooth rate/acceleration limits as a fraction of the limit
LIMIT_WIDTH = 1e-3


@dataclass(frozen=True)
class HystereticSecondOrderValve(SecondOrderValve):
    """Spool dynamics (3.14) with hysteresis and the limits (3.15), in normalised spool position.

    With ``x̂ = x_sv/x_sv,N`` and ``r = ẋ̂``::

        ẋ̂ = clip(r, ṙ_max)
        ṙ = clip(ω²·(x̂_cmd − x̂) − 2ζω·r − f̂·sign(r), r̈_max)

    i.e. ``ẍ_sv + 2ζω ẋ_sv + ω² x_sv + f_sv sign(ẋ_sv) = ω² K_v u`` (the digest's unity-DC-gain,
    ``sign(ẋ_sv)`` reading of the illegible (3.14), digest §1.5 [Flag]) with ``f̂ = f_sv/x_sv,N``.
    As in :class:`SecondOrderValve` the second state is ``r/ω``. Regularisation: ``sign`` is
    :func:`~workbench.plants.smooth.sign` with width ``rate_width``, so at rest the hysteresis term
    vanishes and the spool creeps to the command instead of sticking; the limits are
    :func:`~workbench.plants.smooth.clip` with width ``LIMIT_WIDTH`` times the limit.

    Attributes
    ----------
    natural_frequency : float
        ω_sv, rad/s.
    damping : float
        ζ_sv (> 0).
    hysteresis : float
        f̂ = f_sv/x_sv,N, the hysteresis and response-sensitivity term, 1/s² (rated strokes per s²; ≥ 0).
    max_rate : float
        ẋ_sv,max/x_sv,N, 1/s (> 0; ``inf``: no limit).
    max_acceleration : float
        ẍ_sv,max/x_sv,N, 1/s² (> 0; ``inf``: no limit).
    rate_width : float
        Width of the smooth ``sign(ẋ̂)``, 1/s (> 0).

    Examples
    --------
    At rest, without hysteresis and limits, it is the plain second-order valve:

    >>> valve = HystereticSecondOrderValve(natural_frequency=500.0)
    >>> valve.derivatives([0.0, 0.0], 1.0)
    [0.0, 500.0]
    """

    hysteresis: float = 0.0
    max_rate: float = math.inf
    max_acceleration: float = math.inf
    rate_width: float = 1e-2

    def __post_init__(self) -> None:
        super().__post_init__()
        owner = type(self).__name__
        require_non_negative(owner, "hysteresis", self.hysteresis, "1/s^2")
        for name, unit in (("max_rate", "1/s"), ("max_acceleration", "1/s^2")):
            if getattr(self, name) != math.inf:
                require_positive(owner, name, getattr(self, name), unit)
        require_positive(owner, "rate_width", self.rate_width, "1/s")

    def derivatives(self, states: list, command) -> list:
        w = self.natural_frequency
        rate = w * states[1]
        acceleration = w * w * (command - states[0]) - 2.0 * self.damping * w * rate
        if self.hysteresis:
            acceleration = acceleration - self.hysteresis * smooth.sign(rate, self.rate_width)
        return [_limit(rate, self.max_rate), _limit(acceleration, self.max_acceleration) / w]


def _limit(value, limit: float):
    return value if limit == math.inf else smooth.clip(value, limit, LIMIT_WIDTH * limit)


@dataclass(frozen=True, kw_only=True)
class SweptRotaryActuator(RotaryActuator):
    """Rotary joint actuator whose chambers sweep with the angle, ``V₁,₂ = V⁰ ± A_r·q`` (eqs. 3.9–3.10).

    Attributes
    ----------
    displacement : float
        A_r, m³/rad.
    chamber_volume : float
        V⁰, volume of each chamber (and its line) at q = 0, m³.
    angle_range : tuple of float
        Valid joint angles, rad; both chambers must stay non-empty over it.
    internal_leakage : float
        C_leak, m³/(s·Pa) (Assumption 3-1).
    """

    def __post_init__(self) -> None:
        super().__post_init__()
        limit = self.chamber_volume / self.displacement
        for angle in self.angle_range:
            require_in_range(type(self).__name__, "angle_range", angle, -limit, limit,
                             "rad (a chamber empties at ±V⁰/A_r)", open_low=True, open_high=True)

    def chamber_volumes(self, position):
        swept = self.displacement * position
        return self.chamber_volume + swept, self.chamber_volume - swept


@dataclass(frozen=True)
class LoadForceDynamics:
    """``ẋ₃ = f₃ + g₃·u`` of digest §1.6 at one state, ``x₃ = A₁P₁ − A₂P₂`` (N, or N·m for a rotary joint).

    Attributes
    ----------
    f3 : float
        Drift, N/s (N·m/s).
    g3 : float
        Input gain per unit valve input, N/(s·unit), with ``x_sv = K_v u`` (Remark 3-1).
    """

    f3: float
    g3: float


def load_force_dynamics(servo: ValveControlledServo, state, sign: float) -> LoadForceDynamics:
    """f₃ and g₃ of digest §1.6 (exact from (3.9)–(3.12) with Remark 3-1), on the ``sign`` branch of u.

    ``f₃ = −β(A₁²/V₁ + A₂²/V₂)·ẋ − β·C_leak·(A₁/V₁ + A₂/V₂)(P₁ − P₂)``,
    ``g₃ = β·k_q·K_v·(A₁R₁/V₁ + A₂R₂/V₂)`` with ``R₁ = √(P_s − P₁)``, ``R₂ = √P₂`` for u ≥ 0
    and ``R₁ = √P₁``, ``R₂ = √(P_s − P₂)`` for u < 0 (tank at 0). Here ``k_q·K_v`` per unit input is
    the valve's ``edge_coefficient/rated_current``. External leakage and centre leakage are not in
    the chapter's form (Assumption 3-1) and must be zero for it to equal the model.
    """
    position, velocity, pressure_a, pressure_b = (float(v) for v in state[:4])
    area_a, area_b = servo.actuator.displacements
    volume_a, volume_b = servo.actuator.chamber_volumes(position)
    beta, leak = servo.fluid.bulk_modulus, servo.actuator.internal_leakage
    supply = servo.supply_pressure
    if sign >= 0:
        root_a, root_b = math.sqrt(supply - pressure_a), math.sqrt(pressure_b)
    else:
        root_a, root_b = math.sqrt(pressure_a), math.sqrt(supply - pressure_b)
    gain = servo.valve.edge_coefficient / servo.valve.rated_current
    f3 = (-beta * (area_a**2 / volume_a + area_b**2 / volume_b) * velocity
          - beta * leak * (area_a / volume_a + area_b / volume_b) * (pressure_a - pressure_b))
    return LoadForceDynamics(f3=f3, g3=beta * gain * (area_a * root_a / volume_a + area_b * root_b / volume_b))


def supply_power(supply_pressure: float, flow: float, volumetric_efficiency: float = 1.0,
                 mechanical_efficiency: float = 1.0) -> float:
    """Input power of the pump, ``P = P_s·Q/(η_v·η_m)`` in W (eq. 3.13).

    Parameters
    ----------
    supply_pressure : float
        P_s, Pa (> 0).
    flow : float
        Pump flow Q, m³/s (≥ 0).
    volumetric_efficiency, mechanical_efficiency : float
        η_v, η_m in (0, 1].

    Examples
    --------
    >>> supply_power(21e6, 1e-4, 0.9, 0.9)
    2592.5925925925926
    """
    owner = "supply_power"
    require_positive(owner, "supply_pressure", supply_pressure, "Pa")
    require_non_negative(owner, "flow", flow, "m^3/s")
    for name, value in (("volumetric_efficiency", volumetric_efficiency),
                        ("mechanical_efficiency", mechanical_efficiency)):
        require_in_range(owner, name, value, 0.0, 1.0, "(dimensionless)", open_low=True)
    return supply_pressure * flow / (volumetric_efficiency * mechanical_efficiency)
