"""The double-vane rotary actuator servo of the rotary vane paper (Reddy), and its scaled three-state model.

Source: digest ``rotary_vane_paper.md`` §1 (the paper's equations are mostly illegible; the digest
rebuilds them after Heintze et al. and Merritt). The nonlinear model, eqs. (2)–(7)::

    Q_1 = c_v·i·√(P_s − P_1),  Q_2 = c_v·i·√P_2            (i ≥ 0; critical-centre four-way valve)
    Ṗ_1 = E/(V_r·θ_1)·( Q_1 − Q_lv − V_r·θ̇_a)               (4)
    Ṗ_2 = E/(V_r·θ_2)·(−Q_2 + Q_lv + V_r·θ̇_a)               (5)
    Q_lv = R_v·(P_1 − P_2)                                    (§1.3, laminar, across the vane)
    J_a·θ̈_a = V_r·(P_1 − P_2) − w·θ̇_a − T_e                 (6), (7); dry friction neglected

maps one to one onto :class:`~workbench.plants.ValveControlledServo`: a critical-centre
:class:`~workbench.plants.FourWayValve` (``c_v = Ce/i_N``), the :class:`DoubleVaneActuator` below
(the existing :class:`~workbench.plants.RotaryActuator` has constant chamber volumes, the paper's
are ``V_r·θ_j``), a :class:`~workbench.plants.MassLoad` with ``mass = J_a`` and
``viscous_damping = w``, and the oil at its temperature. :class:`RotaryVaneChannel` builds that
servo at any temperature with the laminar leakage ``R_v ∝ 1/µ(T)`` (§1.7).

:class:`ScaledVaneModel` is the paper's scaled linear model (§1.5–§1.6) in closed form; the tests
prove it equal to :func:`load_pressure_linearization`, the exact Jacobian of the servo reduced to
(θ_a, θ̇_a, P_L).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, replace

import control
import numpy as np

from workbench.errors import ParameterError
from workbench.plants.actuators import Actuator
from workbench.plants.base import OperatingPoint
from workbench.plants.fluid import Fluid
from workbench.plants.fluid_properties import MIL_PRF_5606H_LIMIT, ViscosityTable, fluid_at
from workbench.plants.loads import MassLoad
from workbench.plants.servo import ValveControlledServo
from workbench.plants.validation import require_in_range, require_non_negative, require_positive
from workbench.plants.valves import FourWayValve

#: "max angle of rotation in double vane actuator is 150 degrees" (digest §2)
MAX_DOUBLE_VANE_ROTATION = math.radians(150.0)


def vane_displacement(outer_diameter: float, shaft_diameter: float, vane_length: float, vanes: int = 2) -> float:
    """Volumetric displacement ``V_r = N·L·(D² − d²)/8`` of a vane actuator, m³/rad (digest §1.8).

    Each vane is a rectangle ``L × (D − d)/2`` at mean radius ``(D + d)/4``, so the torque is
    ``T = V_r·ΔP``; a double vane gives twice the torque of a single vane. The paper's printed
    ``Torque = 0.5·(D² − d²)·L·P`` equals ``V_r·P`` only for N = 4 (or D, d read as radii).

    Parameters
    ----------
    outer_diameter, shaft_diameter, vane_length : float
        D > d > 0 and L > 0, m.
    vanes : int
        N ≥ 1.

    Examples
    --------
    >>> vane_displacement(0.06, 0.02, 0.04) / vane_displacement(0.06, 0.02, 0.04, vanes=1)
    2.0
    """
    owner = "vane_displacement"
    require_positive(owner, "shaft_diameter", shaft_diameter, "m")
    require_in_range(owner, "outer_diameter", outer_diameter, shaft_diameter, math.inf, "m (> shaft_diameter)",
                     open_low=True)
    require_positive(owner, "vane_length", vane_length, "m")
    if not isinstance(vanes, int) or isinstance(vanes, bool) or vanes < 1:
        raise ParameterError("vanes", vanes, "an integer >= 1", owner)
    return vanes * vane_length * (outer_diameter**2 - shaft_diameter**2) / 8


@dataclass(frozen=True, kw_only=True)
class DoubleVaneActuator(Actuator):
    """Double-vane rotary actuator with angle-dependent chambers ``V_j = V_r·θ_j`` (digest §1.2).

    Chamber angles, physical reading (default)::

        θ_1 = S/2 + θ_a + S_L1,   θ_2 = S/2 − θ_a + S_L2

    With ``printed_volumes`` the paper's printed ``θ_1 = S + θ_a + S_L1``, ``θ_2 = S − θ_a + S_L2``
    (digest §1.2 flags the missing "/2" as a probable transcription loss). ``internal_leakage`` is
    the vane leakage conductance R_v (``Q_lv = R_v·(P_1 − P_2)``, §1.3).

    Attributes
    ----------
    displacement : float
        V_r of both vanes together, m³/rad (see :func:`vane_displacement`).
    effective_stroke : float
        S in rad, in (0, 150°]; the shaft turns over ±S/2.
    ineffective_stroke_a, ineffective_stroke_b : float
        S_L1, S_L2 in rad (≥ 0): dead volume of each side over V_r.
    printed_volumes : bool
        Use the printed chamber angles instead of the physical ones.

    Examples
    --------
    The paper's actuator (§2: V_r = 0.1474 in³/rad, S = 110°, S_L = S/2 − 12° = 43°):

    >>> import math
    >>> actuator = DoubleVaneActuator.from_working_angle(
    ...     displacement=2.4155e-6, effective_stroke=math.radians(110), working_angle=math.radians(12))
    >>> round(math.degrees(actuator.ineffective_stroke_a), 6)
    43.0
    >>> [round(math.degrees(a), 6) for a in actuator.chamber_angles(math.radians(12))]
    [110.0, 86.0]
    """

    displacement: float
    effective_stroke: float
    ineffective_stroke_a: float = 0.0
    ineffective_stroke_b: float = 0.0
    printed_volumes: bool = False

    position_unit = "rad"

    def __post_init__(self) -> None:
        super().__post_init__()
        owner = type(self).__name__
        require_positive(owner, "displacement", self.displacement, "m^3/rad")
        require_in_range(owner, "effective_stroke", self.effective_stroke, 0.0, MAX_DOUBLE_VANE_ROTATION,
                         "rad (a double vane turns at most 150°)", open_low=True)
        require_non_negative(owner, "ineffective_stroke_a", self.ineffective_stroke_a, "rad")
        require_non_negative(owner, "ineffective_stroke_b", self.ineffective_stroke_b, "rad")

    @classmethod
    def from_working_angle(cls, *, displacement: float, effective_stroke: float, working_angle: float,
                           **fields) -> DoubleVaneActuator:
        """The paper's sizing ``S_L1 = S_L2 = S/2 − θ_a,max`` (§2: "SL1 = SL2 = (S/2)-12 = 43 deg").

        ``working_angle`` θ_a,max is in rad, in (0, S/2); further ``fields`` as the class.
        """
        require_in_range(cls.__name__, "working_angle", working_angle, 0.0, effective_stroke / 2,
                         "rad (inside ±S/2)", open_low=True, open_high=True)
        dead = effective_stroke / 2 - working_angle
        return cls(displacement=displacement, effective_stroke=effective_stroke, ineffective_stroke_a=dead,
                   ineffective_stroke_b=dead, **fields)

    def chamber_angles(self, position):
        """(θ_1, θ_2) at shaft angle ``position``, rad."""
        centre = self.effective_stroke if self.printed_volumes else self.effective_stroke / 2
        return centre + position + self.ineffective_stroke_a, centre - position + self.ineffective_stroke_b

    @property
    def displacements(self) -> tuple[float, float]:
        return self.displacement, self.displacement

    def chamber_volumes(self, position):
        angle_a, angle_b = self.chamber_angles(position)
        return self.displacement * angle_a, self.displacement * angle_b

    @property
    def position_range(self) -> tuple[float, float]:
        return -self.effective_stroke / 2, self.effective_stroke / 2


@dataclass(frozen=True, kw_only=True)
class RotaryVaneChannel:
    """One actuation channel of the paper at any oil temperature (digest §0, §1, §1.7).

    Laminar leakage scales with the viscosity: the actuator's ``internal_leakage`` R_v and
    ``external_leakage`` hold at ``reference_temperature`` and become ``R_v·µ(T_ref)/µ(T)``;
    the bulk modulus, density and the viscous friction w are taken independent of temperature,
    as in the paper.

    Attributes
    ----------
    valve : FourWayValve
        The servo valve (critical centre in the paper, eqs. 2–3).
    actuator : DoubleVaneActuator
        Leakages at the reference temperature.
    load : MassLoad
        ``mass`` = J_a in kg·m², ``viscous_damping`` = w in N·m·s/rad.
    bulk_modulus : float
        E, Pa.
    supply_pressure : float
        P_s, Pa (return pressure 0, as in eqs. 9–10).
    pot_gain : float
        Potentiometer feedback K_pot, V/rad.
    reference_temperature : float
        °C at which the actuator's leakages are given.
    oil : ViscosityTable
        Default the MIL-PRF-5606H specification limits.
    density : float
        kg/m³.

    Examples
    --------
    >>> import math
    >>> from workbench.plants import FourWayValve, MassLoad
    >>> channel = RotaryVaneChannel(
    ...     valve=FourWayValve(rated_flow=8 / 60000, rated_current=0.01),
    ...     actuator=DoubleVaneActuator.from_working_angle(displacement=2.4155e-6,
    ...         effective_stroke=math.radians(110), working_angle=math.radians(12), internal_leakage=2e-14),
    ...     load=MassLoad(mass=0.02), bulk_modulus=1.38e9, supply_pressure=21e6, pot_gain=5.95)
    >>> round(channel.servo(100.0).actuator.internal_leakage / 2e-14, 3)
    2.694
    """

    valve: FourWayValve
    actuator: DoubleVaneActuator
    load: MassLoad
    bulk_modulus: float
    supply_pressure: float
    pot_gain: float
    reference_temperature: float = 40.0
    oil: ViscosityTable = MIL_PRF_5606H_LIMIT
    density: float = Fluid.density

    def __post_init__(self) -> None:
        owner = type(self).__name__
        if not isinstance(self.valve, FourWayValve):
            raise TypeError(f"{owner}.valve must be a FourWayValve, not {type(self.valve).__name__}")
        if not isinstance(self.actuator, DoubleVaneActuator):
            raise TypeError(f"{owner}.actuator must be a DoubleVaneActuator, not {type(self.actuator).__name__}")
        require_positive(owner, "bulk_modulus", self.bulk_modulus, "Pa")
        require_positive(owner, "supply_pressure", self.supply_pressure, "Pa")
        require_positive(owner, "pot_gain", self.pot_gain, "V/rad")
        self.fluid(self.reference_temperature)  # validates the reference temperature and density

    def fluid(self, temperature: float) -> Fluid:
        """The oil at ``temperature`` (°C), see :func:`~workbench.plants.fluid_properties.fluid_at`."""
        return fluid_at(temperature, bulk_modulus=self.bulk_modulus, density=self.density, table=self.oil)

    def viscosity_ratio(self, temperature: float) -> float:
        """µ(T_ref)/µ(T): the factor on every laminar leakage at ``temperature`` (°C)."""
        return self.fluid(self.reference_temperature).dynamic_viscosity / self.fluid(temperature).dynamic_viscosity

    def servo(self, temperature: float) -> ValveControlledServo:
        """The nonlinear servo (eqs. 2–7) with the oil and leakages at ``temperature`` (°C)."""
        ratio = self.viscosity_ratio(temperature)
        actuator = replace(self.actuator, internal_leakage=self.actuator.internal_leakage * ratio,
                           external_leakage=self.actuator.external_leakage * ratio)
        return ValveControlledServo(valve=self.valve, actuator=actuator, load=self.load,
                                    fluid=self.fluid(temperature), supply_pressure=self.supply_pressure,
                                    transducer_gain=self.pot_gain)


def _pressure_indices(servo: ValveControlledServo) -> tuple[int, int]:
    if servo.three_way:
        raise TypeError("a rotary vane servo needs a four-way valve (two chamber pressures)")
    return servo.state_names.index("pressure_a"), servo.state_names.index("pressure_b")


def null_point(servo: ValveControlledServo, angle: float = 0.0) -> OperatingPoint:
    """The null at rest at ``angle`` (rad): no current, no load, ``P_1 = P_2 = P_s/2`` (eqs. 12–13).

    With a critical-centre valve without centre leakage any equal chamber pressures are an
    equilibrium (the valve blocks both ports), so Newton cannot pick one
    (:meth:`~workbench.plants.ValveControlledServo.operating_point` fails); the paper's scaling
    takes the mean pressure ``P_s/2``, which is also the limit of any matched valve leakage.
    """
    servo.actuator.check_position(angle)
    a, b = _pressure_indices(servo)
    state = np.zeros(len(servo.state_names))
    state[0] = angle
    state[[a, b]] = servo.supply_pressure / 2
    return OperatingPoint(state=state, input=np.zeros(len(servo.input_names)))


def load_pressure_linearization(servo: ValveControlledServo, point: OperatingPoint) -> control.StateSpace:
    """The exact linearization in (θ_a, θ̇_a, P_L = P_1 − P_2, valve states), mean pressure removed.

    The Jacobian of :meth:`~workbench.plants.Plant.linearize` is transformed to
    ``P_L = P_1 − P_2`` and ``P_m = (P_1 + P_2)/2``. At a null of a critical-centre valve nothing
    depends on ``P_m`` (it is driven, never fed back), so dropping it is exact; the outputs that
    read ``P_m`` (the chamber pressures) are dropped with it. The result has no uncontrollable
    pole at the origin and serves :func:`~workbench.analysis.analyse_plant_loop`.

    Raises
    ------
    ValueError
        If ``P_m`` feeds back into the other states at ``point`` (an open valve: a loaded or
        moving point; or valve centre leakage with unequal chambers), where dropping it is not exact.
    """
    a_index, b_index = _pressure_indices(servo)
    full = servo.linearize(point)
    n = full.nstates
    to_full = np.eye(n)  # columns: z -> x with z = (…, P_L at a_index, P_m at b_index, …)
    to_full[[a_index, b_index], a_index] = 0.5, -0.5
    to_full[[a_index, b_index], b_index] = 1.0, 1.0
    from_full = np.linalg.inv(to_full)
    a, b, c = from_full @ full.A @ to_full, from_full @ full.B, full.C @ to_full
    keep = [k for k in range(n) if k != b_index]
    scale = np.array(servo.state_scale)
    scaled = a * scale[np.newaxis, :] / scale[:, np.newaxis]
    if np.abs(scaled[keep, b_index]).max() > 1e-9 * np.abs(scaled).max():
        raise ValueError("the mean chamber pressure feeds back at this point (a loaded or moving point, or valve "
                         "centre leakage with unequal chambers), so dropping it is not exact; use servo.linearize")
    outputs = [k for k, row in enumerate(c) if abs(row[b_index]) <= 1e-12 * np.abs(row).max()]
    states = list(servo.state_names)
    states[a_index] = "load_pressure"
    return control.ss(a[np.ix_(keep, keep)], b[keep], c[np.ix_(outputs, keep)], full.D[outputs],
                      states=[states[k] for k in keep], inputs=list(servo.input_names),
                      outputs=[servo.output_names[k] for k in outputs])


@dataclass(frozen=True)
class ScaledVaneModel:
    """The paper's scaled three-state linear model about the null (digest §1.5–§1.6)::

        ẋ = [0    1          0     ] x + [0  ] i_sc + [  0    ] T_e,   x = [θ_a, θ̇_a, P_sc]
            [0  −w/J_a   T_max/J_a ]     [0  ]        [−1/J_a ]
            [0  −K_1       −K_3    ]     [K_2]        [  0    ]
        y = [θ_a, K_pot·θ_a]

    with ``P_sc = (P_1 − P_2)/P_s``, ``i_sc = i/i_N``, ``T_max = V_r·P_s`` (11) and

        K_1 = (E/P_s)·(1/θ_1 + 1/θ_2)   [1/rad]
        K_2 = K_1·Q_n·f_v/V_r,  Q_n = c_v·i_N·√P_s (8),  f_v = 1/√2 at P_sc = 0   [1/s]
        K_3 = K_1·R_v·P_s/V_r = (K_2/f_v)·LP_v,  LP_v = R_v·P_s/Q_n (15)   [1/s]

    The bilinear valve term (valve flow-pressure coefficient ∝ |i|) is dropped, so the model is
    exact at the null only (where the servo's Kc is zero); there it equals the exact linearization
    of the nonlinear servo with a static valve at any angle.

    Attributes
    ----------
    K_1, K_2, K_3 : float
        1/rad, 1/s, 1/s.
    max_torque : float
        T_max = V_r·P_s, N·m.
    inertia : float
        J_a, kg·m².
    viscous_friction : float
        w, N·m·s/rad.
    rated_current : float
        i_N, A.
    supply_pressure : float
        P_s, Pa.
    pot_gain : float
        K_pot, V/rad.
    """

    K_1: float
    K_2: float
    K_3: float
    max_torque: float
    inertia: float
    viscous_friction: float
    rated_current: float
    supply_pressure: float
    pot_gain: float

    #: f_v, the valve-nonlinearity factor √((1 − sgn(i)·P_sc)/2) at P_sc = 0
    valve_factor = 1 / math.sqrt(2)

    @classmethod
    def of(cls, servo: ValveControlledServo, angle: float = 0.0) -> ScaledVaneModel:
        """The closed form from the parameters of a rotary vane ``servo`` at shaft ``angle`` (rad).

        Valve dynamics, if any, are not part of the model.

        Raises
        ------
        ParameterError
            If the servo has what the paper's model leaves out: valve centre leakage or underlap,
            external leakage, Coulomb or Stribeck friction.
        """
        owner = cls.__name__
        _pressure_indices(servo)
        actuator, valve, load = servo.actuator, servo.valve, servo.load
        if not isinstance(actuator, DoubleVaneActuator):
            raise TypeError(f"{owner} needs a DoubleVaneActuator, not {type(actuator).__name__}")
        for name, value in (("valve.centre_leakage", valve.centre_leakage), ("valve.underlap_ratio",
                            valve.underlap_ratio), ("actuator.external_leakage", actuator.external_leakage),
                            ("load.coulomb_friction", load.coulomb_friction),
                            ("load.stribeck_friction", load.stribeck_friction)):
            if value != 0:
                raise ParameterError(name, value, "0 (not part of the paper's three-state model)", owner)
        actuator.check_position(angle)
        angle_a, angle_b = actuator.chamber_angles(angle)
        supply, volume = servo.supply_pressure, actuator.displacement
        k_1 = servo.fluid.bulk_modulus / supply * (1 / angle_a + 1 / angle_b)
        flow_scale = valve.edge_coefficient * math.sqrt(supply)
        return cls(K_1=k_1, K_2=k_1 * flow_scale * cls.valve_factor / volume,
                   K_3=k_1 * actuator.internal_leakage * supply / volume, max_torque=volume * supply,
                   inertia=load.mass, viscous_friction=load.viscous_damping, rated_current=valve.rated_current,
                   supply_pressure=supply, pot_gain=servo.transducer_gain)

    @property
    def leakage_ratio(self) -> float:
        """LP_v = R_v·P_s/Q_n = K_3·f_v/K_2 (eq. 15, the printed "K 3 = K 2LP v" with f_v outside K_2)."""
        return self.K_3 * self.valve_factor / self.K_2

    @property
    def hydraulic_stiffness(self) -> float:
        """k_h = K_1·T_max = E·V_r·(1/θ_1 + 1/θ_2), N·m/rad."""
        return self.K_1 * self.max_torque

    @property
    def omega_h(self) -> float:
        """ω_h = √((w·K_3 + K_1·T_max)/J_a), rad/s."""
        return math.sqrt((self.viscous_friction * self.K_3 + self.hydraulic_stiffness) / self.inertia)

    @property
    def delta_h(self) -> float:
        """δ_h = (w/J_a + K_3)/(2·ω_h): leakage and friction are the only damping (§1.6)."""
        return (self.viscous_friction / self.inertia + self.K_3) / (2 * self.omega_h)

    def transfer_function(self) -> control.TransferFunction:
        """θ_a/i_sc = K_2·T_max / (s·[J_a·s² + (w + J_a·K_3)·s + (w·K_3 + K_1·T_max)]) (digest §1.6), rad."""
        j, w = self.inertia, self.viscous_friction
        return control.tf([self.K_2 * self.max_torque],
                          [j, w + j * self.K_3, w * self.K_3 + self.hydraulic_stiffness, 0.0])

    def statespace(self) -> control.StateSpace:
        """The scaled model: inputs ``scaled_current``, ``load_torque``; outputs ``position``, ``feedback_voltage``."""
        j = self.inertia
        a = [[0.0, 1.0, 0.0], [0.0, -self.viscous_friction / j, self.max_torque / j], [0.0, -self.K_1, -self.K_3]]
        b = [[0.0, 0.0], [0.0, -1.0 / j], [self.K_2, 0.0]]
        c = [[1.0, 0.0, 0.0], [self.pot_gain, 0.0, 0.0]]
        return control.ss(a, b, c, np.zeros((2, 2)), states=["position", "velocity", "scaled_load_pressure"],
                          inputs=["scaled_current", "load_torque"], outputs=["position", "feedback_voltage"])

    def plant(self) -> control.StateSpace:
        """The same model in SI for the loop analysis: states (θ_a, θ̇_a, P_L in Pa), inputs ``current`` (A) and
        ``load_force`` (the torque T_e, N·m), outputs ``position`` and ``load_pressure``."""
        scaled = self.statespace()
        to_si = np.diag([1.0, 1.0, self.supply_pressure])
        inputs = np.diag([1.0 / self.rated_current, 1.0])
        a = to_si @ scaled.A @ np.linalg.inv(to_si)
        c = [[1.0, 0.0, 0.0], [0.0, 0.0, 1.0]]
        return control.ss(a, to_si @ scaled.B @ inputs, c, np.zeros((2, 2)),
                          states=["position", "velocity", "load_pressure"], inputs=["current", "load_force"],
                          outputs=["position", "load_pressure"])


__all__ = ["DoubleVaneActuator", "MAX_DOUBLE_VANE_ROTATION", "RotaryVaneChannel", "ScaledVaneModel",
           "load_pressure_linearization", "null_point", "vane_displacement"]
