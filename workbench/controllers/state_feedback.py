"""State feedback for a valve-controlled servo: pole placement, LQR, integral action, observer.

The design model is the servo linearized at an operating point ``(x0, u0)`` (exact Jacobians,
:meth:`~workbench.plants.base.Plant.linearize`), states ``position, velocity, pressure_a,
pressure_b`` and the spool states of a dynamic valve. The law, in SI units (Franklin, Powell &
Emami-Naeini, *Feedback Control of Dynamic Systems*, §7.5 control law, §7.7 estimator, §7.9
reference input, §7.10 integral control)::

    i     = sat( u0 − K·(x̂ − x_ref) − Ki·z )
    x_ref = x0 + e_p·(r − xp0)                 reference r = position set-point, e_p the position unit vector
    z'    = r − xp                             integral action (only with ``integral=True``), xp measured
    x̂     = x0 + C⁺·(y − y0)                   when the measured signals y determine the state
    x̂     = x0 + x̃,                            otherwise: full-order Luenberger observer (Luenberger 1964)
    x̃'    = A·x̃ + B·(i − u0) + L·(y − y0 − C·x̃ − D·(i − u0))

``C, D`` are the rows of the linearized servo outputs that are measured, ``y0`` their values at the
operating point. The observer is driven by the saturated current, the one the valve receives, so
the estimate stays right when the command saturates; the integral has no anti-windup.

Scaling. Gains are designed on ``x_s = x/state_scale`` (half the stroke, the velocity at rated
flow, the supply pressure, the normalised spool), ``u_s = i/rated_current``,
``z_s = z/(position scale · 1 s)`` and ``y_s = y/output scale`` (the largest entry of the row of
``C·diag(state_scale)``), which makes ``A`` and ``B`` of order 1–10³ instead of 10⁻⁶–10¹¹. Pole
placement does not depend on the scaling; the LQR weights ``Q, R`` and the observer noise
intensities are in these scaled units (Bryson's rule: a weight of 1 penalises a typical magnitude).

Fixed modes. A mode that the current cannot move (uncontrollable) or the measurements cannot see
(unobservable) keeps its eigenvalue whatever the gains: the design places only the controllable
(observable) part, found by an orthogonal Kalman decomposition (Krylov basis, relative rank
tolerance :data:`RANK_TOLERANCE`), and requires the fixed modes to be stable. The case that
matters here: at mid-stroke of a symmetric cylinder with a matched valve the pressure sum
``pA + pB`` is decoupled from the current and the velocity (it decays at ``−4·βe·Kce/Vt``); it is
uncontrollable, and unobservable from position and load pressure. There, a static-valve servo takes
three regulator poles, not four, and the closed loop has the requested poles plus the fixed ones.
"""

from __future__ import annotations

import functools
import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass

import casadi as ca
import control
import numpy as np

from workbench.controllers.blocks import SIGNALS
from workbench.controllers.parameters import Parameter
from workbench.controllers.protocol import linearized_law
from workbench.controllers.protocol import saturate as saturate_command
from workbench.errors import ParameterError
from workbench.plants.base import OperatingPoint
from workbench.plants.servo import ValveControlledServo
from workbench.plants.validation import require_current_input

RANK_TOLERANCE = 1e-9
"""A Krylov direction is new when its part orthogonal to the basis exceeds this fraction of ‖A‖ (‖b‖)."""

INTEGRAL_TIME_SCALE = 1.0
"""Time scale of the integral state, s: ``z`` is scaled by (position scale) × this."""

MEASURABLE = tuple(name for name in SIGNALS if name != "reference")
"""Signals a state-feedback controller may measure (plant outputs named in :data:`SIGNALS`)."""

OWNER = "StateFeedbackController"


def _frozen(values, shape=None) -> np.ndarray:
    array = np.array(values, dtype=float)
    if shape is not None:
        array = array.reshape(shape)
    array.setflags(write=False)
    return array


