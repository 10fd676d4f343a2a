"""Valve-controlled servo with a compliant load: springs at the connectors and two-mass loads.

Rydberg §4.5 (rydberg_ch4-5.md §1.7) and §6.2 a–c (rydberg_ch6-7.md §2.2.4–2.2.7). The valve,
the actuator chambers and the fluid are those of :class:`~workbench.plants.servo.ValveControlledServo`
(reused by composition: :attr:`CompliantServo.rigid`); only the mechanics differ. ``xp`` is
always the piston displacement *relative to the cylinder body* (the motor shaft angle θ1), the
quantity that sweeps the chamber volumes::

    ṗA, ṗB, spool = the rigid servo's chamber and valve equations at (xp, ẋp)       (§4.1)
    F = A1·pA − A2·pB                                                               (hydraulic force)

with one of three load descriptions:

* :class:`SeriesSprings` (§4.5, Figs 4-14/4-15): rear mounting K1 and piston rod KL in series
  with the load mass Mt, piston and cylinder body massless, so ``xp = xL + F/Km``,
  ``1/Km = 1/K1 + 1/KL``. The piston velocity is algebraic: the chamber equations are affine in
  ẋp, ``Ḟ = Ḟ0 − Kh·ẋp``, hence ``ẋp = (ẋL + Ḟ0/Km)/(1 + Kh/Km)`` exactly.
  ``Mt·ẍL = F − F_f(ẋL) − F_L``.
* :class:`FlexibleCoupling` (§6.2 a, eqs 6-9/6-10; §6.2 c for a motor): M1 (J1) on the piston,
  M2 (J2) coupled by KL, BL; ``M1·ẍp = F − F_f1(ẋp) − Fc``, ``M2·ẍL = Fc − F_f2(ẋL) − F_L``,
  ``Fc = KL·(xp − xL) + BL·(ẋp − ẋL)``.
* :class:`FlexibleMounting` (§6.2 b, Fig 6-13): cylinder body M1 on the rear-flange spring K1 and
  damper B1, rigid load M2 on the rod; ``M2·ẍL = F − F_f(ẋp) − F_L``,
  ``M1·ẍb = −F + F_f(ẋp) − K1·xb − B1·ẋb`` with the friction acting between piston and body and
  ``xL = xb + xp``.

Outputs (same names as the rigid servo, plus the load's): ``position`` = xp, ``velocity`` = ẋp,
``acceleration`` = ẍp (§4.5: the load acceleration ẍL, the piston being massless),
``load_position``, ``load_velocity``, ``load_acceleration`` (absolute, of the body the load force
acts on), ``pressure_a``, ``pressure_b``, ``load_pressure``, ``feedback_voltage`` = Kf·xp.
"""

from __future__ import annotations

import functools
import math
from dataclasses import dataclass

import control
import numpy as np
import scipy.linalg

from workbench.plants.actuators import Actuator
from workbench.plants.base import OperatingPoint, Plant
from workbench.plants.fluid import Fluid
from workbench.plants.loads import MassLoad
from workbench.plants.servo import ValveControlledServo
from workbench.plants.validation import require_non_negative, require_positive
from workbench.plants.valves import ServoValve


@dataclass(frozen=True)
class Mode:
    """A pole or zero pair ``s² + 2·delta·omega·s + omega²`` (omega in rad/s, delta dimensionless)."""

    omega: float
    delta: float


