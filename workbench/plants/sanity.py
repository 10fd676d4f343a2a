"""Physical sanity of a valve-controlled servo: well-formed numbers no real electro-hydraulic drive has.

:mod:`workbench.plants.validation` rejects impossible values (a negative area, a position outside
the stroke). This module judges possible but absurd ones, where the linear analysis and the
CVODES simulation stop meaning anything: a bulk modulus of 1 Pa, a 1e-9 kg load (ωh ≈ 1e6
rad/s), a position 1e-12 m from the end stop (an empty chamber: ωh ≈ 4.5e7 rad/s and an infinite
K_v), a loop without any damping. Each check gives a :class:`Finding` that is either *refused*
(outside physical sense; the design file is rejected) or a warning (unusual; the report shows it).

==========================  =====================  =====================  =========================================
quantity                    refused outside        warned outside         why
==========================  =====================  =====================  =========================================
bulk modulus βe             1 MPa – 30 GPa         0.1 – 2.5 GPa          oil with hoses and entrained air is
                                                                          0.1–1.8 GPa (Rydberg App. 1: 1 GPa;
                                                                          MIL-PRF-5606: 1.38 GPa), water 2.2 GPa;
                                                                          below 1 MPa is softer than air at 10 bar
                                                                          (γp = 1.4 MPa), above mercury's 28.5 GPa
                                                                          no liquid exists
supply pressure p_s         1 bar – 1000 bar       10 bar – 700 bar       servo systems run at 70–350 bar (Rydberg
                                                                          N5, N9: 210 and 350 bar); 700 bar is the
                                                                          top of high-pressure hydraulics
ωh at each position         0.1 Hz – 10 kHz        1 Hz – 1 kHz           Rydberg Fig. 1-2 places actuated load
                                                                          dynamics at 1–100 Hz; no servo valve
                                                                          follows a resonance beyond 10 kHz and
                                                                          CVODES cannot resolve one in a 1 s run
δh at each position         1e-4 – 1000            0.01 – 1               valve-controlled drives are lightly damped
                                                                          (Rydberg App. 1: 0.127, §7.1: 0.155);
                                                                          below 1e-4 there is no damping at all
                                                                          (K_ce = 0 and no friction: the loop is
                                                                          marginal whatever the gain); above 1000
                                                                          the real poles differ by 4δh² > 4e6
distance to an end stop     < 0.1 % of stroke      < 2 % of stroke        the chamber empties (K_h ∝ 1/V → ∞) and
                                                                          the cushions take over; Rydberg ex. 4.1.1
                                                                          puts the design point at the lowest ωh,
                                                                          mid-stroke
valve bandwidth (−90°)      > 2π·100 kHz           > 2π·5 kHz             the fastest servo valves reach about 1 kHz
                                                                          (Rydberg §3.8, N21: first order below 50 Hz,
                                                                          second order above); a faster valve is a
                                                                          static valve
valve rated flow q_N        1e-9 – 10 m³/s         1e-6 – 0.2 m³/s        servo and proportional valves are rated
                                                                          from under 1 L/min to a few thousand L/min;
                                                                          far below, the valve moves nothing and
                                                                          CVODES may stall (1.5e-33 m³/s does)
==========================  =====================  =====================  =========================================

A position without a hydraulic pole pair (the linearized plant has no complex or real pair near
√(K_h/M_t), e.g. a load mass of 1e-320 kg) is refused as an ωh outside physical sense.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from workbench.errors import WorkbenchError
from workbench.plants.servo import ValveControlledServo
from workbench.plants.valve_dynamics import FirstOrderValve, SecondOrderValve

TWO_PI = 2 * math.pi


@dataclass(frozen=True)
class Range:
    """A quantity's refused and warned limits (``refused`` wide, ``usual`` inside it), SI."""

    refused: tuple[float, float]
    usual: tuple[float, float]
    unit: str
    why: str
    #: what a value below the refused range means, if it has a name of its own
    too_low: str = "outside physical sense"