@dataclass(frozen=True, eq=False)
class LinearModel:
    """The servo linearized at the design point: ``δx' = A·δx + B·δi`` (load force left out).

    Attributes
    ----------
    state_names : tuple of str
        The servo's states (SI: m, m/s, Pa, normalised spool).
    state_matrix : ndarray, shape (n, n)
        A, 1/s.
    input_matrix : ndarray, shape (n,)
        B, the column of the valve current, state units per A·s.
    operating_state : ndarray, shape (n,)
        x0, SI.
    operating_current : float
        u0, A.
    state_scale : ndarray, shape (n,)
        Design scaling of the states (the servo's ``state_scale``), SI.
    current_scale : float
        Design scaling of the current (the rated current), A.
    """

    state_names: tuple[str, ...]
    state_matrix: np.ndarray
    input_matrix: np.ndarray
    operating_state: np.ndarray
    operating_current: float
    state_scale: np.ndarray
    current_scale: float

    @classmethod
    def of(cls, servo: ValveControlledServo, point: OperatingPoint) -> LinearModel:
        """Linearize ``servo`` at ``point``; its first input must be the valve current."""
        require_current_input(servo, OWNER, "state feedback")
        plant = servo.linearize(point)
        n = len(servo.state_names)
        return cls(tuple(servo.state_names), _frozen(plant.A, (n, n)), _frozen(plant.B[:, 0]),
                   _frozen(point.state), float(point.input[0]), _frozen(servo.state_scale),
                   float(servo.input_scale[0]))

    @property
    def position_index(self) -> int:
        return self.state_names.index("position")


@dataclass(frozen=True, eq=False)
class Measurement:
    """The measured servo outputs, linearized: ``δy = C·δx + D·δi``.

    Attributes
    ----------
    names : tuple of str
        Measured signals in :data:`~workbench.controllers.blocks.SIGNALS` order.
    output_matrix : ndarray, shape (m, n)
        C.
    feedthrough : ndarray, shape (m,)
        D, the column of the valve current.
    operating_output : ndarray, shape (m,)
        y0, SI.
    output_scale : ndarray, shape (m,)
        Design scaling of each signal: the largest entry of its row of ``C·diag(state_scale)``
        (1 for a signal that no state moves).
    """

    names: tuple[str, ...]
    output_matrix: np.ndarray
    feedthrough: np.ndarray
    operating_output: np.ndarray
    output_scale: np.ndarray

    @classmethod
    def of(cls, servo: ValveControlledServo, point: OperatingPoint, measured: Sequence[str]) -> Measurement:
        """The rows of ``servo.linearize(point)`` named by ``measured``."""
        if isinstance(measured, str):
            raise ParameterError("measured", measured, "a sequence of signal names, not one string", OWNER)
        measured = tuple(measured)
        valid = [name for name in MEASURABLE if name in servo.output_names]
        unknown = [name for name in measured if name not in valid]
        if unknown:
            raise ParameterError("measured", measured, f"names among {valid} (unknown: {unknown})", OWNER)
        if len(set(measured)) != len(measured):
            raise ParameterError("measured", measured, "distinct signal names", OWNER)
        if not measured:
            raise ParameterError("measured", measured, "at least 'position': nothing else observes it", OWNER)
        names = tuple(name for name in MEASURABLE if name in measured)
        rows = [servo.output_names.index(name) for name in names]
        plant = servo.linearize(point)
        c = np.asarray(plant.C, dtype=float)[rows, :]
        scale = np.max(np.abs(c * servo.state_scale[None, :]), axis=1)
        outputs = servo.outputs(point.state, point.input)[rows]
        return cls(names, _frozen(c), _frozen(np.asarray(plant.D, dtype=float)[rows, 0]), _frozen(outputs),
                   _frozen(np.where(scale > 0, scale, 1.0)))


@dataclass(frozen=True)
class DesignRecord:
    """How the gains were obtained.

    Attributes
    ----------
    method : {"pole placement", "lqr"}
    uncontrollable_modes : tuple of complex
        Eigenvalues (1/s) of the regulator design model that no gain moves; they stay in the closed loop.
    unobservable_modes : tuple of complex
        Eigenvalues (1/s) of the plant that the measurements do not see; they stay in the observer
        error dynamics (empty without an observer).
    """

    method: str
    uncontrollable_modes: tuple[complex, ...] = ()
    unobservable_modes: tuple[complex, ...] = ()


@dataclass(frozen=True)
class ObserverWeights:
    """Noise intensities of a steady-state Kalman filter used as the observer (``control.lqe``, G = I).

    Attributes
    ----------
    process_noise : array_like, shape (n, n) or (n,)
        Intensity of white noise on every scaled state derivative; a vector is a diagonal.
    measurement_noise : array_like, shape (m, m) or (m,)
        Intensity of white noise on every scaled measured signal (``measured`` in
        :data:`~workbench.controllers.blocks.SIGNALS` order); a vector is a diagonal.
    """

    process_noise: object
    measurement_noise: object


