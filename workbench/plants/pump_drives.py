"""Pump-controlled drive: a closed hydrostatic circuit with a motor or a symmetric cylinder (Rydberg §5.3–5.5).

Nonlinear model (rydberg_ch4-5.md §2.3 eqs. 5-9–5-12, §2.4, §2.5)::

    θ̇ = ω
    J·ω̇ = εm·D·(pA − pB) − T_f(ω) − T_L                                   (5-11)
    ṗA = βe/V1·( εp·Dp·ωp − εm·D·ω − q_leak,A − Ctp·(pA − pB) + q_r,A)    (5-9)
    ṗB = βe/V2·(−εp·Dp·ωp + εm·D·ω + q_leak,B + Ctp·(pA − pB) + q_r,B)
    ε̇p = ωps·(Kps·i − εp)                                                (5-12)

``D``, ``J``, ``V1, V2`` and the leakages come from the actuator (a
:class:`~workbench.plants.actuators.RotaryActuator` or a
:class:`~workbench.plants.actuators.SymmetricCylinder`) and the load; for a cylinder read
Ap, Mt, Bp, F_L and xp (§2.6). The motor leakage ``Ctm`` is the actuator's cross-port plus
external leakage, so the book's ``Ct = Ctp + Ctm`` (5-10) is ``Ctp + Cip + Cep``.

**Replenishing (the book's assumption of §5.3: one line at pr, the other modulating).** Each line
has a replenishing check valve from the boost circuit at ``pr``, and a spring-centred shuttle
("cooling"/flushing) valve connects the lower line to ``pr`` once ``|pA − pB|`` exceeds its opening
pressure ``p_o``::

    q_r,A = ( Gr·s(pB − pA − p_o) + Gc·s(pr − pA) )·(pr − pA)      (likewise B, with A and B swapped)

with ``s`` the smooth step of :mod:`workbench.plants.smooth` of width ``switch_width`` (tanh, so the
closed check valve and shuttle port of the high line pass nothing measurable). For
``|pA − pB| ≫ p_o`` the low line is held at ``pr`` (within ``q/Gr``) and the other line alone is
compressed: the book's single-volume model, where its closed forms hold; the lines swap roles
smoothly when the load reverses. Inside the shuttle's dead band both lines are closed except for the
check valves, so a line that gains oil compresses (no stiffness-free band at the reversal, which
would otherwise let a lightly damped drive bounce through it). The open shuttle path adds a series
damping ≈ ``D²/Gr`` and a fast pole ≈ ``−βe·Gr/V0``, hence the large default ``Gr``.

Relief valves are not modelled: an operating point must keep the high line below
``relief_pressure``. The pump-displacement controller is linear (``|εp| ≤ 1`` is not enforced),
and ``εm`` is a constant setting (the term ``D·ω0·Δεm`` of a moving setting is absent).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from workbench.errors import OperatingPointError, ParameterError
from workbench.plants import smooth
from workbench.plants.actuators import Actuator, Cylinder, RotaryActuator, SymmetricCylinder
from workbench.plants.base import OperatingPoint, Plant
from workbench.plants.fluid import Fluid
from workbench.plants.loads import MassLoad
from workbench.plants.modes import pole_pair_near
from workbench.plants.validation import require_in_range, require_non_negative, require_positive


@dataclass(frozen=True, kw_only=True)
class PumpControlledDrive(Plant):
    """Variable pump in a closed circuit with a motor or symmetric cylinder (Rydberg §5.3, §5.4, §5.5).

    Attributes
    ----------
    actuator : RotaryActuator or SymmetricCylinder
        Motor (Dm in m³/rad, V0 = ``chamber_volume``) or cylinder (Ap in m², V0 = line + chamber volume).
    load : MassLoad
        Jt in kg·m² (Mt in kg) and friction, Bm in N·m·s/rad (Bp in N·s/m).
    fluid : Fluid
    pump_displacement : float
        Maximum pump displacement Dp, m³/rad.
    pump_speed : float
        Pump shaft speed ωp, rad/s.
    controller_gain : float
        Kps of the displacement controller (5-12), 1/A.
    controller_bandwidth : float
        ωps of the displacement controller (5-12), rad/s.
    pump_leakage : float
        Ctp, cross-port pump leakage, m⁵/(N·s) (≥ 0).
    motor_setting : float
        εm in (0, 1] (§5.4); must be 1 for a cylinder.
    replenishing_pressure : float
        pr, Pa (> 0).
    relief_pressure : float
        Relief setting, Pa (> pr); the highest line pressure an operating point may need.
    replenishing_conductance : float
        Gr of the open shuttle path, m⁵/(N·s); large, so that ``D²/Gr ≪ B`` and ``βe·Gr/V0 ≫ ωh``.
    check_valve_conductance : float
        Gc of each replenishing check valve, m⁵/(N·s) (make-up flow in the shuttle's dead band).
    shuttle_opening : float
        Pressure difference p_o at which the shuttle valve opens to the low line, Pa (≥ 0).
    switch_width : float
        Width of the smooth shuttle step and check-valve ramp, Pa.

    Examples
    --------
    >>> drive = PumpControlledDrive(
    ...     actuator=RotaryActuator(displacement=1e-5, chamber_volume=1e-3),
    ...     load=MassLoad(mass=0.02), fluid=Fluid(bulk_modulus=1e9),
    ...     pump_displacement=1e-5, pump_speed=157.0, controller_gain=100.0, controller_bandwidth=20.0)
    >>> omega_h, delta_h = drive.resonance(drive.operating_point(0.0, load_force=50.0))
    >>> round(omega_h, 1)   # √(βe·Dm²/(Jt·V0)) = 70.7 rad/s
    70.7
    """

    actuator: Actuator
    load: MassLoad
    fluid: Fluid
    pump_displacement: float
    pump_speed: float
    controller_gain: float
    controller_bandwidth: float
    pump_leakage: float = 0.0
    motor_setting: float = 1.0
    replenishing_pressure: float = 2e6
    relief_pressure: float = 35e6
    replenishing_conductance: float = 1e-6
    check_valve_conductance: float = 1e-8
    shuttle_opening: float = 5e5
    switch_width: float = 1e4

    state_names = ("position", "velocity", "pressure_a", "pressure_b", "displacement_setting")
    input_names = ("current", "load_force")
    output_names = ("position", "velocity", "acceleration", "pressure_a", "pressure_b", "load_pressure")

    def __post_init__(self) -> None:
        owner = type(self).__name__
        if not isinstance(self.actuator, (RotaryActuator, SymmetricCylinder)):
            raise TypeError(f"{owner}.actuator must be a RotaryActuator or SymmetricCylinder, not "
                            f"{type(self.actuator).__name__} (an asymmetric cylinder needs flow compensation, §5.5)")
        require_positive(owner, "pump_displacement", self.pump_displacement, "m^3/rad")
        require_positive(owner, "pump_speed", self.pump_speed, "rad/s")
        require_positive(owner, "controller_gain", self.controller_gain, "1/A")
        require_positive(owner, "controller_bandwidth", self.controller_bandwidth, "rad/s")
        require_non_negative(owner, "pump_leakage", self.pump_leakage, "m^5/(N*s)")
        require_in_range(owner, "motor_setting", self.motor_setting, 0.0, 1.0, "(εm)", open_low=True)
        if isinstance(self.actuator, Cylinder) and self.motor_setting != 1.0:
            raise ParameterError("motor_setting", self.motor_setting, "1 for a cylinder (fixed area)", owner)
        require_positive(owner, "replenishing_pressure", self.replenishing_pressure, "Pa")
        require_in_range(owner, "relief_pressure", self.relief_pressure, self.replenishing_pressure, math.inf,
                         "Pa", open_low=True, open_high=True)
        require_positive(owner, "replenishing_conductance", self.replenishing_conductance, "m^5/(N*s)")
        require_positive(owner, "check_valve_conductance", self.check_valve_conductance, "m^5/(N*s)")
        require_non_negative(owner, "shuttle_opening", self.shuttle_opening, "Pa")
        require_positive(owner, "switch_width", self.switch_width, "Pa")

    # -- parameters of the book's linear model ---------------------------------------------------
    @property
    def displacement(self) -> float:
        """Effective actuator displacement εm·Dm (m³/rad) or Ap (m²)."""
        return self.motor_setting * self.actuator.displacements[0]

    @property
    def total_leakage(self) -> float:
        """Ct = Ctp + Ctm (5-10) with Ctm = Cip + Cep of the actuator, m⁵/(N·s)."""
        return self.pump_leakage + self.actuator.internal_leakage + self.actuator.external_leakage

    @property
    def pump_flow_gain(self) -> float:
        """Steady flow per ampere Kps·Dp·ωp, m³/(s·A) (the flow source of 5-13)."""
        return self.controller_gain * self.pump_displacement * self.pump_speed

    # -- naming and scaling ----------------------------------------------------------------------
    @property
    def state_scale(self) -> np.ndarray:
        low, high = self.actuator.position_range
        position = (high - low) / 2 if math.isfinite(high - low) else 1.0
        velocity = self.pump_displacement * self.pump_speed / self.displacement
        return np.array([position, velocity, self.relief_pressure, self.relief_pressure, 1.0])

    @property
    def input_scale(self) -> np.ndarray:
        return np.array([1.0 / self.controller_gain, self.relief_pressure * self.displacement])

    # -- the single nonlinear source ---------------------------------------------------------------
    def _acceleration(self, velocity, pressure_a, pressure_b, load_force):
        torque = self.displacement * (pressure_a - pressure_b) - self.load.friction_force(velocity) - load_force
        return torque / self.load.mass

    def _replenishing_flow(self, pressure, other):
        """Flow from the boost circuit into a line at ``pressure`` (other line at ``other``), m³/s."""
        width, deficit = self.switch_width, self.replenishing_pressure - pressure
        shuttle = smooth.step(other - pressure - self.shuttle_opening, width)
        check = self.check_valve_conductance * smooth.step(deficit, width)
        return (self.replenishing_conductance * shuttle + check) * deficit

    def ode(self, x, u) -> list:
        position, velocity, pressure_a, pressure_b, setting = x
        volume_a, volume_b = self.actuator.chamber_volumes(position)
        leak_a, leak_b = self.actuator.leakage_flows(pressure_a, pressure_b)
        pump = setting * self.pump_displacement * self.pump_speed - self.pump_leakage * (pressure_a - pressure_b)
        motor = self.displacement * velocity
        boost_a = self._replenishing_flow(pressure_a, pressure_b)
        boost_b = self._replenishing_flow(pressure_b, pressure_a)
        beta = self.fluid.bulk_modulus
        return [
            velocity,
            self._acceleration(velocity, pressure_a, pressure_b, u[1]),
            beta / volume_a * (pump - motor - leak_a + boost_a),
            beta / volume_b * (-pump + motor + leak_b + boost_b),
            self.controller_bandwidth * (self.controller_gain * u[0] - setting),
        ]

    def output(self, x, u) -> list:
        position, velocity, pressure_a, pressure_b, _ = x
        return [position, velocity, self._acceleration(velocity, pressure_a, pressure_b, u[1]), pressure_a,
                pressure_b, pressure_a - pressure_b]

    # -- operating points ----------------------------------------------------------------------------
    def operating_point(self, position: float, load_force: float = 0.0, velocity: float = 0.0) -> OperatingPoint:
        """Steady point at ``position`` moving at ``velocity`` against ``load_force`` (N or N·m).

        Solves for both line pressures, εp and the current. For ``|pL| ≫ shuttle_opening`` the low line
        sits at ``pr``, as §5.3 assumes.

        Raises
        ------
        OperatingPointError
            Position outside the stroke, or a load pressure that would reach the relief setting.
        """
        self.actuator.check_position(position)
        load_pressure = (load_force + self.load.friction_force(velocity)) / self.displacement
        limit = self.relief_pressure - self.replenishing_pressure
        if not abs(load_pressure) < limit:
            raise OperatingPointError(
                "load_force", load_force, f"a load needing |pL| < {limit:g} Pa (relief setting "
                f"{self.relief_pressure:g} Pa); it needs {load_pressure:g} Pa", type(self).__name__)
        high = self.replenishing_pressure + abs(load_pressure)
        pressures = (high, self.replenishing_pressure) if load_pressure >= 0 else (self.replenishing_pressure, high)
        setting = (self.displacement * velocity + self.total_leakage * load_pressure) / (
            self.pump_displacement * self.pump_speed)
        guess = {"pressure_a": pressures[0], "pressure_b": pressures[1], "displacement_setting": setting,
                 "current": setting / self.controller_gain}
        fixed = {"position": position, "velocity": velocity, "load_force": load_force}
        return self.steady_state(fixed, guess, residuals=self.state_names[1:])

    def check_operating_point(self, point: OperatingPoint) -> None:
        self.actuator.check_position(float(point.state[0]))

    # -- characteristic quantities --------------------------------------------------------------------
    def resonance(self, point: OperatingPoint) -> tuple[float, float]:
        """(ωh, δh) of the hydraulic pole pair of the exact linearization at ``point``.

        The displacement-controller pole (decoupled, −ωps) is dropped; the pair nearest
        ``√(βe·D²/(J·V))`` of the high-pressure line is returned (the book's ωh′, δh′ of §5.3).
        """
        a = self.jacobians(point)[0][:4, :4]
        position, _, pressure_a, pressure_b, _ = point.state
        volume = self.actuator.chamber_volumes(position)[0 if pressure_a >= pressure_b else 1]
        guess = math.sqrt(self.fluid.bulk_modulus * self.displacement**2 / (self.load.mass * volume))
        return pole_pair_near(np.linalg.eigvals(a), guess)


__all__ = ["PumpControlledDrive"]
