"""Rule-based servo designs: Rydberg's loop-gain rules and the critical-gain (Takahashi, Ziegler–Nichols) rules.

Each rule reads the linear model at an operating point (``servo.characteristics(point)``: ωh, δh,
K_qi, K_ce) and returns a :class:`RuleDesign`: a ready :class:`~workbench.controllers.ServoController`
with its key numbers, formulas and caveats. The rules are closed-form and assume what their
sources assume (mostly an ideal valve, ωv ≫ ωh); they are initial guesses for the tuner and
baselines for reports, never evidence: certify a design with
:func:`~workbench.analysis.analyse_loop`.

Gains are SI per signal (see :mod:`workbench.controllers.blocks`): the book's position gain
``K_sa·K_f`` is ``kp`` in A/m, so ``K_v = kp·K_qi/A_p``. ``point=None`` takes the design worst
case of eq. (4-26a): no load and no current (null flow gain K_qi0, null K_c0) at the position of
the lowest hydraulic resonance (:meth:`~workbench.plants.ValveControlledServo.minimum_resonance`).
Like the book, the loop-gain rules neglect ``K_ce·B_p/A_p²`` against 1 (§2.3.1): viscous friction
lowers the measured K_v by that factor. Every controller saturates at the valve's saturation
current (clamping anti-windup), as the plant does.

Examples
--------
The Appendix-1 servo (Rydberg, Appendix 1; ωh = 94.3 rad/s, δh = 0.127 at mid-stroke):

>>> from workbench.plants import FourWayValve, SymmetricCylinder, MassLoad, Fluid, ValveControlledServo
>>> servo = ValveControlledServo(
...     valve=FourWayValve(rated_flow=0.0015, rated_current=0.05, centre_leakage=1.2e-11),
...     actuator=SymmetricCylinder(piston_area=0.002, stroke=1.0),
...     load=MassLoad(mass=900.0), fluid=Fluid(bulk_modulus=1e9),
...     supply_pressure=21e6, transducer_gain=10.0)
>>> design = rydberg_proportional(servo)
>>> round(design.K_v, 2), round(design["K_sa"], 4)
(12.03, 0.0463)
>>> round(rydberg_velocity_acceleration(servo, kvfv=4.0, target_damping=0.5).K_v, 1)
94.5
>>> round(rydberg_pressure_feedback(servo, target_damping=0.5, high_pass_time=0.1).K_v, 2)
47.25
>>> critical = critical_gain(servo)
>>> round(critical.gain / servo.transducer_gain, 4), round(critical.period, 4)
(0.0924, 0.0666)
>>> round(takahashi(servo, sample_time=1e-3)["K_P"] / servo.transducer_gain, 4)
0.0546
>>> ziegler_nichols(servo, kind="PI").controller.pid.ki > 0
True
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass

from workbench.analysis import analyse_position_loop
from workbench.analysis.frequency import phase_crossovers
from workbench.controllers import (
    PID,
    AccelerationFeedback,
    PressureFeedback,
    ServoController,
    VelocityFeedback,
)
from workbench.errors import ParameterError
from workbench.plants.base import OperatingPoint
from workbench.plants.servo import HydraulicCharacteristics, ValveControlledServo
from workbench.plants.validation import require_in_range, require_non_negative, require_positive

#: Ziegler–Nichols closed-loop rules: kind -> (Kp/K_C, T_i/T_C, T_d/T_C); T_i = inf means no integral
ZIEGLER_NICHOLS = {"P": (0.5, math.inf, 0.0), "PI": (0.45, 1 / 1.2, 0.0), "PID": (0.6, 0.5, 0.125)}
_IDEAL_VALVE = "ideal valve (ω_v ≫ ω_h) as in the source; with valve dynamics certify with analyse_loop"


@dataclass(frozen=True)
class RuleDesign:
    """A controller from a design rule, with the numbers and formulas that produced it.

    Attributes
    ----------
    name : str
        The rule, e.g. ``"rydberg_proportional"``.
    controller : ServoController
        The designed controller (gains in A/m, A/(m·s), A·s/m, A·s²/m, A/Pa).
    K_v : float
        The position-loop gain the rule sets, 1/s: ``lim s·L(s)`` at the position feedback
        (K′v of §7.9.1 with stabilising feedbacks); for PI/PID rules that of the proportional
        part, ``kp·K_qi/A_p`` (the integral makes the measured one infinite).
    quantities : mapping of str to float
        The rule's key numbers in SI units, by symbol (listed in each rule's docstring).
    notes : tuple of str
        Assumptions and caveats.
    formulas : tuple of str
        The formulas applied, with their sources.
    """

    name: str
    controller: ServoController
    K_v: float
    quantities: Mapping[str, float]
    notes: tuple[str, ...]
    formulas: tuple[str, ...]

    def __getitem__(self, symbol: str) -> float:
        """The quantity called ``symbol``."""
        try:
            return self.quantities[symbol]
        except KeyError:
            raise KeyError(f"no quantity {symbol!r} in {self.name}; quantities are {sorted(self.quantities)}") from None


@dataclass(frozen=True)
class CriticalGain:
    """The proportional position loop at its stability limit (A_m = 0 dB).

    Attributes
    ----------
    gain : float
        Critical P gain K_C as ``kp``, A/m (the book's K_C in A/V is ``gain/K_f``).
    K_v : float
        Critical loop gain, 1/s (2·δh·ωh for an ideal valve).
    frequency : float
        Oscillation frequency ω180, rad/s (ωh for an ideal valve).
    period : float
        Oscillation period T_C = 2π/ω180, s.
    """

    gain: float
    K_v: float
    frequency: float
    period: float


def worst_case_point(servo: ValveControlledServo) -> OperatingPoint:
    """The design worst case of eq. (4-26a): at rest, no load, at the position of the lowest resonance."""
    return servo.operating_point(position=servo.minimum_resonance().position)


def _model(servo: ValveControlledServo,
           point: OperatingPoint | None) -> tuple[OperatingPoint, HydraulicCharacteristics]:
    point = worst_case_point(servo) if point is None else point
    return point, servo.characteristics(point)


def _area(servo: ValveControlledServo) -> float:
    """A_p (A1 of an asymmetric cylinder, D_m of a motor): the displacement in ``K_v = kp·K_qi/A_p``."""
    return servo.actuator.displacements[0]


def _margin_factor(owner: str, amplitude_margin_db: float) -> float:
    require_non_negative(owner, "amplitude_margin_db", amplitude_margin_db, "dB")
    return 10 ** (-amplitude_margin_db / 20)


def _controller(servo: ValveControlledServo, pid: PID, feedbacks=(),
                sample_time: float | None = None) -> ServoController:
    """The design's controller, saturating at the valve's saturation current (clamping anti-windup)."""
    limit = servo.valve.saturation_current
    return ServoController(pid=pid, feedbacks=tuple(feedbacks), sample_time=sample_time,
                           output_limits=None if math.isinf(limit) else (-limit, limit))


def _where(characteristics: HydraulicCharacteristics) -> str:
    return (f"linear model at x_p = {characteristics.position:.4g} m: ω_h = {characteristics.omega_h:.4g} rad/s, "
            f"δ_h = {characteristics.delta_h:.4g}, K_qi = {characteristics.K_qi:.4g} m^3/(s*A), "
            f"K_ce = {characteristics.K_ce:.4g} m^5/(N*s)")


def rydberg_proportional(servo: ValveControlledServo, point: OperatingPoint | None = None, *,
                         amplitude_margin_db: float = 6.0) -> RuleDesign:
    """P control at the largest loop gain for an amplitude margin (Rydberg eq. 4-26b, Appendix 1 b1–b3).

    ``K_v = 2·δh·ωh·10^(−A_m/20)``, ``kp = K_v·A_p/K_qi`` (A/m); the book's ``K_sa = kp/K_f``.
    For the worst case pass ``point=None`` (see the module docstring): a P gain designed there
    has at least this margin elsewhere on the stroke.

    Parameters
    ----------
    servo : ValveControlledServo
    point : OperatingPoint, optional
        Where to read ωh, δh, K_qi; default the worst case.
    amplitude_margin_db : float
        Required A_m, dB (≥ 0).

    Returns
    -------
    RuleDesign
        Quantities ``omega_h`` (rad/s), ``delta_h``, ``K_qi`` (m³/(s·A)), ``K_v`` (1/s),
        ``kp`` (A/m), ``K_sa`` (A/V).
    """
    factor = _margin_factor("rydberg_proportional", amplitude_margin_db)
    _, ch = _model(servo, point)
    loop_gain = 2 * ch.delta_h * ch.omega_h * factor
    kp = loop_gain * _area(servo) / ch.K_qi
    return RuleDesign(
        name="rydberg_proportional", controller=_controller(servo, PID(kp=kp)), K_v=loop_gain,
        quantities={"omega_h": ch.omega_h, "delta_h": ch.delta_h, "K_qi": ch.K_qi, "K_v": loop_gain, "kp": kp,
                    "K_sa": kp / servo.transducer_gain},
        notes=(_where(ch), _IDEAL_VALVE),
        formulas=("K_v = 2·δ_h·ω_h·10^(−A_m/20)  (Rydberg eq. 4-26b)",
                  "k_p = K_sa·K_f = K_v·A_p/K_qi  (K_v = K_sa·K_qi·K_f/A_p, eq. 4-24)"),
    )


def rydberg_velocity_acceleration(servo: ValveControlledServo, point: OperatingPoint | None = None, *,
                                  kvfv: float, kfac: float | None = None, target_damping: float | None = None,
                                  amplitude_margin_db: float = 6.0) -> RuleDesign:
    """Position control with velocity and acceleration feedback (Rydberg §7.9.1, Fig. 7-26; §7.4).

    The inner loop raises the resonance and sets its damping::

        ω′h = ωh·√Kvfv,   δ′h = (ω′h/2)·(2δh/(ωh·Kvfv) + KfAC/Kvfv)

    and the position gain is chosen for the margin, ``K′v = 2δ′h·ω′h·10^(−A_m/20)`` (the book's
    ``K′v = δ′h·ω′h`` at 6 dB), ``K′v = K′P·(K_qi/A_p)·(K_f/Kvfv)``. In SI gains:
    ``kp = K′v·Kvfv·A_p/K_qi``, velocity gain ``(Kvfv − 1)·A_p/K_qi`` (A·s/m), acceleration gain
    ``KfAC·A_p/K_qi`` (A·s²/m). Give either ``kfac`` or ``target_damping`` (neither: velocity
    feedback alone, §7.4, where K′v = Kv); a target gives ``KfAC = 2(δ′h·√Kvfv − δh)/ωh``.

    Parameters
    ----------
    servo : ValveControlledServo
    point : OperatingPoint, optional
        Default the worst case.
    kvfv : float
        Velocity-loop gain factor Kvfv = 1 + Kfv·KD·K_qi/A_p (≥ 1; 1 is acceleration feedback alone).
    kfac : float, optional
        Normalised acceleration gain KfAC = Kfv·KAC·K_qi/A_p, s (≥ 0).
    target_damping : float, optional
        δ′h, at least δh/√Kvfv (what velocity feedback alone leaves).
    amplitude_margin_db : float
        A_m of the position loop with the inner loop closed, dB (≥ 0).

    Returns
    -------
    RuleDesign
        Quantities ``omega_h``, ``delta_h`` (plant), ``K_vfv``, ``K_fAC`` (s), ``omega_h_prime``
        (rad/s), ``delta_h_prime``, ``K_v`` (1/s), ``kp`` (A/m), ``velocity_gain`` (A·s/m),
        ``acceleration_gain`` (A·s²/m), ``stiffness_ratio`` (Sc,va/Sc against
        :func:`rydberg_proportional` at the same margin, ``Kvfv·(1 + KfAC·ωh/(2δh))``).
    """
    owner = "rydberg_velocity_acceleration"
    factor = _margin_factor(owner, amplitude_margin_db)
    require_in_range(owner, "kvfv", kvfv, 1.0, math.inf, "(Kvfv = 1 + Kfv·KD·K_qi/A_p; 1 is no velocity feedback)")
    if kfac is not None and target_damping is not None:
        raise ParameterError("target_damping", target_damping, "None when kfac is given (give one of them)", owner)
    _, ch = _model(servo, point)
    omega = ch.omega_h * math.sqrt(kvfv)
    if target_damping is not None:
        least = ch.delta_h / math.sqrt(kvfv)
        require_in_range(owner, "target_damping", target_damping, least, math.inf,
                         f"(δh/√Kvfv = {least:.4g} is velocity feedback alone)")
        kfac = 2 * (target_damping * math.sqrt(kvfv) - ch.delta_h) / ch.omega_h
    kfac = 0.0 if kfac is None else kfac
    require_non_negative(owner, "kfac", kfac, "s")
    damping = omega / 2 * (2 * ch.delta_h / (ch.omega_h * kvfv) + kfac / kvfv)
    loop_gain = 2 * damping * omega * factor
    scale = _area(servo) / ch.K_qi
    kp = loop_gain * kvfv * scale
    feedbacks = (VelocityFeedback(gain=(kvfv - 1) * scale), AccelerationFeedback(gain=kfac * scale))
    return RuleDesign(
        name=owner, controller=_controller(servo, PID(kp=kp), feedbacks), K_v=loop_gain,
        quantities={"omega_h": ch.omega_h, "delta_h": ch.delta_h, "K_vfv": kvfv, "K_fAC": kfac,
                    "omega_h_prime": omega, "delta_h_prime": damping, "K_v": loop_gain, "kp": kp,
                    "velocity_gain": feedbacks[0].gain, "acceleration_gain": feedbacks[1].gain,
                    "stiffness_ratio": kvfv * (1 + kfac * ch.omega_h / (2 * ch.delta_h))},
        notes=(_where(ch), _IDEAL_VALVE + "; the book asks for a high-response valve with low threshold",
               "the margin is that of the position loop (broken at the position feedback); "
               "at the valve input a static valve leaves the phase above −180°"),
        formulas=("ω′_h = ω_h·√K_vfv  (Rydberg §7.9.1)",
                  "δ′_h = (ω′_h/2)·(2δ_h/(ω_h·K_vfv) + K_fAC/K_vfv)  (§7.9.1)",
                  "K′_v = 2·δ′_h·ω′_h·10^(−A_m/20)  (eq. 4-26b; the book's K′_v = δ′_h·ω′_h at 6 dB)",
                  "k_p = K′_v·K_vfv·A_p/K_qi  (K′_v = K′_P·(K_qi/A_p)·(K_f/K_vfv))",
                  "velocity gain = (K_vfv − 1)·A_p/K_qi;  acceleration gain = K_fAC·A_p/K_qi",
                  "S_c,va/S_c = K_vfv·(1 + K_fAC·ω_h/(2δ_h))  (§7.9.1, [D] identity)"),
    )


def rydberg_pressure_feedback(servo: ValveControlledServo, point: OperatingPoint | None = None, *,
                              target_damping: float, amplitude_margin_db: float = 6.0,
                              high_pass_time: float | None = None) -> RuleDesign:
    """P control with proportional or dynamic load-pressure feedback for a target damping (Rydberg §7.2).

    The feedback raises K_ce to ``K′ce = K_ce + gain·K_qi`` (A/Pa gain) and with it the damping.
    In the model of §2.3.1, ``2δh·ωh = K_ce·K_h/A_p² + b`` and ``ωh² = ω_s² + K_ce·K_h/A_p²·b``
    (``ω_s = √(K_h/M_t)``, ``b = B_p/M_t``, read off the plant's ωh, δh), so the K′ce that gives δ′h is::

        K′ce·K_h/A_p² = b·(2δ′h² − 1) + 2δ′h·√(ω_s² − b²·(1 − δ′h²))

    which is the book's ``K′ce = K_ce·δ′h/δh`` without viscous friction (b = 0). The loop gain is
    re-tuned to the new mode, ``K_v = 2δ′h·ω′h·10^(−A_m/20)``, ``kp = K_v·A_p/K_qi``.

    Proportional feedback (``high_pass_time=None``) leaves ``S_c(0) = K_v·A_p²/K′ce``; dynamic
    feedback ``gain·τs/(1 + τs)`` keeps ``K_v·A_p²/K_ce`` (Appendix 1 c3) but shifts damping and
    phase near ωh unless 1/τ ≪ ωh, so certify its margin with ``analyse_loop``.

    Parameters
    ----------
    servo : ValveControlledServo
    point : OperatingPoint, optional
        Default the worst case.
    target_damping : float
        δ′h, above the plant's δh (pressure feedback can only add damping).
    amplitude_margin_db : float
        Required A_m, dB (≥ 0).
    high_pass_time : float, optional
        τ of dynamic feedback, s (choose 1/τ well below ωh); ``None`` for proportional.

    Returns
    -------
    RuleDesign
        Quantities ``omega_h``, ``delta_h``, ``omega_h_prime`` (rad/s), ``delta_h_prime``, ``K_ce``,
        ``K_ce_prime`` (m⁵/(N·s)), ``gain`` (A/Pa), ``K_v`` (1/s), ``kp`` (A/m), ``static_stiffness`` (N/m).
    """
    owner = "rydberg_pressure_feedback"
    factor = _margin_factor(owner, amplitude_margin_db)
    if high_pass_time is not None:
        require_positive(owner, "high_pass_time", high_pass_time, "s")
    _, ch = _model(servo, point)
    require_in_range(owner, "target_damping", target_damping, ch.delta_h, math.inf,
                     f"(above the plant's δh = {ch.delta_h:.4g}: pressure feedback only adds damping)",
                     open_low=True)
    area = _area(servo)
    friction = 2 * ch.delta_h * ch.omega_h - ch.K_ce * ch.K_h / area**2
    valve_share = friction * (2 * target_damping**2 - 1) + 2 * target_damping * math.sqrt(
        ch.omega_h_spring**2 - friction**2 * (1 - target_damping**2))
    effective = valve_share * area**2 / ch.K_h
    omega = (valve_share + friction) / (2 * target_damping)
    loop_gain = 2 * target_damping * omega * factor
    kp = loop_gain * area / ch.K_qi
    feedback = PressureFeedback(gain=(effective - ch.K_ce) / ch.K_qi, high_pass_time=high_pass_time)
    static = effective if high_pass_time is None else ch.K_ce
    return RuleDesign(
        name=owner, controller=_controller(servo, PID(kp=kp), (feedback,)), K_v=loop_gain,
        quantities={"omega_h": ch.omega_h, "delta_h": ch.delta_h, "omega_h_prime": omega,
                    "delta_h_prime": target_damping, "K_ce": ch.K_ce, "K_ce_prime": effective, "gain": feedback.gain,
                    "K_v": loop_gain, "kp": kp, "static_stiffness": loop_gain * area**2 / static},
        notes=(_where(ch), _IDEAL_VALVE,
               "proportional: static stiffness K_v·A_p²/K′_ce" if high_pass_time is None else
               f"dynamic (τ = {high_pass_time:.4g} s): static stiffness K_v·A_p²/K_ce; δ′_h and A_m hold only "
               "for 1/τ ≪ ω_h"),
        formulas=("K′_ce = K_ce + K_sa·K_pf·K_qi  (Rydberg §7.2)",
                  "K′_ce·K_h/A_p² = b·(2δ′_h² − 1) + 2δ′_h·√(ω_s² − b²·(1 − δ′_h²)), b = 2δ_h·ω_h − K_ce·K_h/A_p²  "
                  "(§2.3.1 model; = K_ce·δ′_h/δ_h for B_p = 0, §7.2)",
                  "K_v = 2·δ′_h·ω′_h·10^(−A_m/20)  (eq. 4-26b)",
                  "k_p = K_v·A_p/K_qi;  pressure gain = (K′_ce − K_ce)/K_qi",
                  "S_c(0) = K_v·A_p²/K′_ce (proportional), K_v·A_p²/K_ce (dynamic)  (§7.2)"),
    )


def critical_gain(servo: ValveControlledServo, point: OperatingPoint | None = None) -> CriticalGain:
    """The P gain at which the position loop self-oscillates, and the period (step 1–2 of Rydberg §9.4).

    Measured exactly, valve dynamics included: the certified gain margin of
    :func:`~workbench.analysis.analyse_position_loop` at a trial gain, times that gain; the
    period is 2π/ω180. For an ideal valve ``K_v,crit = 2δh·ωh`` and ``T_C = 2π/ωh``
    (eq. 4-25), which serves as the trial gain.

    Raises
    ------
    ParameterError
        If the loop's phase never reaches −180° (no finite critical gain).
    """
    point, ch = _model(servo, point)
    return _critical_gain(servo, point, ch)


def _critical_gain(servo: ValveControlledServo, point: OperatingPoint, ch: HydraulicCharacteristics) -> CriticalGain:
    trial = 2 * ch.delta_h * ch.omega_h * _area(servo) / (ch.K_qi * servo.transducer_gain)
    analysis = analyse_position_loop(servo, trial, point)
    crossovers = phase_crossovers(analysis.loop.open_loop)
    if not crossovers:
        raise ParameterError("servo", type(servo).__name__, "a position loop whose phase reaches −180° "
                             "(a finite critical gain)", "critical_gain")
    # the smallest gain that takes a crossover to −1, above the trial gain (|L| < 1) or below it (|L| > 1)
    first = min(crossovers, key=lambda crossover: crossover.value_db)
    factor = 10 ** (first.value_db / 20)
    return CriticalGain(gain=trial * factor * servo.transducer_gain, K_v=analysis.K_v * factor,
                        frequency=first.frequency, period=2 * math.pi / first.frequency)


def _pid_design(name: str, servo: ValveControlledServo, ch: HydraulicCharacteristics, critical: CriticalGain,
                gains: tuple[float, float, float], derivative_filter_factor: float, sample_time: float | None,
                quantities: Mapping[str, float], formulas: tuple[str, ...]) -> RuleDesign:
    """A critical-gain rule's PID (parallel gains ``kp, ki, kd``), derivative filter ``T_f = (kd/kp)/N``."""
    require_positive(name, "derivative_filter_factor", derivative_filter_factor, "")
    kp, ki, kd = gains
    filter_time = kd / (kp * derivative_filter_factor)
    pid = PID(kp=kp, ki=ki, kd=kd, derivative_filter_time=filter_time)
    loop_gain = kp * ch.K_qi / _area(servo)
    return RuleDesign(
        name=name, controller=_controller(servo, pid, sample_time=sample_time), K_v=loop_gain,
        quantities={"K_C": critical.gain, "T_C": critical.period, **quantities, "T_f": filter_time,
                    "K_v": loop_gain},
        notes=(_where(ch),
               f"K_C = {critical.gain:.4g} A/m, T_C = {critical.period:.4g} s from the certified P loop "
               "(valve dynamics included)",
               "a first attempt for a lightly damped loop (Rydberg §9.4): certify and tune"),
        formulas=formulas + ((f"T_f = T_d/N, T_d = k_d/k_p, N = {derivative_filter_factor:g}  "
                              "(Rydberg §9.3.4 filter T_D/N; D on the measurement)",) if kd else ()),
    )


def takahashi(servo: ValveControlledServo, point: OperatingPoint | None = None, *, sample_time: float,
              derivative_filter_factor: float = 10.0) -> RuleDesign:
    """Sampled PID by Takahashi et al.'s rules (Rydberg §9.4, ref. [3])::

        T_D = 0.075·K_C·T_C,   1/T_I = 1.2·K_C/T_C,   K_P = 0.6·K_C − 0.5·T_s/T_I

    in the book's independent-gain form, here ``kp = K_P``, ``ki = 1/T_I``, ``kd = T_D`` with K_C
    in A/m from :func:`critical_gain`; the controller is sampled at ``T_s``. These are the
    closed-loop Ziegler–Nichols PID values with a sampling correction on K_P.

    Parameters
    ----------
    servo : ValveControlledServo
    point : OperatingPoint, optional
        Default the worst case.
    sample_time : float
        T_s, s, in (0, T_C).
    derivative_filter_factor : float
        N of the derivative filter T_f = T_d/N (T_d = kd/kp), default 10.

    Returns
    -------
    RuleDesign
        Quantities ``K_C`` (A/m), ``T_C`` (s), ``T_s`` (s), ``K_P`` (A/m), ``1/T_I`` (A/(m·s)),
        ``T_D`` (A·s/m), ``T_f`` (s), ``K_v`` (1/s, of K_P).
    """
    owner = "takahashi"
    point, ch = _model(servo, point)
    critical = _critical_gain(servo, point, ch)
    require_in_range(owner, "sample_time", sample_time, 0.0, critical.period, "s (below T_C, so that K_P > 0)",
                     open_low=True, open_high=True)
    derivative = 0.075 * critical.gain * critical.period
    integral = 1.2 * critical.gain / critical.period
    proportional = 0.6 * critical.gain - 0.5 * sample_time * integral
    return _pid_design(
        owner, servo, ch, critical, (proportional, integral, derivative), derivative_filter_factor, sample_time,
        {"T_s": sample_time, "K_P": proportional, "1/T_I": integral, "T_D": derivative},
        ("T_D = 0.075·K_C·T_C  (Takahashi et al. [3], Rydberg §9.4)", "1/T_I = 1.2·K_C/T_C",
         "K_P = 0.6·K_C − 0.5·T_s/T_I", "k_p = K_P, k_i = 1/T_I, k_d = T_D  (independent-gain form, §9.3.4)"),
    )


def ziegler_nichols(servo: ValveControlledServo, point: OperatingPoint | None = None, *, kind: str = "PID",
                    derivative_filter_factor: float = 10.0) -> RuleDesign:
    """Continuous P, PI or PID by the closed-loop Ziegler–Nichols rules from K_C and T_C.

    P: ``Kp = 0.5·K_C``; PI: ``0.45·K_C``, ``T_i = T_C/1.2``; PID: ``0.6·K_C``, ``T_i = T_C/2``,
    ``T_d = T_C/8`` — in parallel form ``kp``, ``ki = kp/T_i``, ``kd = kp·T_d`` (Rydberg §9.4
    notes that Takahashi's rules are these with a sampling correction).

    Parameters
    ----------
    servo : ValveControlledServo
    point : OperatingPoint, optional
        Default the worst case.
    kind : {"P", "PI", "PID"}
    derivative_filter_factor : float
        N of the derivative filter T_f = T_d/N, default 10.

    Returns
    -------
    RuleDesign
        Quantities ``K_C`` (A/m), ``T_C`` (s), ``kp`` (A/m), ``T_i``, ``T_d`` (s), ``T_f`` (s),
        ``K_v`` (1/s, of kp); ``T_i`` is ``inf`` without integral action.
    """
    owner = "ziegler_nichols"
    if kind not in ZIEGLER_NICHOLS:
        raise ParameterError("kind", kind, f"one of {sorted(ZIEGLER_NICHOLS)}", owner)
    point, ch = _model(servo, point)
    critical = _critical_gain(servo, point, ch)
    proportional_ratio, integral_ratio, derivative_ratio = ZIEGLER_NICHOLS[kind]
    kp = proportional_ratio * critical.gain
    integral_time, derivative_time = integral_ratio * critical.period, derivative_ratio * critical.period
    return _pid_design(
        f"{owner}_{kind}", servo, ch, critical, (kp, kp / integral_time, kp * derivative_time),
        derivative_filter_factor, None, {"kp": kp, "T_i": integral_time, "T_d": derivative_time},
        (f"K_p = {proportional_ratio:g}·K_C, T_i = {integral_ratio:.4g}·T_C, T_d = {derivative_ratio:g}·T_C  "
         "(Ziegler–Nichols closed loop)", "k_i = K_p/T_i, k_d = K_p·T_d  (parallel form)"),
    )