@dataclass(frozen=True)
class CompliantResonances:
    """The book's closed-form frequencies of a compliant servo (rad/s; damping ratios dimensionless).

    Attributes
    ----------
    omega_h, delta_h : float
        Rigid-equivalent hydraulic mode ``√(Kh/M)``, ``Kce·√(Kh·M)/(2A²)`` with ``M`` the
        low-frequency mass (eqs 6-7, 6-15, 6-20).
    omega_h_prime, delta_h_prime : float
        §4.5 (Fig 4-16): ``√(Ke/Mt)``, ``Kce·√(Ke·Mt)/(2A²)``; two masses: the stiff-hydraulics
        mode ``ωh·√(1 + M2/M1)``, ``δh/√(1 + M2/M1)`` (eqs 6-17, 6-21).
    omega_a, delta_a : float
        Anti-resonance of the structure (eqs 6-13, 6-19, 6-22*); ωL, δL of §4.5.1.
    omega_1, delta_1 : float
        Fundamental structural mode; ``inf`` and 0 for series springs (massless: no structural pole).
    """

    omega_h: float
    delta_h: float
    omega_h_prime: float
    delta_h_prime: float
    omega_a: float
    delta_a: float
    omega_1: float
    delta_1: float

    def characteristic_polynomial(self) -> np.ndarray:
        """``(s²/ωh² + 2δh s/ωh)(s²/ω1² + 2δ1 s/ω1 + 1) + (s²/ωa² + 2δa s/ωa + 1)``, highest power first.

        The denominator of (6-14)/(6-20)/(6-22*) and of §4.5's Xp/Xv; exact for a symmetric actuator
        at mid-stroke, static valve, no piston friction (and, for series springs, no load friction).
        """
        structure = [1 / self.omega_1**2, 2 * self.delta_1 / self.omega_1, 1.0]
        hydraulics = [1 / self.omega_h**2, 2 * self.delta_h / self.omega_h, 0.0]
        node = [1 / self.omega_a**2, 2 * self.delta_a / self.omega_a, 1.0]
        return np.trim_zeros(np.polyadd(np.polymul(hydraulics, structure), node), "f")


def _hydraulic_mode(spring: float, flow_pressure: float, area: float, mass: float) -> tuple[float, float]:
    """``(√(K/M), Kce·√(K·M)/(2A²))`` — eqs 6-7/6-15 written with the spring K instead of 4βeA²/Vt."""
    return math.sqrt(spring / mass), flow_pressure * math.sqrt(spring * mass) / (2 * area**2)


def _two_mass(omega_h, delta_h, ratio, omega_a, delta_a, omega_1, delta_1) -> CompliantResonances:
    """Resonances with the stiff-hydraulics mode ``ωh·√(1 + M2/M1)``, ``δh/√(1 + M2/M1)`` of (6-17)/(6-21);
    ``ratio = M2/M1``."""
    root = math.sqrt(1 + ratio)
    return CompliantResonances(omega_h, delta_h, omega_h * root, delta_h / root, omega_a, delta_a, omega_1, delta_1)


@dataclass(frozen=True, kw_only=True)
class SeriesSprings:
    """Rear-mounting spring K1 and piston-rod spring KL in series with the load mass (Rydberg §4.5).

    Piston and cylinder body are massless; ``load`` carries the load-side friction (δL of §4.5.1).

    Attributes
    ----------
    load : MassLoad
        Mt in kg with its friction to the frame; the load force acts on it.
    mounting_stiffness : float
        K1, N/m (> 0).
    rod_stiffness : float
        KL, N/m (> 0).
    """

    load: MassLoad
    mounting_stiffness: float
    rod_stiffness: float

    state_names = ("position", "load_velocity")

    def __post_init__(self) -> None:
        require_positive("SeriesSprings", "mounting_stiffness", self.mounting_stiffness, "N/m")
        require_positive("SeriesSprings", "rod_stiffness", self.rod_stiffness, "N/m")

    @property
    def mass(self) -> float:
        """Mass the hydraulic spring sees at low frequency: Mt, kg."""
        return self.load.mass

    @property
    def series_stiffness(self) -> float:
        """Km = K1·KL/(K1 + KL), N/m."""
        return self.mounting_stiffness * self.rod_stiffness / (self.mounting_stiffness + self.rod_stiffness)

    def effective_stiffness(self, hydraulic_spring: float) -> float:
        """Ke with ``1/Ke = 1/Kh + 1/K1 + 1/KL`` (Fig 4-16), N/m."""
        return 1 / (1 / hydraulic_spring + 1 / self.series_stiffness)

    def resonances(self, hydraulic_spring: float, flow_pressure: float, area: float) -> CompliantResonances:
        """Fig 4-16 and §4.5.1: ωh′, δh′ from Ke; ``ωL = √(Km/Mt)``, ``δL = BL/(2√(Km·Mt))``."""
        stiffness, mass = self.series_stiffness, self.mass
        omega_h, delta_h = _hydraulic_mode(hydraulic_spring, flow_pressure, area, mass)
        prime = _hydraulic_mode(self.effective_stiffness(hydraulic_spring), flow_pressure, area, mass)
        omega_l = math.sqrt(stiffness / mass)
        delta_l = self.load.viscous_damping / (2 * math.sqrt(stiffness * mass))
        return CompliantResonances(omega_h, delta_h, *prime, omega_l, delta_l, math.inf, 0.0)

    def static_states(self, position: float, load_force: float) -> list[float]:
        """Mechanical states at rest holding ``load_force`` (the load sits F_L/Km behind the piston)."""
        return [position, 0.0]

    def piston_velocity(self, states, force_rate):
        """ẋp = (ẋL + Ḟ0/Km)/(1 + Kh/Km), with ``force_rate(v)`` the hydraulic force rate at piston velocity v."""
        rest = force_rate(0.0)
        spring = rest - force_rate(1.0)  # Kh: the force rate falls by Kh per unit piston velocity
        return (states[1] + rest / self.series_stiffness) / (1 + spring / self.series_stiffness)

    def motion(self, states, velocity, force, load_force) -> tuple[list, list]:
        """State derivatives and (velocity, acceleration, load position, load velocity, load acceleration)."""
        acceleration = (force - self.load.friction_force(states[1]) - load_force) / self.load.mass
        load_position = states[0] - force / self.series_stiffness
        return [velocity, acceleration], [velocity, acceleration, load_position, states[1], acceleration]