BULK_MODULUS = Range((1e6, 30e9), (0.1e9, 2.5e9), "Pa", "oil with hoses and some air has 0.1-1.8 GPa, water 2.2 GPa")
SUPPLY_PRESSURE = Range((1e5, 1e8), (1e6, 7e7), "Pa", "servo systems run at 70-350 bar (Rydberg §1.5.1, §3.3.2)")
OMEGA_H = Range((0.1 * TWO_PI, 1e4 * TWO_PI), (TWO_PI, 1e3 * TWO_PI), "rad/s",
                "actuated load dynamics span 1-100 Hz (Rydberg Fig. 1-2)")
DELTA_H = Range((1e-4, 1e3), (0.01, 1.0), "",
                "valve-controlled drives are lightly damped, 0.1-0.2 (Rydberg App. 1: 0.127, §7.1: 0.155)",
                "no damping at all: the loop is marginal whatever the gain")
VALVE_BANDWIDTH = Range((0.0, 1e5 * TWO_PI), (0.0, 5e3 * TWO_PI), "rad/s",
                        "the fastest servo valves reach about 1 kHz; a faster valve is a static valve")
RATED_FLOW = Range((1e-9, 10.0), (1e-6, 0.2), "m^3/s",
                   "servo and proportional valves are rated from under 1 L/min to a few thousand L/min")
#: fraction of the stroke an operating position keeps from either end stop: refused below, warned below
END_STOP_REFUSED, END_STOP_USUAL = 1e-3, 0.02


@dataclass(frozen=True)
class Finding:
    """One check's outcome.

    Attributes
    ----------
    subject : str
        The servo parameter path (``"fluid.bulk_modulus"``, ``"valve.dynamics.bandwidth"``) or the
        characteristic quantity (``"omega_h"``, ``"delta_h"``, ``"position"``).
    position : int or None
        Index of the operating position the finding is about, if any.
    refused : bool
        Outside physical sense (reject the design) rather than unusual (warn).
    message : str
        ``"= value is ... (expected low to high: why)"``: the text that follows the key it is about.
    """

    subject: str
    position: int | None
    refused: bool
    message: str


def _judge(subject: str, value: float, limits: Range, position: int | None = None, hint: str = "") -> list[Finding]:
    unit = f" {limits.unit}" if limits.unit else ""
    for refused, (low, high), word in ((True, limits.refused, "outside physical sense"),
                                       (False, limits.usual, "unusual")):
        if refused and value < low:
            word = limits.too_low
        if not low <= value <= high:
            return [Finding(subject, position, refused,
                            f"= {value:.4g}{unit} is {word} (expected {low:.3g} to {high:.3g}{unit}: "
                            f"{limits.why}){hint}")]
    return []


def _valve_bandwidth(servo: ValveControlledServo) -> tuple[str, float] | None:
    dynamics = servo.valve.dynamics
    if isinstance(dynamics, FirstOrderValve):
        return "valve.dynamics.bandwidth", dynamics.bandwidth
    if isinstance(dynamics, SecondOrderValve):
        return "valve.dynamics.natural_frequency", dynamics.natural_frequency
    return None


def check_parameters(servo: ValveControlledServo) -> list[Finding]:
    """The component parameters with universal ranges: βe, p_s, the valve's rated flow and its bandwidth."""
    findings = _judge("fluid.bulk_modulus", servo.fluid.bulk_modulus, BULK_MODULUS)
    findings += _judge("supply_pressure", servo.supply_pressure, SUPPLY_PRESSURE)
    findings += _judge("valve.rated_flow", servo.valve.rated_flow, RATED_FLOW)
    bandwidth = _valve_bandwidth(servo)
    if bandwidth is not None:
        findings += _judge(*bandwidth, VALVE_BANDWIDTH)
    return findings


