"""Linear model predictive control of a valve-controlled servo, solved by OSQP.

Design model. The servo linearized at an operating point ``(x0, i0)`` (exact Jacobians,
:meth:`~workbench.plants.base.Plant.linearize`; states position, velocity, chamber pressures and
the spool states of a dynamic valve, Rydberg §4.1), scaled by the servo's ``state_scale`` and the
rated current and discretised with a zero-order hold at the sample time ``Ts``::

    x[k+1] = A·x[k] + B·u[k] + d        x = (state − x0)/state_scale,  u = (i − i0)/i_N

Offset-free tracking by disturbance estimation (Muske & Badgwell 2002, "Disturbance modeling for
offset-free linear model predictive control", J. Process Control 12; Pannocchia & Rawlings 2003,
AIChE J. 49): ``d`` is a constant state disturbance, one per state, which absorbs the load force
and the linearization error. The full state is measured (position, velocity, both chamber
pressures and, for a dynamic valve, the spool position, as on a valve with spool feedback), so
the augmented observer reduces to ``d ← d + L·(x[k] − A·x[k−1] − B·u[k−1] − d)`` with the gain
``L = disturbance_gain``. With as many disturbances as measurements the steady-state target::

    x_s = A·x_s + B·u_s + d,      position(x_s) = reference

gives zero steady-state position error whenever the loop settles with the constraints inactive.

Each sample solves, over the horizon ``N`` (Rawlings, Mayne & Diehl, *Model Predictive Control*,
2nd ed., 2017, §1.3, §2.2), with ``u[−1]`` the previously applied current::

    min  Σ_{k<N} [ w_p·(p[k] − p_s)² + w_i·(u[k] − u_s)² + w_r·(u[k] − u[k−1])² ] + V_f + ρ·Σ_j ε_j
    s.t. x[0] = measured,  x[k+1] = A·x[k] + B·u[k] + d,  u_min ≤ u[k] ≤ u_max          (hard)
         lo_j − ε_j ≤ x_j[k] ≤ hi_j + ε_j,  ε_j ≥ 0,  k = 1 … N,  j ∈ {pressures, position}

``V_f`` is the cost-to-go of the unconstrained LQR on the same weights (discrete Riccati equation
of the model augmented with the previous current, state ``ξ = (x − x_s, u[−1] − u_s)``), so with
no constraint active the MPC is that LQR (Scokaert & Rawlings 1998, "Constrained linear quadratic
regulation", IEEE TAC 43). The QP is condensed in the closed-loop paradigm (Rossiter, Kouvaritakis
& Rice 1998, "A numerically robust state-space approach to stable-predictive control strategies",
Automatica 34): ``u[k] − u_s = −K·ξ[k] + c[k]`` with the LQR gain ``K``, which turns the cost into
``Σ h·c[k]²`` (``h = R + BᵀPB`` of the augmented model) — a diagonal Hessian, well conditioned for
the ADMM of OSQP (Stellato et al. 2020, "OSQP: an operator splitting solver for quadratic
programs", Math. Prog. Comp. 12). The variables are the ``N`` perturbations ``c`` and the slacks;
the constraint rows are the predicted currents and states, affine in ``c``.

Soft state constraints. One slack per constrained state over the horizon with an L1 penalty: an
exact penalty, so the solution is the hard-constrained one whenever that exists and ``ρ`` exceeds
the sum of the constraint multipliers (Kerrigan & Maciejowski 2000, "Soft constraints and exact
penalty functions in model predictive control", UKACC Control); the current limits stay hard. A
step whose solution relaxes a state constraint names it in :attr:`MPCStep.softened`. With
``soft_constraints=False`` the slacks are fixed at zero and an infeasible problem raises
:class:`~workbench.errors.MPCSolveError`.

Constraint back-off. The pressure constraints act on the linear prediction, which misses the
√Δp flow law at large valve openings: on the Appendix-1 servo a 0.4 m step with the default
limits (0, ps) ends 0.1 MPa above ps in the nonlinear plant. Limits backed off by about 5 % of
ps, ``MPCLimits(pressure=(1e6, 20e6))`` there, keep the nonlinear pressures inside (0, ps).

The QP matrices are built once at construction; each sample only the bound vectors ``l, u``
(measured state, disturbance estimate, target, previous current) are updated and OSQP is
warm-started from the previous solution shifted by one sample. Requires osqp ≥ 1.0.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import control
import numpy as np
import osqp
import scipy.linalg
import scipy.sparse as sp

from workbench.controllers.state_feedback import LinearModel
from workbench.errors import MPCSolveError, ParameterError
from workbench.plants.base import OperatingPoint
from workbench.plants.servo import ValveControlledServo
from workbench.plants.validation import (
    require_current_input, require_in_range, require_non_negative, require_positive,
)

OWNER = "LinearMPC"

SLACK_TOLERANCE = 1e-2
"""A slack above this (scaled: 1 % of the supply pressure, of half the stroke) counts as softening.