@dataclass(frozen=True, kw_only=True)
class FlexibleCoupling:
    """Two masses on the piston rod with a flexible coupling (§6.2 a), or two inertias on a motor shaft (§6.2 c).

    For a rotary actuator read kg·m², N·m/rad, N·m·s/rad and N·m.

    Attributes
    ----------
    drive : MassLoad
        M1 (J1) fixed to the piston (motor shaft), with the piston (motor) friction.
    load : MassLoad
        M2 (J2) with its friction to the frame; the load force (torque TL) acts on it.
    stiffness : float
        KL, N/m (N·m/rad) (> 0).
    damping : float
        BL, N·s/m (N·m·s/rad) (≥ 0).
    """

    drive: MassLoad
    load: MassLoad
    stiffness: float
    damping: float = 0.0

    state_names = ("position", "velocity", "load_position", "load_velocity")

    def __post_init__(self) -> None:
        require_positive("FlexibleCoupling", "stiffness", self.stiffness, "N/m")
        require_non_negative("FlexibleCoupling", "damping", self.damping, "N*s/m")

    @property
    def mass(self) -> float:
        """Mass the hydraulic spring sees at low frequency: M1 + M2, kg (eq. 6-15)."""
        return self.drive.mass + self.load.mass

    def resonances(self, hydraulic_spring: float, flow_pressure: float, area: float) -> CompliantResonances:
        """Eqs (6-13), (6-15), (6-17) and (6-22*)."""
        ratio = self.load.mass / self.drive.mass
        omega_a = math.sqrt(self.stiffness / self.load.mass)
        delta_a = self.damping / (2 * math.sqrt(self.stiffness * self.load.mass))
        root = math.sqrt(1 + ratio)
        mode = _hydraulic_mode(hydraulic_spring, flow_pressure, area, self.mass)
        return _two_mass(*mode, ratio, omega_a, delta_a, omega_a * root, delta_a * root)

    def static_states(self, position: float, load_force: float) -> list[float]:
        """Mechanical states at rest holding ``load_force``: the coupling is stretched by F_L/KL."""
        return [position, 0.0, position - load_force / self.stiffness, 0.0]

    def piston_velocity(self, states, force_rate):
        """The piston velocity is a state."""
        return states[1]

    def motion(self, states, velocity, force, load_force) -> tuple[list, list]:
        """State derivatives (6-9)/(6-10) and (velocity, acceleration, load position, velocity, acceleration)."""
        position, _, load_position, load_velocity = states
        coupling = self.stiffness * (position - load_position) + self.damping * (velocity - load_velocity)
        acceleration = (force - self.drive.friction_force(velocity) - coupling) / self.drive.mass
        load_acceleration = (coupling - self.load.friction_force(load_velocity) - load_force) / self.load.mass
        return ([velocity, acceleration, load_velocity, load_acceleration],
                [velocity, acceleration, load_position, load_velocity, load_acceleration])