def check_position(servo: ValveControlledServo, position: float, index: int) -> list[Finding]:
    """The distance of an operating position from the end stops (actuators with a finite stroke only)."""
    low, high = servo.actuator.position_range
    stroke = high - low
    if not math.isfinite(stroke):
        return []
    distance = min(position - low, high - position)
    unit = servo.actuator.position_unit
    for refused, fraction in ((True, END_STOP_REFUSED), (False, END_STOP_USUAL)):
        if distance < fraction * stroke:
            word = "outside physical sense" if refused else "unusual"
            return [Finding("position", index, refused,
                            f"= {position:.6g} {unit} is {distance:.3g} {unit} from an end stop ({word}): keep "
                            f"operating positions at least {fraction:.1%} of the stroke ({fraction * stroke:.3g} {unit}) "
                            "from the ends, where the chamber empties and the cushions take over (Rydberg ex. 4.1.1 "
                            "designs at the lowest ωh, mid-stroke)")]
    return []


def check_point(servo: ValveControlledServo, position: float, load_force: float, index: int) -> list[Finding]:
    """ωh and δh of the hydraulic pole pair at one operating position (none if the point itself is invalid:
    the scenarios report that; a refused ωh if the point has no hydraulic pole pair). A spring frequency
    √(K_h/M_t) outside physical sense is refused before the equilibrium is sought (its Newton solve overflows)."""
    try:
        volumes = servo.actuator.chamber_volumes(position)
        mass = servo.equivalent_mass(position)
        omega_spring = math.sqrt(servo.hydraulic_spring(position) / mass)
    except (WorkbenchError, ArithmeticError):
        return []  # outside the stroke or on an end stop (an empty chamber): check_position and the scenarios say so
    hint = (f"; check the load mass ({mass:.4g} kg), fluid.bulk_modulus and the chamber volumes "
            f"(V1 = {volumes[0]:.3g} m^3, V2 = {volumes[1]:.3g} m^3 there)")
    spring = _judge("omega_h", omega_spring, OMEGA_H, index, hint)
    if any(finding.refused for finding in spring):
        return spring
    try:
        point = servo.operating_point(position=position, load_force=load_force)
    except WorkbenchError:
        return []
    try:
        characteristics = servo.characteristics(point)
    except (WorkbenchError, ValueError, ArithmeticError):
        return [Finding("omega_h", index, True, f"does not exist: the linearized plant has no hydraulic pole pair "
                                                f"there (outside physical sense){hint}")]
    findings = _judge("omega_h", characteristics.omega_h, OMEGA_H, index, hint)
    friction = getattr(servo.load, "viscous_damping", 0.0)
    damping_hint = (f"; the damping comes from K_ce = {characteristics.K_ce:.3g} m^5/(N*s) (valve centre_leakage, "
                    f"actuator leakage) and the load's viscous_damping ({friction:.4g} N*s/m)")
    return findings + _judge("delta_h", characteristics.delta_h, DELTA_H, index, damping_hint)


def check_servo(servo: ValveControlledServo, positions: tuple[float, ...], load_force: float = 0.0) -> list[Finding]:
    """Every check: the parameters, then each operating position and its ωh, δh.

    Examples
    --------
    >>> from workbench.plants import FourWayValve, SymmetricCylinder, MassLoad, Fluid, ValveControlledServo
    >>> servo = ValveControlledServo(
    ...     valve=FourWayValve(rated_flow=0.0015, rated_current=0.05, centre_leakage=1.2e-11),
    ...     actuator=SymmetricCylinder(piston_area=0.002, stroke=1.0), load=MassLoad(mass=900.0),
    ...     fluid=Fluid(bulk_modulus=1e9), supply_pressure=21e6)
    >>> check_servo(servo, (0.5,))
    []
    >>> [(f.subject, f.refused) for f in check_servo(servo, (1e-12,))]
    [('position', True), ('omega_h', True)]
    """
    findings = check_parameters(servo)
    for index, position in enumerate(positions):
        findings += check_position(servo, position, index)
        findings += check_point(servo, position, load_force, index)
    return findings