# -- linear-algebra helpers ---------------------------------------------------------------------------

@dataclass(frozen=True)
class _Split:
    """Orthogonal Kalman decomposition ``Tᵀ·A·T = [[A11, A12], [0, A22]]``, ``Tᵀ·B = [B1; 0]``."""

    basis: np.ndarray
    rank: int
    fixed_modes: np.ndarray


def _reachable_split(a: np.ndarray, b: np.ndarray) -> _Split:
    """Split off the part of ``(A, B)`` the input reaches (block Krylov basis, Gram–Schmidt twice)."""
    n = a.shape[0]
    basis = np.zeros((n, 0))
    norm_a = np.linalg.norm(a, 2)
    candidates = [(column, np.linalg.norm(column)) for column in b.T]
    while candidates and basis.shape[1] < n:
        vector, reference = candidates.pop(0)
        for _ in range(2):
            vector = vector - basis @ (basis.T @ vector)
        length = np.linalg.norm(vector)
        if reference > 0 and length > RANK_TOLERANCE * reference:
            basis = np.column_stack([basis, vector / length])
            candidates.append((a @ basis[:, -1], norm_a))
    rank = basis.shape[1]
    if rank < n:
        complement = np.linalg.svd(np.eye(n) - basis @ basis.T)[0][:, :n - rank]
        basis = np.column_stack([basis, complement])
    rest = basis[:, rank:]
    return _Split(basis, rank, np.linalg.eigvals(rest.T @ a @ rest) if rank < n else np.zeros(0, dtype=complex))


def _modes(values: np.ndarray) -> tuple[complex, ...]:
    return tuple(complex(v) for v in np.sort_complex(values))


def _require_stable_fixed_modes(split: _Split, name: str, value, hint: str) -> None:
    """Raise unless every mode outside the reachable part of ``split`` is stable (stabilisable, detectable)."""
    unstable = split.fixed_modes[split.fixed_modes.real >= 0]
    if unstable.size:
        raise ParameterError(name, value, f"such that no unstable or marginal mode is {hint} (the modes "
                             f"{_modes(unstable)} 1/s are, and no gain moves them)", OWNER)


def _checked_poles(name: str, poles, count: int, fixed: np.ndarray) -> np.ndarray:
    values = np.atleast_1d(np.asarray(poles, dtype=complex)).ravel()
    keep = f" (the fixed modes {_modes(fixed)} stay)" if fixed.size else ""
    if values.size != count:
        raise ParameterError(name, poles, f"{count} poles, one per movable mode{keep}", OWNER)
    if not np.all(np.isfinite(values)) or np.any(values.real >= 0):
        raise ParameterError(name, poles, "finite poles with negative real parts, 1/s", OWNER)
    if not np.allclose(np.sort_complex(values), np.sort_complex(values.conj()), rtol=1e-12, atol=0):
        raise ParameterError(name, poles, "real poles and complex-conjugate pairs", OWNER)
    return values


def _place(name: str, a: np.ndarray, b: np.ndarray, split: _Split, poles) -> np.ndarray:
    """Gain ``F`` (inputs × n) with ``eig(A − B·F)`` = ``poles`` ∪ the fixed modes of ``split``.

    ``control.place`` (Kautsky, Nichols & Van Dooren 1985) on the reachable block; the fixed
    block gets no gain.
    """
    values = _checked_poles(name, poles, split.rank, split.fixed_modes)
    t, k = split.basis, split.rank
    try:
        gain = control.place((t.T @ a @ t)[:k, :k], (t.T @ b)[:k], values)
    except ValueError as error:
        raise ParameterError(name, poles, f"placeable poles ({error})", OWNER) from error
    return np.column_stack([np.asarray(gain), np.zeros((b.shape[1], a.shape[0] - k))]) @ t.T