@dataclass(frozen=True, kw_only=True)
class FlexibleMounting:
    """Two-mass system with a flexible rear mounting (§6.2 b, Fig 6-13).

    Attributes
    ----------
    body_mass : float
        M1, the cylinder body, kg (> 0).
    stiffness : float
        K1 of the rear flange, N/m (> 0) (the captions of Figs 6-14 to 6-16 call it "KL").
    damping : float
        B1 of the rear flange, N·s/m (≥ 0).
    load : MassLoad
        M2, rigid on the piston rod; its friction acts between piston and body (seal friction
        Bp) and the load force acts on it.
    """

    body_mass: float
    stiffness: float
    load: MassLoad
    damping: float = 0.0

    state_names = ("position", "velocity", "body_position", "body_velocity")

    def __post_init__(self) -> None:
        require_positive("FlexibleMounting", "body_mass", self.body_mass, "kg")
        require_positive("FlexibleMounting", "stiffness", self.stiffness, "N/m")
        require_non_negative("FlexibleMounting", "damping", self.damping, "N*s/m")

    @property
    def mass(self) -> float:
        """Mass the hydraulic spring sees at low frequency: M2, kg (eq. 6-20)."""
        return self.load.mass

    def resonances(self, hydraulic_spring: float, flow_pressure: float, area: float) -> CompliantResonances:
        """Eqs (6-19), (6-20) and (6-21)."""
        total = self.body_mass + self.load.mass
        omega_a = math.sqrt(self.stiffness / total)
        delta_a = self.damping / (2 * math.sqrt(self.stiffness * total))
        omega_1 = math.sqrt(self.stiffness / self.body_mass)
        delta_1 = self.damping / (2 * math.sqrt(self.stiffness * self.body_mass))
        mode = _hydraulic_mode(hydraulic_spring, flow_pressure, area, self.mass)
        return _two_mass(*mode, self.load.mass / self.body_mass, omega_a, delta_a, omega_1, delta_1)

    def static_states(self, position: float, load_force: float) -> list[float]:
        """Mechanical states at rest holding ``load_force``: the body is pushed back by F_L/K1."""
        return [position, 0.0, -load_force / self.stiffness, 0.0]

    def piston_velocity(self, states, force_rate):
        """The piston velocity relative to the body is a state."""
        return states[1]

    def motion(self, states, velocity, force, load_force) -> tuple[list, list]:
        """State derivatives and (relative velocity, acceleration; absolute load position, velocity, acceleration)."""
        position, _, body_position, body_velocity = states
        seal = self.load.friction_force(velocity)
        load_acceleration = (force - seal - load_force) / self.load.mass
        body_acceleration = (seal - force - self.stiffness * body_position - self.damping * body_velocity) \
            / self.body_mass
        acceleration = load_acceleration - body_acceleration
        return ([velocity, acceleration, body_velocity, body_acceleration],
                [velocity, acceleration, body_position + position, body_velocity + velocity, load_acceleration])


CompliantLoad = SeriesSprings | FlexibleCoupling | FlexibleMounting


