"""Valve-controlled servo: servo valve + actuator + load, the plant of a position servo.

Nonlinear model (Rydberg §4.1, §4.2 and the standard per-chamber form of ch. 4 §1.1)::

    ẋp = v
    Mt·v̇ = A1·pA − A2·pB − F_f(v) − F_L
    ṗA = βe/V1(xp)·( qA(x̂, pA) − A1·v − q_leak,A )
    ṗB = βe/V2(xp)·(−qB(x̂, pB) + A2·v + q_leak,B )
    x̂ = valve dynamics driven by sat(i/iN)

With a :class:`~workbench.plants.valves.ThreeWayValve` chamber B is held at supply pressure
(differential cylinder, §4.3) and ``pB`` is not a state. The load pressure output is
``pL = pA − α·pB`` (α = A2/A1), i.e. the net hydraulic force over A1; for a symmetric
cylinder that is the book's ``p1 − p2``. The acceleration output (for acceleration feedback, §7.3)
is the right-hand side of the force balance.
"""

from __future__ import annotations

import functools
import math
from dataclasses import dataclass, replace

import casadi as ca
import numpy as np
from scipy.optimize import minimize_scalar

from workbench.errors import OperatingPointError
from workbench.plants.actuators import Actuator
from workbench.plants.base import OperatingPoint, Plant
from workbench.plants.fluid import Fluid
from workbench.plants.loads import MassLoad
from workbench.plants.modes import pole_pair_near
from workbench.plants.validation import require_in_range, require_positive
from workbench.plants.valve_dynamics import StaticValve
from workbench.plants.valves import FourWayValve, ServoValve, ThreeWayValve

#: 1000 MPa: far above any hydraulic supply (the highest industrial systems run at about 70 MPa)
MAXIMUM_SUPPLY_PRESSURE = 1e9


@dataclass(frozen=True)
class HydraulicCharacteristics:
    """Characteristic quantities of a valve-controlled actuator at one operating point.

    Attributes
    ----------
    position : float
        Actuator position, m (rad).
    omega_h : float
        Hydraulic resonance frequency, rad/s, from the oscillatory pole pair of the exact
        linearization (valve taken static); equals ωh′ of §4.2 for a symmetric cylinder.
    delta_h : float
        Hydraulic damping ratio of the same pole pair.
    K_h : float
        Hydraulic spring ``βe·(A1²/V1 + A2²/V2)``, N/m (ex. 4.1.1).
    omega_h_spring : float
        ``√(K_h/Mt)``, the textbook resonance without damping corrections, rad/s.
    K_qi : float
        Load-flow gain ``(∂qA/∂i + ∂qB/∂i)/2`` (control-flow gain for a three-way valve), m³/(s·A).
    K_ce : float
        Total flow-pressure coefficient referred to the load pressure: valve ``Kc`` plus
        cylinder leakage ``Cip + Cep/2`` (§4.2), m⁵/(N·s).
    K_pi : float
        ``K_qi/K_ce``, Pa/A.
    """

    position: float
    omega_h: float
    delta_h: float
    K_h: float
    omega_h_spring: float
    K_qi: float
    K_ce: float
    K_pi: float


@dataclass(frozen=True)
class StrokeResonance:
    """Where over the stroke the hydraulic resonance √(K_h/Mt) is lowest (the design worst case, eq. 4-26a)."""

    position: float
    omega_h: float
    K_h: float