def _weight(name: str, value, size: int, definite: bool) -> np.ndarray:
    """A symmetric positive (semi-)definite weight from a matrix, a diagonal vector or a scalar (size 1)."""
    matrix = np.atleast_1d(np.asarray(value, dtype=float))
    if matrix.ndim == 1:
        matrix = np.diag(matrix)
    kind = "positive definite" if definite else "positive semi-definite"
    if matrix.shape != (size, size) or not np.all(np.isfinite(matrix)):
        raise ParameterError(name, value, f"a finite {size}×{size} matrix or length-{size} diagonal, {kind}",
                             OWNER)
    if not np.allclose(matrix, matrix.T, rtol=1e-12, atol=0):
        raise ParameterError(name, value, f"symmetric and {kind}", OWNER)
    smallest = np.linalg.eigvalsh(matrix).min()
    floor = 0.0 if definite else -1e-12 * np.abs(matrix).max()  # round-off allowance for semi-definite
    if smallest <= floor if definite else smallest < floor:
        raise ParameterError(name, value, f"{kind} (smallest eigenvalue {smallest:.3g})", OWNER)
    return matrix


# -- scaled design models -----------------------------------------------------------------------------

@dataclass(frozen=True)
class _Scaled:
    """A design model in scaled variables and the scales that undo it."""

    a: np.ndarray
    b: np.ndarray
    state_scale: np.ndarray
    input_scale: np.ndarray


def _augmented(model: LinearModel, integral: bool) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Physical ``(A, B)`` of the regulator, augmented by ``z' = r − xp`` with ``integral``, and the state scale."""
    a, b, scale = model.state_matrix, model.input_matrix[:, None], model.state_scale
    if not integral:
        return a, b, scale
    n = a.shape[0]
    row = np.zeros((1, n + 1))
    row[0, model.position_index] = -1.0
    return (np.vstack([np.column_stack([a, np.zeros(n)]), row]), np.vstack([b, [[0.0]]]),
            np.append(scale, scale[model.position_index] * INTEGRAL_TIME_SCALE))


def _regulator_model(model: LinearModel, integral: bool) -> _Scaled:
    """The regulator pair ``(A, B)`` in scaled variables."""
    a, b, scale = _augmented(model, integral)
    current = np.array([model.current_scale])
    return _Scaled(a * scale[None, :] / scale[:, None], b * current[None, :] / scale[:, None], scale, current)


def _observer_model(model: LinearModel, measurement: Measurement) -> _Scaled:
    """The dual pair ``(Aᵀ, Cᵀ)`` of the observer, scaled (its 'input scale' is the output scale)."""
    scale, outputs = model.state_scale, measurement.output_scale
    a = model.state_matrix * scale[None, :] / scale[:, None]
    c = measurement.output_matrix * scale[None, :] / outputs[:, None]
    return _Scaled(a.T, c.T, scale, outputs)


def _unscaled_gain(scaled: _Scaled, gain: np.ndarray) -> np.ndarray:
    """Physical ``K`` from the scaled regulator gain of ``u_s = −K_s·x_s``."""
    return scaled.input_scale[:, None] * gain / scaled.state_scale[None, :]


def _unscaled_observer_gain(dual: _Scaled, dual_gain: np.ndarray) -> np.ndarray:
    """Physical ``L`` (n × m) from the gain ``L_sᵀ`` of the scaled dual pair (``x̃_s' = … + L_s·y_s``)."""
    return dual.state_scale[:, None] * dual_gain.T / dual.input_scale[None, :]


def _needs_observer(model: LinearModel, measurement: Measurement) -> bool:
    scaled = measurement.output_matrix * model.state_scale[None, :] / measurement.output_scale[:, None]
    return np.linalg.matrix_rank(scaled, tol=RANK_TOLERANCE * max(np.abs(scaled).max(), 1e-300)) < len(
        model.state_names)


# -- the controller -------------------------------------------------------------------------------------