@dataclass(frozen=True, kw_only=True)
class CompliantServo(Plant):
    """A servo valve driving an actuator whose load is compliant (Rydberg §4.5, §6.2 a–c).

    A load description gives ``state_names`` (``position`` first), the low-frequency ``mass``,
    ``resonances(Kh, Kce, A1)``, ``static_states``, ``piston_velocity`` and ``motion``; the
    piston-side states come first, then the rigid servo's pressures and spool states.

    Attributes
    ----------
    valve : FourWayValve or ThreeWayValve
    actuator : SymmetricCylinder, AsymmetricCylinder or RotaryActuator
    load : SeriesSprings, FlexibleCoupling or FlexibleMounting
    fluid : Fluid
    supply_pressure : float
        ps in Pa (tank pressure 0).
    transducer_gain : float
        Kf of the piston-position transducer, V/m (V/rad).

    Examples
    --------
    Two equal masses on a flexible rod (§6.2 a): the anti-resonance of the piston position is
    √(KL/M2) (eq. 6-13):

    >>> from workbench.plants import FourWayValve, SymmetricCylinder, MassLoad, Fluid
    >>> servo = CompliantServo(
    ...     valve=FourWayValve(rated_flow=0.0015, rated_current=0.05, centre_leakage=1e-11),
    ...     actuator=SymmetricCylinder(piston_area=0.002, stroke=0.5), fluid=Fluid(bulk_modulus=1e9),
    ...     load=FlexibleCoupling(drive=MassLoad(mass=500.0), load=MassLoad(mass=500.0), stiffness=2e7),
    ...     supply_pressure=21e6)
    >>> point = servo.operating_point(position=0.25)
    >>> round(servo.anti_resonances(point)[0].omega, 1), round(math.sqrt(2e7 / 500.0), 1)
    (200.0, 200.0)
    """

    valve: ServoValve
    actuator: Actuator
    load: CompliantLoad
    fluid: Fluid
    supply_pressure: float
    transducer_gain: float = 1.0

    input_names = ("current", "load_force")
    output_names = ("position", "velocity", "acceleration", "load_position", "load_velocity", "load_acceleration",
                    "pressure_a", "pressure_b", "load_pressure", "feedback_voltage")

    def __post_init__(self) -> None:
        if not isinstance(self.load, (SeriesSprings, FlexibleCoupling, FlexibleMounting)):
            raise TypeError(f"CompliantServo.load must be SeriesSprings, FlexibleCoupling or FlexibleMounting, "
                            f"not {type(self.load).__name__}")
        _ = self.rigid  # building the rigid servo validates valve, actuator, supply pressure and gain

    @functools.cached_property
    def rigid(self) -> ValveControlledServo:
        """The same servo with the compliance made rigid: its load is the low-frequency mass ``load.mass``
        (no friction). Its chamber and valve equations are the ones this plant integrates."""
        return ValveControlledServo(valve=self.valve, actuator=self.actuator, load=MassLoad(mass=self.load.mass),
                                    fluid=self.fluid, supply_pressure=self.supply_pressure,
                                    transducer_gain=self.transducer_gain)

    @functools.cached_property
    def state_names(self) -> tuple[str, ...]:
        return self.load.state_names + self.rigid.state_names[2:]

    @property
    def state_scale(self) -> np.ndarray:
        position, velocity, *hydraulics = self.rigid.state_scale
        mechanics = [velocity if name.endswith("velocity") else position for name in self.load.state_names]
        return np.array(mechanics + hydraulics)

    @property
    def input_scale(self) -> np.ndarray:
        return self.rigid.input_scale

    # -- the single nonlinear source ---------------------------------------------------------------
    def _evaluate(self, x, u):
        """(state derivatives, outputs) from the load mechanics and the rigid servo's hydraulics."""
        m = len(self.load.state_names)
        mechanics, hydraulics = list(x[:m]), list(x[m:])
        position = mechanics[0]

        def force_rate(velocity):  # Ḟ = F(p + ṗ) − F(p) at piston velocity ``velocity`` (F is affine in p)
            rates = self.rigid.ode([position, velocity, *hydraulics], u)[2:]
            shifted = [position, 0.0, *(h + r for h, r in zip(hydraulics, rates))]
            return self._force(self.rigid.output(shifted, u)) - self._force(self.rigid.output(
                [position, 0.0, *hydraulics], u))

        velocity = self.load.piston_velocity(mechanics, force_rate)
        rigid_state = [position, velocity, *hydraulics]
        rigid_outputs = self.rigid.output(rigid_state, u)
        rates, motion = self.load.motion(mechanics, velocity, self._force(rigid_outputs), u[1])
        pressures = [rigid_outputs[k] for k in self._pressure_outputs]
        return (rates + self.rigid.ode(rigid_state, u)[2:],
                [position, *motion, *pressures, self.transducer_gain * position])

    def _force(self, rigid_outputs):
        """Net hydraulic force A1·pA − A2·pB, N: A1 times the rigid servo's load pressure pA − (A2/A1)·pB."""
        return self.actuator.displacements[0] * rigid_outputs[self._pressure_outputs[-1]]

    @functools.cached_property
    def _pressure_outputs(self) -> tuple[int, ...]:
        """Indices of ``pressure_a``, ``pressure_b`` and ``load_pressure`` among the rigid servo's outputs."""
        return tuple(self.rigid.output_names.index(name) for name in self.output_names[6:9])

    def ode(self, x, u) -> list:
        return self._evaluate(x, u)[0]

    def output(self, x, u) -> list:
        return self._evaluate(x, u)[1]

    # -- operating points ----------------------------------------------------------------------------
    def operating_point(self, position: float, load_force: float = 0.0) -> OperatingPoint:
        """Point at rest at piston position ``position`` (m or rad) holding ``load_force`` (N or N·m).

        At rest the hydraulics carry the load force as in the rigid servo, so pressures, current
        and spool states are :meth:`ValveControlledServo.operating_point`'s; the springs take
        their static deflections.

        Raises
        ------
        OperatingPointError
            As :meth:`ValveControlledServo.operating_point`.
        """
        rigid = self.rigid.operating_point(position=position, load_force=load_force)
        mechanics = self.load.static_states(position, load_force)
        return OperatingPoint(state=np.array(mechanics + list(rigid.state[2:])), input=rigid.input)

    def check_operating_point(self, point: OperatingPoint) -> None:
        self.actuator.check_position(float(point.state[0]))

    # -- characteristic quantities ------------------------------------------------------------------
    def hydraulic_spring(self, position: float) -> float:
        """Kh = βe·(A1²/V1 + A2²/V2) at piston position ``position``, N/m (of :attr:`rigid`)."""
        return self.rigid.hydraulic_spring(position)

    def rigid_point(self, point: OperatingPoint) -> OperatingPoint:
        """``point`` as a point of :attr:`rigid` (piston position and velocity, pressures, spool)."""
        outputs = self.outputs(point.state, point.input)
        m = len(self.load.state_names)
        return OperatingPoint(state=np.array([outputs[0], outputs[1], *point.state[m:]]), input=point.input)

    def load_coefficients(self, point: OperatingPoint) -> tuple[float, float]:
        """(K_qi, K_ce) at ``point``, m³/(s·A) and m⁵/(N·s), as :meth:`ValveControlledServo.load_coefficients`."""
        return self.rigid.load_coefficients(self.rigid_point(point))

    def resonances(self, point: OperatingPoint) -> CompliantResonances:
        """The closed forms of §4.5 / §6.2 with Kh, Kce and A1 of the model at ``point``."""
        _, k_ce = self.load_coefficients(point)
        spring = self.hydraulic_spring(float(point.state[0]))
        return self.load.resonances(spring, k_ce, self.actuator.displacements[0])

    def modes(self, point: OperatingPoint) -> tuple[Mode, ...]:
        """Oscillatory pole pairs of the exact linearization at ``point``, by frequency."""
        return oscillatory(np.linalg.eigvals(self.jacobians(point)[0]))

    def anti_resonances(self, point: OperatingPoint, output: str = "position") -> tuple[Mode, ...]:
        """Oscillatory transmission zeros of ``output``/current of the exact linearization, by frequency."""
        return oscillatory(transmission_zeros(self.linearize(point), output, "current", self.state_scale))