@dataclass(frozen=True, kw_only=True)
class ValveControlledServo(Plant):
    """A servo valve driving an actuator and its load, with a position transducer.

    Attributes
    ----------
    valve : FourWayValve or ThreeWayValve
    actuator : SymmetricCylinder, AsymmetricCylinder or RotaryActuator
    load : MassLoad
    fluid : Fluid
    supply_pressure : float
        ps in Pa (tank pressure 0).
    transducer_gain : float
        Position transducer Kf in V/m (V/rad).
    amplifier_gain : float or None
        If given, the first input is the amplifier voltage and ``i = Ksa·u`` (A/V);
        otherwise it is the valve current.

    Examples
    --------
    The Appendix-1 servo at mid-stroke:

    >>> from workbench.plants import FourWayValve, SymmetricCylinder, MassLoad, Fluid
    >>> servo = ValveControlledServo(
    ...     valve=FourWayValve(rated_flow=0.0015, rated_current=0.05, centre_leakage=1.2e-11),
    ...     actuator=SymmetricCylinder(piston_area=0.002, stroke=1.0),
    ...     load=MassLoad(mass=900.0), fluid=Fluid(bulk_modulus=1e9),
    ...     supply_pressure=21e6, transducer_gain=10.0)
    >>> round(servo.characteristics(servo.operating_point(position=0.5)).omega_h, 1)
    94.3
    """

    valve: ServoValve
    actuator: Actuator
    load: MassLoad
    fluid: Fluid
    supply_pressure: float
    transducer_gain: float = 1.0
    amplifier_gain: float | None = None

    def __post_init__(self) -> None:
        owner = type(self).__name__
        require_positive(owner, "supply_pressure", self.supply_pressure, "Pa")
        require_in_range(owner, "supply_pressure", self.supply_pressure, 0.0, MAXIMUM_SUPPLY_PRESSURE, "Pa")
        require_positive(owner, "transducer_gain", self.transducer_gain, "V/m")
        if self.amplifier_gain is not None:
            require_positive(owner, "amplifier_gain", self.amplifier_gain, "A/V")
        if not isinstance(self.valve, (FourWayValve, ThreeWayValve)):
            raise TypeError(f"{owner}.valve must be a FourWayValve or ThreeWayValve, not {type(self.valve).__name__}")

    # -- naming and scaling --------------------------------------------------------------------
    @property
    def three_way(self) -> bool:
        """True when chamber B is held at supply by a three-way valve."""
        return isinstance(self.valve, ThreeWayValve)

    @functools.cached_property
    def state_names(self) -> tuple[str, ...]:
        pressures = ("pressure_a",) if self.three_way else ("pressure_a", "pressure_b")
        return ("position", "velocity") + pressures + self.valve.dynamics.state_names

    @functools.cached_property
    def input_names(self) -> tuple[str, ...]:
        return ("current" if self.amplifier_gain is None else "voltage", "load_force")

    output_names = ("position", "velocity", "acceleration", "pressure_a", "pressure_b", "load_pressure",
                    "feedback_voltage")

    @property
    def state_scale(self) -> np.ndarray:
        low, high = self.actuator.position_range
        position = (high - low) / 2 if math.isfinite(high - low) else 1.0
        velocity = self.valve.rated_flow / self.actuator.displacements[0]
        pressures = [self.supply_pressure] * (1 if self.three_way else 2)
        return np.array([position, velocity, *pressures, *[1.0] * len(self.valve.dynamics.state_names)])

    @property
    def input_scale(self) -> np.ndarray:
        current = self.valve.rated_current / (self.amplifier_gain or 1.0)
        return np.array([current, self.supply_pressure * self.actuator.displacements[0]])

    # -- the single nonlinear source ---------------------------------------------------------------
    def _unpack(self, x):
        position, velocity, pressure_a = x[0], x[1], x[2]
        pressure_b = self.supply_pressure if self.three_way else x[3]
        return position, velocity, pressure_a, pressure_b, list(x[3 if self.three_way else 4:])

    def current(self, u):
        """Valve current from the input vector, A."""
        return u[0] if self.amplifier_gain is None else self.amplifier_gain * u[0]

    def ode(self, x, u) -> list:
        position, velocity, pressure_a, pressure_b, spool_states = self._unpack(x)
        dynamics = self.valve.dynamics
        command = self.valve.spool_command(self.current(u))
        spool = dynamics.spool_position(spool_states, command)
        area_a, area_b = self.actuator.displacements
        volume_a, volume_b = self.actuator.chamber_volumes(position)
        leak_a, leak_b = self.actuator.leakage_flows(pressure_a, pressure_b)
        beta = self.fluid.bulk_modulus
        derivatives = [velocity, self._acceleration(velocity, pressure_a, pressure_b, u[1])]
        if self.three_way:
            q_a = self.valve.control_flow(spool, pressure_a, self.supply_pressure)
            derivatives.append(beta / volume_a * (q_a - area_a * velocity - leak_a))
        else:
            q_a, q_b = self.valve.port_flows(spool, pressure_a, pressure_b, self.supply_pressure)
            derivatives.append(beta / volume_a * (q_a - area_a * velocity - leak_a))
            derivatives.append(beta / volume_b * (-q_b + area_b * velocity + leak_b))
        return derivatives + dynamics.derivatives(spool_states, command)

    def _net_force(self, velocity, pressure_a, pressure_b, load_force):
        """Hydraulic force less friction and load on the piston, N (eq. 4-8)."""
        area_a, area_b = self.actuator.displacements
        return area_a * pressure_a - area_b * pressure_b - self.load.friction_force(velocity) - load_force

    def _acceleration(self, velocity, pressure_a, pressure_b, load_force):
        return self._net_force(velocity, pressure_a, pressure_b, load_force) / self.load.mass

    def equivalent_mass(self, position: float) -> float:
        """Mt at ``position``, kg: the load's mass (a lever load makes it depend on the position)."""
        return self.load.mass

    def output(self, x, u) -> list:
        position, velocity, pressure_a, pressure_b, _ = self._unpack(x)
        ratio = self.actuator.displacements[1] / self.actuator.displacements[0]
        return [position, velocity, self._acceleration(velocity, pressure_a, pressure_b, u[1]), pressure_a,
                pressure_b, pressure_a - ratio * pressure_b, self.transducer_gain * position]

    # -- operating points ----------------------------------------------------------------------------
    @property
    def load_force_range(self) -> tuple[float, float]:
        """Open interval of static load forces the servo can hold: (−A2·ps, A1·ps), N."""
        area_a, area_b = self.actuator.displacements
        if self.three_way:
            return -area_b * self.supply_pressure, (area_a - area_b) * self.supply_pressure
        return -area_b * self.supply_pressure, area_a * self.supply_pressure

    def operating_point(self, position: float, load_force: float = 0.0, velocity: float = 0.0) -> OperatingPoint:
        """Steady operating point at ``position`` holding ``load_force`` (moving at ``velocity``).

        Solves for the chamber pressures, valve current and spool states with the chosen
        position, velocity and load force fixed (Newton in scaled variables).

        Raises
        ------
        OperatingPointError
            Position outside the stroke or leaving a chamber empty, or a load force whose load
            pressure would reach the supply pressure.
        """
        owner = type(self).__name__
        self.actuator.check_position(position)
        low, high = self.load_force_range
        if not low < load_force < high:
            raise OperatingPointError(
                "load_force", load_force,
                f"in ({low:g}, {high:g}) N: beyond that the load pressure reaches the supply pressure "
                f"{self.supply_pressure:g} Pa", owner)
        area_a, area_b = self.actuator.displacements
        ratio = area_b / area_a
        if self.three_way:
            guess = {"pressure_a": (load_force + area_b * self.supply_pressure) / area_a}
        else:
            pressure_b = (self.supply_pressure - load_force / area_a) / (1 + ratio)
            guess = {"pressure_a": self.supply_pressure - pressure_b, "pressure_b": pressure_b}
        guess[self.input_names[0]] = 0.0
        guess.update({name: 0.0 for name in self.valve.dynamics.state_names})
        fixed = {"position": position, "velocity": velocity, "load_force": load_force}
        residuals = [name for name in self.state_names if name != "position"]
        return self.steady_state(fixed, guess, residuals)

    def check_operating_point(self, point: OperatingPoint) -> None:
        self.actuator.check_position(float(point.state[0]))

    # -- characteristic quantities -------------------------------------------------------------------------
    def hydraulic_spring(self, position: float) -> float:
        """K_h = βe·(A1²/V1 + A2²/V2) at ``position`` (A2 term absent for a three-way valve), N/m."""
        self.actuator.check_position(position)
        area_a, area_b = self.actuator.displacements
        volume_a, volume_b = self.actuator.chamber_volumes(position)
        spring = area_a**2 / volume_a + (0.0 if self.three_way else area_b**2 / volume_b)
        return self.fluid.bulk_modulus * spring

    def minimum_resonance(self) -> StrokeResonance:
        """Lowest √(K_h/Mt) over the stroke and where it lies (Rydberg eq. 4-26a, ex. 4.1.1; Mt from
        :meth:`equivalent_mass`)."""
        low, high = self.actuator.position_range
        if not math.isfinite(high - low):
            centre = 0.0 if not math.isfinite(low + high) else (low + high) / 2
            spring = self.hydraulic_spring(centre)
            return StrokeResonance(centre, math.sqrt(spring / self.equivalent_mass(centre)), spring)
        margin = 1e-9 * (high - low)
        result = minimize_scalar(lambda x: self.hydraulic_spring(x) / self.equivalent_mass(x),
                                 bounds=(low + margin, high - margin), method="bounded",
                                 options={"xatol": 1e-10 * (high - low)})
        position = float(result.x)
        return StrokeResonance(position, math.sqrt(result.fun), self.hydraulic_spring(position))

    def load_coefficients(self, point: OperatingPoint) -> tuple[float, float]:
        """(K_qi, K_ce) referred to the load flow and load pressure at ``point`` (exact derivatives)."""
        _, _, pressure_a0, pressure_b0, _ = self._unpack(point.state)
        i, pa, pb = ca.SX.sym("i"), ca.SX.sym("pa"), ca.SX.sym("pb")
        spool = self.valve.spool_command(i)
        leak = self.actuator.internal_leakage
        if self.three_way:
            q = self.valve.control_flow(spool, pa, self.supply_pressure)
            terms = [ca.gradient(q, i), -ca.gradient(q, pa), 0.0]
            share = [1.0, 1.0]
            extra = leak + self.actuator.external_leakage
        else:
            q_a, q_b = self.valve.port_flows(spool, pa, pb, self.supply_pressure)
            terms = [(ca.gradient(q_a, i) + ca.gradient(q_b, i)) / 2, -ca.gradient(q_a, pa), ca.gradient(q_b, pb)]
            share = [0.25, 0.25]
            extra = leak + self.actuator.external_leakage / 2
        values = ca.Function("k", [i, pa, pb], [ca.vertcat(*terms)])(
            float(self.current(point.input)), pressure_a0, pressure_b0)
        k_qi, k_ca, k_cb = (float(v) for v in np.asarray(values).ravel())
        return k_qi, share[0] * k_ca + share[1] * k_cb + extra

    def characteristics(self, point: OperatingPoint) -> HydraulicCharacteristics:
        """ωh, δh, K_h, K_qi, K_ce and K_pi at ``point`` (see :class:`HydraulicCharacteristics`)."""
        position = float(point.state[0])
        spring = self.hydraulic_spring(position)
        omega_spring = math.sqrt(spring / self.equivalent_mass(position))
        omega_h, delta_h = self._resonant_pair(point, omega_spring)
        k_qi, k_ce = self.load_coefficients(point)
        return HydraulicCharacteristics(
            position=position, omega_h=omega_h, delta_h=delta_h, K_h=spring, omega_h_spring=omega_spring,
            K_qi=k_qi, K_ce=k_ce, K_pi=k_qi / k_ce if k_ce > 0 else math.inf,
        )

    def _resonant_pair(self, point: OperatingPoint, omega_spring: float) -> tuple[float, float]:
        """ωh and δh of the hydraulic pole pair: the pair of poles (valve static) nearest √(K_h/Mt)."""
        static = replace(self, valve=replace(self.valve, dynamics=StaticValve()))
        reduced = OperatingPoint(point.state[:len(static.state_names)], point.input)
        try:
            return pole_pair_near(np.linalg.eigvals(static.jacobians(reduced)[0]), omega_spring)
        except ValueError as error:
            raise OperatingPointError("operating_point", float(point.state[0]), "a point with a hydraulic pole pair",
                                      type(self).__name__) from error