@dataclass(frozen=True, eq=False)
class StateFeedbackController:
    """State feedback ``i = u0 − K·(x̂ − x_ref) − Ki·z`` about an operating point; see the module docstring.

    Build it with :meth:`pole_placement` or :meth:`lqr`. It satisfies
    :class:`~workbench.controllers.protocol.Controller`: reads ``reference`` and the measured signals,
    commands the valve current; continuous only; no tunable parameters (the gains are designed
    here, not tuned).

    Attributes
    ----------
    model : LinearModel
        The design model (servo linearized at the operating point).
    measurement : Measurement
        The measured signals.
    gain : ndarray, shape (n,)
        K, A per SI unit of each state of ``model.state_names`` (A/m, A·s/m, A/Pa, A).
    integral_gain : float or None
        Ki, A/(m·s), on ``z = ∫(r − xp)dt``; with the sign convention ``−Ki·z`` it is negative for a
        servo whose positive current drives the position up. ``None``: no integral action.
    observer_gain : ndarray, shape (n, m) or None
        L, state units per measured-signal unit; ``None`` when the measured signals determine the
        state (then ``x̂ = x0 + C⁺·(y − y0)``).
    output_limits : (float, float) or None
        Current saturation (lower, upper), A; must contain ``u0``.
    sample_time : None
        Continuous only; anything else raises :class:`ParameterError`.
    design : DesignRecord or None
        How the gains were obtained (set by the constructors).

    Examples
    --------
    The Appendix-1 servo at mid-stroke, position and load pressure measured: the pressure sum is
    uncontrollable and unobservable there, so three regulator and three observer poles are placed.

    >>> from workbench.plants import FourWayValve, SymmetricCylinder, MassLoad, Fluid, ValveControlledServo
    >>> servo = ValveControlledServo(
    ...     valve=FourWayValve(rated_flow=0.0015, rated_current=0.05, centre_leakage=1.2e-11),
    ...     actuator=SymmetricCylinder(piston_area=0.002, stroke=1.0),
    ...     load=MassLoad(mass=900.0), fluid=Fluid(bulk_modulus=1e9), supply_pressure=21e6)
    >>> point = servo.operating_point(position=0.5)
    >>> controller = StateFeedbackController.pole_placement(
    ...     servo, point, poles=[-40, -50 + 40j, -50 - 40j], measured=("position", "load_pressure"),
    ...     observer_poles=[-200, -250 + 100j, -250 - 100j], output_limits=(-0.05, 0.05))
    >>> controller.signals
    ('reference', 'position', 'load_pressure')
    >>> [complex(round(m.real, 2), round(m.imag, 2)) for m in controller.design.uncontrollable_modes]
    [(-24+0j)]
    """

    model: LinearModel
    measurement: Measurement
    gain: np.ndarray
    integral_gain: float | None = None
    observer_gain: np.ndarray | None = None
    output_limits: tuple[float, float] | None = None
    sample_time: float | None = None
    design: DesignRecord | None = None

    def __post_init__(self) -> None:
        n, m = len(self.model.state_names), len(self.measurement.names)
        if self.sample_time is not None:
            raise ParameterError("sample_time", self.sample_time, "None: state feedback is continuous only", OWNER)
        if np.shape(self.gain) != (n,) or not np.all(np.isfinite(self.gain)):
            raise ParameterError("gain", self.gain, f"{n} finite gains, one per state {self.model.state_names}", OWNER)
        if self.integral_gain is not None:
            if not math.isfinite(self.integral_gain):
                raise ParameterError("integral_gain", self.integral_gain, "a finite number in A/(m*s)", OWNER)
            if "position" not in self.measurement.names:
                raise ParameterError("measured", self.measurement.names,
                                     "signals including 'position' for integral action", OWNER)
        if self.observer_gain is None and _needs_observer(self.model, self.measurement):
            raise ParameterError("observer_gain", None, f"an n×m observer gain: {self.measurement.names} do not "
                                 f"determine the states {self.model.state_names}", OWNER)
        if self.observer_gain is not None and (np.shape(self.observer_gain) != (n, m)
                                               or not np.all(np.isfinite(self.observer_gain))):
            raise ParameterError("observer_gain", self.observer_gain, f"a finite {n}×{m} matrix", OWNER)
        if self.output_limits is not None:
            lower, upper = self.output_limits
            if not (math.isfinite(lower) and math.isfinite(upper)) or lower >= upper:
                raise ParameterError("output_limits", self.output_limits, "(lower, upper) A with lower < upper",
                                     OWNER)
            if not lower < self.model.operating_current < upper:
                raise ParameterError("output_limits", self.output_limits,
                                     f"limits containing the operating current {self.model.operating_current:g} A",
                                     OWNER)

    # -- constructors ----------------------------------------------------------------------------------
    @classmethod
    def pole_placement(
        cls,
        servo: ValveControlledServo,
        point: OperatingPoint,
        poles: Sequence[complex],
        measured: Sequence[str] = ("position", "velocity", "pressure_a", "pressure_b"),
        observer_poles: Sequence[complex] | None = None,
        integral: bool = False,
        output_limits: tuple[float, float] | None = None,
    ) -> StateFeedbackController:
        """Place the regulator (and observer) poles (``control.place``: Kautsky, Nichols & Van Dooren 1985).

        Parameters
        ----------
        servo : ValveControlledServo
            First input the valve current (no ``amplifier_gain``).
        point : OperatingPoint
            Design operating point, e.g. ``servo.operating_point(position=0.2)``.
        poles : sequence of complex
            Regulator poles, 1/s: one per controllable mode of the (augmented) model — ``n`` states,
            ``+1`` with ``integral``, minus the uncontrollable modes (see the module docstring).
            Distinct, negative real parts, complex ones in conjugate pairs.
        measured : sequence of str
            Measured signals among :data:`MEASURABLE`. Default: every physical state.
        observer_poles : sequence of complex, optional
            Observer error poles, 1/s, one per observable mode; required when the measured signals
            do not determine the state (a dynamic valve's spool is never measured), not allowed otherwise.
            Two to six times faster than the regulator is the usual choice (Franklin et al. §7.7).
        integral : bool
            Add integral action on the position error (``position`` must be measured).
        output_limits : (float, float), optional
            Current saturation, A.

        Returns
        -------
        StateFeedbackController

        Raises
        ------
        ParameterError
            A wrong number of poles (the message names the fixed modes), unstable or unpaired poles,
            unknown or unobservable measurements, an unstable uncontrollable or unobservable mode,
            an observer given or missing where it is not or is needed.
        """
        model = LinearModel.of(servo, point)
        measurement = Measurement.of(servo, point, measured)
        regulator = _regulator_model(model, integral)
        controllable = _require_stabilisable(model, regulator)
        gain = _place("poles", regulator.a, regulator.b, controllable, poles)
        observer_gain, unobservable = None, np.zeros(0)
        if _observer_required(model, measurement, observer_poles, "observer_poles"):
            dual = _observer_model(model, measurement)
            observable = _require_detectable(measurement, dual)
            unobservable = observable.fixed_modes
            observer_gain = _unscaled_observer_gain(dual, _place("observer_poles", dual.a, dual.b, observable,
                                                                 observer_poles))
        design = DesignRecord("pole placement", _modes(controllable.fixed_modes), _modes(unobservable))
        return cls._designed(model, measurement, _unscaled_gain(regulator, gain)[0], integral, observer_gain,
                             output_limits, design)

    @classmethod
    def lqr(
        cls,
        servo: ValveControlledServo,
        point: OperatingPoint,
        Q,
        R,
        measured: Sequence[str] = ("position", "velocity", "pressure_a", "pressure_b"),
        integral: bool = False,
        observer_weights: ObserverWeights | None = None,
        output_limits: tuple[float, float] | None = None,
    ) -> StateFeedbackController:
        """Linear-quadratic regulator on the scaled model (``control.lqr``), observer by ``control.lqe``.

        Minimises ``∫ (x_sᵀ·Q·x_s + R·u_s²) dt`` over the scaled states (``z_s`` last with
        ``integral``) and current. With every state measured the loop broken at the valve has the
        LQR margins — ``|1 + L(jω)| ≥ 1``: gain margin from −6 dB to +∞, phase margin ≥ 60° (Anderson &
        Moore, *Optimal Control: Linear Quadratic Methods*, §5.4); an observer voids that guarantee
        (Doyle 1978, "Guaranteed margins for LQG regulators").

        Parameters
        ----------
        servo, point
            As for :meth:`pole_placement`.
        Q : array_like, shape (n, n) or (n,)
            State weight on the scaled (augmented) states, symmetric positive semi-definite; a vector
            is a diagonal. ``n`` counts the integral state with ``integral``.
        R : float or array_like, shape (1, 1)
            Weight on the scaled current, > 0.
        measured : sequence of str
            As for :meth:`pole_placement`.
        integral : bool
            Add integral action on the position error.
        observer_weights : ObserverWeights, optional
            Kalman-filter noise intensities; required when the measured signals do not determine
            the state, not allowed otherwise.
        output_limits : (float, float), optional
            Current saturation, A.

        Raises
        ------
        ParameterError
            Bad weights (shape, symmetry, definiteness), a pair ``(A, Q)`` without a stabilising
            solution, and the measurement errors of :meth:`pole_placement`.
        """
        model = LinearModel.of(servo, point)
        measurement = Measurement.of(servo, point, measured)
        regulator = _regulator_model(model, integral)
        size = regulator.a.shape[0]
        q, r = _weight("Q", Q, size, definite=False), _weight("R", R, 1, definite=True)
        uncontrollable = _require_stabilisable(model, regulator).fixed_modes
        gain = _solve_riccati("Q", Q, lambda: control.lqr(regulator.a, regulator.b, q, r)[0], regulator.a,
                              regulator.b)
        observer_gain, unobservable = None, np.zeros(0)
        if _observer_required(model, measurement, observer_weights, "observer_weights"):
            dual = _observer_model(model, measurement)
            unobservable = _require_detectable(measurement, dual).fixed_modes
            n, m = dual.a.shape[0], dual.b.shape[1]
            process = _weight("observer_weights.process_noise", observer_weights.process_noise, n, definite=False)
            noise = _weight("observer_weights.measurement_noise", observer_weights.measurement_noise, m,
                            definite=True)
            dual_gain = _solve_riccati("observer_weights", observer_weights,
                                       lambda: control.lqe(dual.a.T, np.eye(n), dual.b.T, process, noise)[0].T,
                                       dual.a, dual.b)
            observer_gain = _unscaled_observer_gain(dual, dual_gain)
        design = DesignRecord("lqr", _modes(uncontrollable), _modes(unobservable))
        return cls._designed(model, measurement, _unscaled_gain(regulator, gain)[0], integral, observer_gain,
                             output_limits, design)

    @classmethod
    def _designed(cls, model, measurement, augmented_gain, integral, observer_gain, output_limits, design):
        n = len(model.state_names)
        return cls(model=model, measurement=measurement, gain=_frozen(augmented_gain[:n]),
                   integral_gain=float(augmented_gain[n]) if integral else None,
                   observer_gain=None if observer_gain is None else _frozen(observer_gain),
                   output_limits=None if output_limits is None else tuple(output_limits), design=design)

    # -- the Controller protocol -------------------------------------------------------------------------
    @property
    def sampled(self) -> bool:
        return False

    @property
    def signals(self) -> tuple[str, ...]:
        """``reference`` and the measured signals, in :data:`~workbench.controllers.blocks.SIGNALS` order."""
        return ("reference",) + self.measurement.names

    @property
    def state_names(self) -> tuple[str, ...]:
        """``observer.<state>`` (the estimate's deviation from ``x0``, SI), then ``integral`` (m·s)."""
        estimate = () if self.observer_gain is None else tuple(f"observer.{s}" for s in self.model.state_names)
        return estimate + (("integral",) if self.integral_gain is not None else ())

    @property
    def parameters(self) -> tuple[Parameter, ...]:
        """None: the gains are the result of a design, not tunable parameters."""
        return ()

    @property
    def parameter_vector(self) -> np.ndarray:
        return np.zeros(0)

    def with_values(self, values: Mapping[str, float]) -> StateFeedbackController:
        """``self`` for an empty mapping; any name raises :class:`ParameterError` (there are no parameters)."""
        if values:
            raise ParameterError(", ".join(sorted(values)), dict(values),
                                 "no names: a state-feedback controller has no tunable parameters", OWNER)
        return self

    def law(self, state, signals, saturate: bool = True):
        """One evaluation of the control law on CasADi symbols or numbers.

        Parameters
        ----------
        state : casadi.SX or casadi.MX
            Controller states, ordered as :attr:`state_names`.
        signals : casadi.SX or casadi.MX
            Ordered as :attr:`signals` (SI, absolute values).
        saturate : bool
            Apply :attr:`output_limits` (``False`` gives the linear law of :meth:`to_statespace`).

        Returns
        -------
        derivative : casadi expression
            ``dx/dt`` of the controller states.
        current : casadi expression
            The (saturated) current command, A.
        unsaturated : casadi expression
            The command before saturation, A.
        """
        model, measurement = self.model, self.measurement
        n = len(model.state_names)
        reference, deviation = signals[0], signals[1:] - ca.DM(measurement.operating_output)
        if self.observer_gain is None:
            estimate = ca.mtimes(ca.DM(np.linalg.pinv(measurement.output_matrix)), deviation)
        else:
            estimate = state[:n]
        setpoint = np.zeros(n)
        setpoint[model.position_index] = 1.0
        offset = estimate - ca.DM(setpoint) * (reference - model.operating_state[model.position_index])
        unsaturated = model.operating_current - ca.mtimes(ca.DM(self.gain).T, offset)
        if self.integral_gain is not None:
            unsaturated = unsaturated - self.integral_gain * state[-1]
        current = saturate_command(unsaturated, self.output_limits) if saturate else unsaturated
        rates = []
        if self.observer_gain is not None:
            step = current - model.operating_current
            innovation = deviation - ca.mtimes(ca.DM(measurement.output_matrix), estimate) - ca.DM(
                measurement.feedthrough) * step
            rates.append(ca.mtimes(ca.DM(model.state_matrix), estimate) + ca.DM(model.input_matrix) * step
                         + ca.mtimes(ca.DM(self.observer_gain), innovation))
        if self.integral_gain is not None:
            rates.append(reference - signals[1 + measurement.names.index("position")])
        return ca.vertcat(*rates), current, unsaturated

    @functools.cached_property
    def function(self) -> ca.Function:
        """Compiled ``(x, s, p) -> (dx/dt, current, unsaturated)``; ``p`` is empty."""
        x, s, p = ca.SX.sym("x", len(self.state_names)), ca.SX.sym("s", len(self.signals)), ca.SX.sym("p", 0)
        return ca.Function("state_feedback", [x, s, p], list(self.law(x, s)), ["x", "s", "p"],
                           ["next", "current", "unsaturated"])

    def initial_state(self, signals: np.ndarray) -> np.ndarray:
        """Observer and integral states at rest: zero deviations from the design point."""
        return np.zeros(len(self.state_names))

    def to_statespace(self) -> control.StateSpace:
        """The linear controller (saturation ignored): inputs :attr:`signals` (deviations), output ``current``."""
        x, s = ca.SX.sym("x", len(self.state_names)), ca.SX.sym("s", len(self.signals))
        rate, _, command = self.law(x, s, saturate=False)
        return linearized_law(x, s, rate, command, self.signals, self.state_names, None)

    # -- design diagnostics --------------------------------------------------------------------------------
    @property
    def regulator_poles(self) -> np.ndarray:
        """Eigenvalues of the design model under state feedback (integral state included), 1/s."""
        gain = np.append(self.gain, [] if self.integral_gain is None else [self.integral_gain])
        a, b, _ = _augmented(self.model, self.integral_gain is not None)
        return np.linalg.eigvals(a - b @ gain[None, :])

    @property
    def observer_poles(self) -> np.ndarray:
        """Eigenvalues of the observer error dynamics ``A − L·C``, 1/s (empty without an observer)."""
        if self.observer_gain is None:
            return np.zeros(0, dtype=complex)
        return np.linalg.eigvals(self.model.state_matrix - self.observer_gain @ self.measurement.output_matrix)