def oscillatory(roots: np.ndarray) -> tuple[Mode, ...]:
    """The complex-conjugate pairs among ``roots`` (one per pair, upper half-plane) as modes, by frequency.

    Roots below 1e-6 of the largest magnitude count as the origin (a double zero there splits numerically).
    """
    roots = np.asarray(roots, dtype=complex)
    origin = 1e-6 * np.abs(roots).max(initial=0.0)
    upper = [r for r in roots if r.imag > 1e-9 * abs(r) and abs(r) > origin]
    return tuple(sorted((Mode(float(abs(r)), float(-r.real / abs(r))) for r in upper), key=lambda mode: mode.omega))


def transmission_zeros(system: control.StateSpace, output: str, input: str, state_scale: np.ndarray) -> np.ndarray:
    """Finite invariant zeros of one channel of a named system: eigenvalues of the Rosenbrock pencil,
    states scaled by ``state_scale`` first so pressures (~1e7) and positions (~1e-2) are commensurate."""
    i, o = list(system.input_labels).index(input), list(system.output_labels).index(output)
    a = system.A * state_scale[None, :] / state_scale[:, None]
    b, c, d = system.B[:, [i]] / state_scale[:, None], system.C[[o], :] * state_scale[None, :], system.D[[o], [i]]
    pencil = np.block([[a, b], [c, d.reshape(1, 1)]])
    identity = np.zeros_like(pencil)
    identity[:a.shape[0], :a.shape[0]] = np.eye(a.shape[0])
    zeros = scipy.linalg.eigvals(pencil, identity)
    return zeros[np.isfinite(zeros)]


def load_feedback(system: control.StateSpace) -> control.StateSpace:
    """The linearized plant with the load position fed back as ``position`` (Xp → XL feedback, §4.5.1);
    the piston position is renamed ``piston_position``. Velocity and acceleration stay the piston's."""
    names = {"position": "piston_position", "load_position": "position"}
    return control.ss(system.A, system.B, system.C, system.D, inputs=list(system.input_labels),
                      outputs=[names.get(name, name) for name in system.output_labels],
                      states=list(system.state_labels))


__all__ = ["CompliantLoad", "CompliantResonances", "CompliantServo", "FlexibleCoupling", "FlexibleMounting", "Mode",
           "SeriesSprings", "load_feedback", "oscillatory", "transmission_zeros"]