Ten times the default ``eps_abs``, so solver round-off is not reported as a relaxed constraint.
"""


@dataclass(frozen=True)
class MPCWeights:
    """Cost weights on scaled quantities (Bryson's rule: a weight of 1 penalises a typical magnitude).

    Attributes
    ----------
    position : float
        On the squared position error over half the stroke, > 0.
    current : float
        On the squared deviation of the current from its steady-state target over the rated current, ≥ 0.
    current_rate : float
        On the squared change of current between samples over the rated current, ≥ 0.
        ``current + current_rate`` must be > 0.
    """

    position: float = 100.0
    current: float = 0.1
    current_rate: float = 1.0


@dataclass(frozen=True)
class MPCLimits:
    """Constraint limits in SI units; ``None`` takes the physical default.

    Attributes
    ----------
    current : (float, float), optional
        Valve current (hard), A; default ± the valve's saturation current.
    pressure : (float, float), optional
        Each chamber pressure (soft), Pa; default (0, supply pressure).
    position : (float, float), optional
        Actuator position (soft), m; default the stroke.
    """

    current: tuple[float, float] | None = None
    pressure: tuple[float, float] | None = None
    position: tuple[float, float] | None = None


@dataclass(frozen=True)
class OSQPSettings:
    """OSQP settings (osqp ≥ 1.0 names), tuned for speed at a tolerance ample for a servo current.

    Attributes
    ----------
    eps_abs, eps_rel : float
        Absolute and relative tolerances on the scaled QP (1e-3 of the rated current, of the supply
        pressure). On the Appendix-1 0.4 m step the first current is within 1.4e-4 of the rated
        current of an interior-point solution at the median sample, but up to 9e-2 at the few
        samples where a pressure constraint enters the plan (``polishing=True`` brings the median
        to 1e-10, not the worst case; tighter tolerances cost many ADMM iterations there).
    max_iter : int
        Iteration limit; reaching it raises :class:`~workbench.errors.MPCSolveError`.
    polishing : bool
        Refine the active set after ADMM (one extra factorisation per step).
    check_termination : int
        Check the termination criteria every this many iterations (1: stop as soon as converged,
        which a shifted warm start often is after one iteration).
    adaptive_rho_interval : int
        Iterations between step-size adaptations (deterministic; 0 would make it time based).
    """

    eps_abs: float = 1e-3
    eps_rel: float = 1e-3
    max_iter: int = 10000
    polishing: bool = False
    check_termination: int = 1
    adaptive_rho_interval: int = 25


@dataclass(frozen=True)
class MPCSettings:
    """Structure and tuning of a :class:`LinearMPC`.

    Attributes
    ----------
    sample_time : float
        Ts, s.
    horizon : int
        Prediction horizon N in samples, ≥ 1.
    weights : MPCWeights
    limits : MPCLimits
    soft_constraints : bool
        Soften the pressure and position constraints (L1 exact penalty); hard ones raise when infeasible.
    soft_penalty : float
        ρ, weight of the L1 penalty on each scaled slack, > 0. Exactness needs ρ above the sum over
        the horizon of a state constraint's multipliers, which grows with ``weights.position``
        (≤ 620 for the default weights in the 0.4 m step of the Appendix-1 servo).
    disturbance_gain : float
        L in (0, 1], the observer gain of the disturbance estimate (1: dead-beat).
    preview : bool
        Use the future reference over the horizon (``step(..., preview=...)``): the position cost of
        stage k is taken about ``r[k]`` instead of the present reference.
    solver : OSQPSettings
    """

    sample_time: float = 2e-3
    horizon: int = 20
    weights: MPCWeights = field(default_factory=MPCWeights)
    limits: MPCLimits = field(default_factory=MPCLimits)
    soft_constraints: bool = True
    soft_penalty: float = 1e3
    disturbance_gain: float = 0.5
    preview: bool = False
    solver: OSQPSettings = field(default_factory=OSQPSettings)


@dataclass(frozen=True)
class MPCStep:
    """The result of one MPC sample.

    Attributes
    ----------
    current : float
        Valve current to hold over the next sample, A.
    status : str
        OSQP's status (``"solved"``).
    iterations : int
        ADMM iterations.
    solve_time : float
        OSQP's solve time (vector update and Python overhead excluded), s.
    softened : tuple of str
        State constraints (``"pressure_a"``, ``"pressure_b"``, ``"position"``) the solution relaxes
        by more than :data:`SLACK_TOLERANCE`; empty when every constraint holds as a hard one.
    """

    current: float
    status: str
    iterations: int
    solve_time: float
    softened: tuple[str, ...]


@dataclass(frozen=True, eq=False)
class DiscreteModel:
    """The scaled zero-order-hold design model ``x[k+1] = A·x[k] + B·u[k]`` and the scales that undo it.

    Attributes
    ----------
    state_names : tuple of str
    state_matrix : ndarray, shape (n, n)
        A (dimensionless).
    input_matrix : ndarray, shape (n,)
        B, the column of the scaled current.
    operating_state : ndarray, shape (n,)
        x0, SI.
    operating_current : float
        i0, A.
    state_scale : ndarray, shape (n,)
        SI units per scaled unit.
    current_scale : float
        The rated current, A.
    sample_time : float
        s.
    """

    state_names: tuple[str, ...]
    state_matrix: np.ndarray
    input_matrix: np.ndarray
    operating_state: np.ndarray
    operating_current: float
    state_scale: np.ndarray
    current_scale: float
    sample_time: float

    @classmethod
    def of(cls, servo: ValveControlledServo, point: OperatingPoint, sample_time: float) -> "DiscreteModel":
        """The continuous :class:`~workbench.controllers.state_feedback.LinearModel` of ``servo`` at ``point``,
        scaled (rated current for the input) and discretised (exact matrix exponential)."""
        linear = LinearModel.of(servo, point)
        scale, current = linear.state_scale, linear.current_scale
        n = scale.size
        block = np.zeros((n + 1, n + 1))
        block[:n, :n] = linear.state_matrix * scale[None, :] / scale[:, None]
        block[:n, n] = linear.input_matrix * current / scale
        zoh = scipy.linalg.expm(block * sample_time)
        return cls(linear.state_names, zoh[:n, :n], zoh[:n, n], np.array(linear.operating_state),
                   linear.operating_current, scale, current, sample_time)

    @property
    def position_index(self) -> int:
        return self.state_names.index("position")

    def scaled(self, state) -> np.ndarray:
        """``(state − x0)/state_scale``."""
        return (np.asarray(state, dtype=float) - self.operating_state) / self.state_scale

    def augmented(self) -> tuple[np.ndarray, np.ndarray]:
        """``(Ã, B̃)`` of ``ξ = (x, u[k−1])``: the model with the previous current as a state."""
        n = len(self.state_names)
        a = np.zeros((n + 1, n + 1))
        a[:n, :n] = self.state_matrix
        return a, np.append(self.input_matrix, 1.0)[:, None]

    def lqr(self, weights: MPCWeights) -> tuple[np.ndarray, np.ndarray]:
        """Unconstrained LQR of the MPC stage cost on ``ξ`` (``control.dlqr`` with a cross term).

        Returns
        -------
        gain : ndarray, shape (1, n+1)
            ``u[k] = −K·ξ[k]`` (deviations from the target) minimises the stage cost summed to infinity.
        cost : ndarray, shape (n+1, n+1)
            ``P``, the cost-to-go ``ξᵀ·P·ξ``: the MPC terminal cost.
        """
        n = len(self.state_names)
        a, b = self.augmented()
        q = np.zeros((n + 1, n + 1))
        q[self.position_index, self.position_index] = weights.position
        q[n, n] = weights.current_rate
        cross = np.zeros((n + 1, 1))
        cross[n, 0] = -weights.current_rate
        gain, cost, _ = control.dlqr(a, b, q, weights.current + weights.current_rate, cross)
        return np.asarray(gain), np.asarray(cost)


def _checked_pair(owner: str, name: str, limits, default: tuple[float, float], unit: str) -> tuple[float, float]:
    """``limits`` (or ``default``) as (low, high) inside ``default``, low < high."""
    if limits is None:
        return default
    try:
        low, high = (float(v) for v in limits)
    except (TypeError, ValueError) as error:
        raise ParameterError(f"limits.{name}", limits, f"a pair (low, high) in {unit}", owner) from error
    for value in (low, high):
        require_in_range(owner, f"limits.{name}", value, *default, unit)
    if not low < high:
        raise ParameterError(f"limits.{name}", limits, f"a pair with low < high, {unit}", owner)
    return low, high


@dataclass(frozen=True)
class Constraints:
    """Resolved constraint limits of an MPC, SI.

    Attributes
    ----------
    current : (float, float)
        Valve current, A (hard).
    states : dict of str to (float, float)
        ``pressure_a``, ``pressure_b`` (Pa) and ``position`` (m).
    """

    current: tuple[float, float]
    states: dict[str, tuple[float, float]]

    @classmethod
    def of(cls, servo: ValveControlledServo, limits: MPCLimits, point: OperatingPoint, owner: str) -> "Constraints":
        """Defaults filled in, every limit checked, and ``point`` strictly inside them.

        Raises
        ------
        ParameterError
            A limit that is not a pair, low ≥ high, beyond the physical range (± saturation
            current, 0 … supply pressure, the stroke), or a design point outside the limits.
        """
        saturation = servo.valve.saturation_current
        current = _checked_pair(owner, "current", limits.current, (-saturation, saturation), "A")
        pressure = _checked_pair(owner, "pressure", limits.pressure, (0.0, servo.supply_pressure), "Pa")
        position = _checked_pair(owner, "position", limits.position, servo.actuator.position_range, "m")
        states = {name: pressure for name in servo.state_names if name.startswith("pressure_")}
        states["position"] = position
        for name, (low, high) in states.items():
            value = point.state[servo.state_names.index(name)]
            if not low < value < high:
                raise ParameterError("point", f"{name} = {value:g}", f"inside the {name} limits ({low:g}, {high:g})",
                                     owner)
        if not current[0] < point.input[0] < current[1]:
            raise ParameterError("point", f"current = {point.input[0]:g} A", f"inside the current limits {current} A",
                                 owner)
        return cls(current, states)


def check_weights(weights: MPCWeights, owner: str) -> None:
    """Raise :class:`ParameterError` unless ``weights`` define a strictly convex stage cost in the current."""
    require_positive(owner, "weights.position", weights.position, "(scaled)")
    require_non_negative(owner, "weights.current", weights.current, "(scaled)")
    require_non_negative(owner, "weights.current_rate", weights.current_rate, "(scaled)")
    if weights.current + weights.current_rate <= 0:
        raise ParameterError("weights.current + weights.current_rate", 0.0, "> 0 (a free current is not a QP)", owner)


def check_count(name: str, value, owner: str) -> None:
    """Raise :class:`ParameterError` unless ``value`` is an integer ≥ 1."""
    if not isinstance(value, int) or isinstance(value, bool) or value < 1:
        raise ParameterError(name, value, "an integer >= 1", owner)


def _check_settings(settings: MPCSettings) -> None:
    require_positive(OWNER, "sample_time", settings.sample_time, "s")
    check_count("horizon", settings.horizon, OWNER)
    check_weights(settings.weights, OWNER)
    require_positive(OWNER, "soft_penalty", settings.soft_penalty, "(scaled)")
    require_in_range(OWNER, "disturbance_gain", settings.disturbance_gain, 0.0, 1.0, "", open_low=True)


class LinearMPC:
    """Linear MPC of a valve-controlled servo with current, pressure and stroke constraints (OSQP).

    The controller keeps memory between samples (previous current, disturbance estimate, warm
    start): :meth:`reset` before reusing it for a new run. See the module docstring for the problem.

    Parameters
    ----------
    servo : ValveControlledServo
        Its first input must be the valve current (no ``amplifier_gain``).
    point : OperatingPoint
        Linearization point, e.g. ``servo.operating_point(position=0.5)``; it must satisfy the limits.
    settings : MPCSettings

    Attributes
    ----------
    model : DiscreteModel
    current_limits : (float, float)
        A.
    state_limits : dict of str to (float, float)
        Soft limits of ``pressure_a``, ``pressure_b`` (Pa) and ``position`` (m).

    Raises
    ------
    ParameterError
        Bad settings, contradictory limits (low ≥ high) or limits beyond the physical ranges, an
        operating point outside the limits, or a model with no steady state for a position step.

    Examples
    --------
    >>> from workbench.plants import FourWayValve, SymmetricCylinder, MassLoad, Fluid, ValveControlledServo
    >>> servo = ValveControlledServo(
    ...     valve=FourWayValve(rated_flow=0.0015, rated_current=0.05, centre_leakage=1.2e-11),
    ...     actuator=SymmetricCylinder(piston_area=0.002, stroke=1.0),
    ...     load=MassLoad(mass=900.0), fluid=Fluid(bulk_modulus=1e9), supply_pressure=21e6)
    >>> point = servo.operating_point(position=0.5)
    >>> mpc = LinearMPC(servo, point)
    >>> step = mpc.step(point.state, reference=0.6)
    >>> step.status, abs(step.current) <= 0.05, step.softened
    ('solved', True, ())
    """

    def __init__(self, servo: ValveControlledServo, point: OperatingPoint, settings: MPCSettings = MPCSettings()):
        require_current_input(servo, OWNER, "MPC")
        _check_settings(settings)
        self.settings = settings
        self.model = DiscreteModel.of(servo, point, settings.sample_time)
        constraints = Constraints.of(servo, settings.limits, point, OWNER)
        self.current_limits, self.state_limits = constraints.current, constraints.states
        self._target_map = self._target_inverse()
        self._build()
        self.reset()

    @property
    def sample_time(self) -> float:
        """Ts, s."""
        return self.settings.sample_time

    def _target_inverse(self) -> np.ndarray:
        """Inverse of ``[[A − I, B], [e_pᵀ, 0]]``: maps ``(−d, position offset)`` to the target ``(x_s, u_s)``."""
        model = self.model
        n = len(model.state_names)
        matrix = np.zeros((n + 1, n + 1))
        matrix[:n, :n] = model.state_matrix - np.eye(n)
        matrix[:n, n] = model.input_matrix
        matrix[n, model.position_index] = 1.0
        if np.linalg.cond(matrix) > 1e12:
            raise ParameterError("point", "the linearized servo", "a model whose position the current can hold "
                                 "at any set-point (a steady-state target exists)", OWNER)
        return np.linalg.inv(matrix)

    def _build(self) -> None:
        """Assemble the condensed QP once and set up OSQP; :meth:`step` only updates ``l`` and ``u``."""
        model, settings, horizon = self.model, self.settings, self.settings.horizon
        n = len(model.state_names)
        soft = np.array([model.state_names.index(name) for name in self.state_limits])
        gain, cost = model.lqr(settings.weights)
        a, b = model.augmented()
        closed = a - b @ gain
        # ξ[k] = Φᵏ·ξ[0] + Σ_{j<k} Φ^(k−1−j)·B̃·c[j]: free response and the lower block-Toeplitz response to c
        powers = [np.eye(n + 1)]
        for _ in range(horizon):
            powers.append(closed @ powers[-1])
        response = np.zeros((horizon + 1, n + 1, horizon))
        for k in range(1, horizon + 1):
            for j in range(k):
                response[k, :, j] = powers[k - 1 - j] @ b[:, 0]
        # predicted current u[k] − u_s = −K·ξ[k] + c[k]; predicted soft states x_j[k], k = 1 … N
        current_rows = -np.einsum("i,kij->kj", gain[0], response[:horizon]) + np.eye(horizon)
        state_rows = response[1:, soft, :].reshape(-1, horizon)
        self._current_free = -np.einsum("i,kij->kj", gain[0], np.array(powers[:horizon]))
        self._state_free = np.array(powers[1:])[:, soft, :].reshape(-1, n + 1)
        self._tail_free, self._tail_response, self._gain = powers[horizon], response[horizon], gain[0]
        # preview: the stage costs k = 1 … N−1 about r[k] add −2·w_p·Δr[k]·∂p[k]/∂c, and the cost-to-go about
        # the target of r[N] adds −2·δ[N]ᵀ·P·∂ξ[N]/∂c (δ[N]: that target's shift in ξ, linear in Δr[N])
        self._position_response = response[1:horizon, model.position_index, :]
        shift = self._target_map[:, -1]  # (x_s, u_s) per unit scaled position offset
        self._terminal_preview = -2.0 * shift @ cost @ response[horizon]
        self._state_target = np.kron(np.ones((horizon, 1)), np.eye(n)[soft])  # x_s of the soft states, per stage
        self._deviation = np.zeros(n + 1)  # ξ[0], reused
        count = soft.size
        spread = np.kron(np.ones((horizon, 1)), np.eye(count))
        matrix = np.block([[current_rows, np.zeros((horizon, count))],
                           [state_rows, spread], [state_rows, -spread],
                           [np.zeros((count, horizon)), np.eye(count)]])
        matrix[np.abs(matrix) < 1e-12 * np.abs(matrix).max()] = 0.0  # round-off of Φᵏ, not structure
        curvature = settings.weights.current + settings.weights.current_rate + float(b[:, 0] @ cost @ b[:, 0])
        hessian = sp.diags(np.r_[np.full(horizon, 2.0 * curvature), np.zeros(count)], format="csc")
        linear = np.r_[np.zeros(horizon), np.full(count, settings.soft_penalty)]
        self._linear = linear

        scale, origin = model.state_scale[soft], model.operating_state[soft]
        limits = np.array([self.state_limits[name] for name in self.state_limits])
        self._state_low = np.tile((limits[:, 0] - origin) / scale, horizon)
        self._state_high = np.tile((limits[:, 1] - origin) / scale, horizon)
        self._current_bounds = (np.asarray(self.current_limits) - model.operating_current) / model.current_scale
        rows = horizon * count
        self._lower = np.r_[np.zeros(horizon + rows), np.full(rows, -np.inf), np.zeros(count)]
        self._upper = np.r_[np.zeros(horizon), np.full(rows, np.inf), np.zeros(rows),
                            np.full(count, np.inf if settings.soft_constraints else 0.0)]
        self._soft, self._sizes = soft, (n, horizon, count)
        solver = settings.solver
        self._solver = osqp.OSQP()
        self._solver.setup(hessian, linear, sp.csc_matrix(matrix), self._lower, self._upper, verbose=False,
                           warm_starting=True, polishing=solver.polishing, eps_abs=solver.eps_abs,
                           eps_rel=solver.eps_rel, max_iter=solver.max_iter,
                           check_termination=solver.check_termination,
                           adaptive_rho_interval=solver.adaptive_rho_interval)

    def reset(self) -> None:
        """Forget the previous run: previous current = the operating current, disturbance estimate zero, cold start."""
        n, horizon, count = self._sizes
        self._previous_state: np.ndarray | None = None
        self._previous_current = 0.0
        self._disturbance = np.zeros(n)
        # the dual of ε ≥ 0 is −ρ while no state constraint is active (OSQP: y < 0 on an active lower
        # bound); starting ADMM there instead of at 0 saves it the thousand iterations of building up ρ
        dual = np.zeros(self._lower.size)
        dual[-count:] = -self.settings.soft_penalty
        self._solver.warm_start(x=np.zeros(horizon + count), y=dual)

    @property
    def disturbance(self) -> np.ndarray:
        """Present estimate of the state disturbance ``d`` (scaled states per sample; a copy)."""
        return self._disturbance.copy()

    def target(self, reference: float) -> tuple[np.ndarray, float]:
        """Steady-state target ``(state, current)`` (SI, A) for ``reference`` (m) under the present disturbance estimate."""
        state, current = self._scaled_target(reference)
        model = self.model
        return model.operating_state + model.state_scale * state, model.operating_current + model.current_scale * current

    def _scaled_target(self, reference: float) -> tuple[np.ndarray, float]:
        model = self.model
        position = model.position_index
        offset = (reference - model.operating_state[position]) / model.state_scale[position]
        solution = self._target_map[:, :-1] @ -self._disturbance + self._target_map[:, -1] * offset
        return solution[:-1], float(solution[-1])

    def step(self, state, reference: float, preview=None) -> MPCStep:
        """One sample: update the disturbance estimate, solve the QP, return the first current.

        Parameters
        ----------
        state : array_like, shape (n,)
            Measured servo state, SI, ordered as the servo's ``state_names``.
        reference : float
            Position set-point, m, inside the position limits.
        preview : array_like, shape (horizon,), optional
            The reference at the next ``horizon`` samples, m (``settings.preview``): the stage costs
            ``w_p·(p[k] − r[k])²`` and the terminal cost about the target of ``r[N]`` differ from those
            about ``reference`` by terms linear in the predictions, so only the QP's linear term
            changes (the Hessian stays the LQR's).

        Returns
        -------
        MPCStep

        Raises
        ------
        ParameterError
            A state of the wrong shape or not finite, a reference outside the position limits.
        MPCSolveError
            A measured state outside hard state limits (``soft_constraints=False``), or any OSQP
            status other than solved (primal infeasible with hard limits, iteration limit).
        """
        model = self.model
        n, horizon, count = self._sizes
        measured = np.asarray(state, dtype=float).ravel()
        # one sum catches any NaN or infinity at a fraction of the cost of np.isfinite(...).all()
        if measured.shape != (n,) or not math.isfinite(measured.sum()):
            raise ParameterError("state", state, f"{n} finite values ordered as {model.state_names}", OWNER)
        require_in_range(OWNER, "reference", reference, *self.state_limits["position"], "m (the position limits)")
        if not self.settings.soft_constraints:
            self._require_inside(measured)
        x = model.scaled(measured)
        if self._previous_state is not None:
            predicted = model.state_matrix @ self._previous_state + model.input_matrix * self._previous_current
            self._disturbance += self.settings.disturbance_gain * (x - predicted - self._disturbance)
        target_state, target_current = self._scaled_target(reference)
        deviation = self._deviation
        deviation[:n] = x - target_state
        deviation[n] = self._previous_current - target_current
        current_free = self._current_free @ deviation + target_current
        state_free = self._state_free @ deviation + self._state_target @ target_state
        rows = horizon * count
        low, high = self._current_bounds
        np.subtract(low, current_free, out=self._lower[:horizon])
        np.subtract(high, current_free, out=self._upper[:horizon])
        np.subtract(self._state_low, state_free, out=self._lower[horizon:horizon + rows])
        np.subtract(self._state_high, state_free, out=self._upper[horizon + rows:horizon + 2 * rows])
        if self.settings.preview:
            # without a preview the reference is taken as constant over the horizon: no linear term
            shift = np.zeros(horizon) if preview is None else (
                np.asarray(preview, dtype=float).ravel() - reference) / model.state_scale[model.position_index]
            if shift.shape != (horizon,) or not math.isfinite(shift.sum()):
                raise ParameterError("preview", preview, f"{horizon} finite positions (m), one per stage", OWNER)
            self._linear[:horizon] = (-2.0 * self.settings.weights.position * (shift[:-1] @ self._position_response)
                                      + shift[-1] * self._terminal_preview)
            self._solver.update(q=self._linear, l=self._lower, u=self._upper)
        else:
            self._solver.update(l=self._lower, u=self._upper)
        result = self._solver.solve(raise_error=False)
        info = result.info
        if info.status_val != osqp.SolverStatus.OSQP_SOLVED:
            reason = ("the hard state constraints cannot be met" if info.status_val in (
                osqp.SolverStatus.OSQP_PRIMAL_INFEASIBLE, osqp.SolverStatus.OSQP_PRIMAL_INFEASIBLE_INACCURATE)
                else "raise solver.max_iter or loosen its tolerances")
            raise MPCSolveError(f"{OWNER}: OSQP returned '{info.status}' after {info.iter} iterations at state "
                                f"{measured.tolist()} and reference {reference:g} m ({reason}); no current is returned")
        # ADMM meets the bounds to eps_abs only: clip to the hard current limits
        current = min(max(float(current_free[0] + result.x[0]), low), high)
        self._shift_warm_start(result.x, result.y)
        self._previous_state, self._previous_current = x, current
        softened = tuple(model.state_names[j] for j, slack in zip(self._soft, result.x[horizon:])
                         if slack > SLACK_TOLERANCE)
        return MPCStep(current=model.operating_current + model.current_scale * current, status=info.status,
                       iterations=info.iter, solve_time=info.solve_time, softened=softened)

    def _shift_warm_start(self, primal: np.ndarray, dual: np.ndarray) -> None:
        """Start the next solve from this solution advanced one sample, the last stage repeated.

        Repeating (rather than zeroing) the last perturbation and multipliers makes the warm
        start exact for a plan that stays on a constraint, such as a move at saturated current.
        """
        _, horizon, count = self._sizes
        rows = horizon * count
        primal, dual = primal.copy(), dual.copy()
        tail = self._tail_free @ self._deviation + self._tail_response @ primal[:horizon]  # predicted ξ[N]
        primal[:horizon - 1] = primal[1:horizon]
        # c[N] for u[N] = u[N−1]: c = u[N−1] − u_s + K·ξ[N], u[N−1] − u_s being the last entry of ξ[N]
        primal[horizon - 1] = tail[-1] + self._gain @ tail
        dual[:horizon - 1] = dual[1:horizon]
        for start in (horizon, horizon + rows):  # the two blocks of soft-state rows, stage-major
            dual[start:start + rows - count] = dual[start + count:start + rows]
        self._solver.warm_start(x=primal, y=dual)

    def _require_inside(self, state: np.ndarray) -> None:
        """Raise :class:`~workbench.errors.MPCSolveError` for a measured state outside a hard state limit."""
        for name, (low, high) in self.state_limits.items():
            value = state[self.model.state_names.index(name)]
            if not low <= value <= high:
                raise MPCSolveError(f"{OWNER}: measured {name} = {value:g} is outside its hard limits "
                                    f"[{low:g}, {high:g}] (soft_constraints=False); no current is returned")


__all__ = ["Constraints", "DiscreteModel", "LinearMPC", "MPCLimits", "MPCSettings", "MPCStep", "MPCWeights",
           "OSQPSettings"]