def _observer_required(model: LinearModel, measurement: Measurement, setting, name: str) -> bool:
    """True if an observer is needed; raises if ``setting`` is missing where needed or given where not."""
    needed = _needs_observer(model, measurement)
    if needed and setting is None:
        raise ParameterError(name, None, f"given: {measurement.names} do not determine the states "
                             f"{model.state_names}, so an observer is needed", OWNER)
    if not needed and setting is not None:
        raise ParameterError(name, setting, f"None: {measurement.names} determine every state, no observer is used",
                             OWNER)
    return needed


def _require_stabilisable(model: LinearModel, regulator: _Scaled) -> _Split:
    """The controllable split of the regulator pair; raises if an uncontrollable mode is not stable."""
    split = _reachable_split(regulator.a, regulator.b)
    _require_stable_fixed_modes(split, "point", f"position {model.operating_state[model.position_index]:g}",
                                "uncontrollable")
    return split


def _require_detectable(measurement: Measurement, dual: _Scaled) -> _Split:
    """The observable split (of the dual pair); raises if an unobservable mode is not stable."""
    split = _reachable_split(dual.a, dual.b)
    _require_stable_fixed_modes(split, "measured", measurement.names, "unobservable")
    return split


def _solve_riccati(name: str, value, solve, a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Run an LQR/LQE solve, turning a failure or a non-stabilising gain into a :class:`ParameterError`."""
    valid = "weights that reach every marginal or unstable mode (e.g. position, 0 1/s): a stabilising Riccati solution"
    try:
        gain = np.atleast_2d(np.asarray(solve(), dtype=float))
    except (ValueError, np.linalg.LinAlgError, control.ControlArgument) as error:
        raise ParameterError(name, value, f"{valid} ({error})", OWNER) from error
    if np.any(np.linalg.eigvals(a - b @ gain).real >= 0):
        raise ParameterError(name, value, valid, OWNER)
    return gain
