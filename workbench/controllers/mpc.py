"""Linear model predictive control of a valve-controlled servo, solved exactly by a dual active-set method.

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
``Σ h·c[k]²`` (``h = R + BᵀPB`` of the augmented model): a Hessian that is a multiple of the
identity. The variables are the ``N`` perturbations ``c`` and the slacks; the constraint rows are
the predicted currents and states, affine in ``c``.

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

Solver. The slacks carry the same curvature as ``c`` (a term ``h·ε_j²`` beside ``ρ·ε_j``; it has
no slope at ε = 0, so the penalty stays exact), which makes the scaled QP a least-distance problem
``min ½‖y‖²  s.t.  N·y ≥ w`` with the rows ``N`` fixed and ``w`` an affine function of the sample's
data (measured state, previous current, disturbance estimate, set-point, preview): built once, one
matrix-vector product per sample. :class:`ActiveSetQP` solves it exactly by the dual active-set
method of Goldfarb & Idnani (1983, "A numerically stable dual method for solving strictly convex
quadratic programs", Math. Prog. 27) on the Gram matrix of the unit rows, started from the previous
sample's active set shifted by one stage (the warm start of DAQP: Arnström, Bemporad & Axehill
2022, "A dual active-set solver for embedded quadratic programming using recursive LDLᵀ updates",
IEEE TAC 67). It ends in finitely many active-set changes with the constraints met to
``solver.tolerance``, and it proves a hard problem infeasible rather than running out of
iterations. OSQP (ADMM) on the same condensed QP, which this module used before, stalled at the
first sample of the 0.4 m step for N = 40, 55, 60, 85, 95 and 100 (10⁴ iterations, and 10⁶ at
N = 60) and needed 500–700 iterations (p99) at N = 20 where a pressure constraint enters the plan.
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass, field
from typing import NamedTuple

import control
import numpy as np
import scipy.linalg
import scipy.linalg.lapack

from workbench.controllers.state_feedback import LinearModel
from workbench.errors import MPCSolveError, ParameterError
from workbench.plants.base import OperatingPoint
from workbench.plants.servo import ValveControlledServo
from workbench.plants.validation import (
    require_current_input,
    require_in_range,
    require_non_negative,
    require_positive,
)

OWNER = "LinearMPC"

SLACK_TOLERANCE = 1e-2
"""A slack above this (scaled: 1 % of the supply pressure, of half the stroke) counts as softening."""

DEPENDENCE = 1e-9
"""A unit row whose squared distance from the span of the active rows is below this counts as dependent.

The active set then stays linearly independent with its Gram matrix's inverse below 1e9 in norm
(condition numbers up to 2e6 occur on pressure-constrained arcs of the 0.4 m step).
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
class QPSettings:
    """Settings of the dual active-set QP solver (:class:`ActiveSetQP`).

    Attributes
    ----------
    max_iter : int
        Limit on the active-set changes of one solve, ≥ 1; reaching it raises
        :class:`~workbench.errors.MPCSolveError`. A cold start adds about one constraint per active
        one (45 changes at the first sample of the 0.4 m step with N = 20, 180 with N = 100); a warm
        start changes a few (median 0, p99 25 at N = 20).
    tolerance : float
        Largest constraint violation accepted, on the unit-normalized rows of the scaled QP, > 0:
        1e-7 of the rated current or of the supply pressure, far below what matters for a servo
        current and ten times the round-off the most ill-conditioned active sets leave.
    """

    max_iter: int = 1000
    tolerance: float = 1e-7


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
    solver : QPSettings
    """

    sample_time: float = 2e-3
    horizon: int = 20
    weights: MPCWeights = field(default_factory=MPCWeights)
    limits: MPCLimits = field(default_factory=MPCLimits)
    soft_constraints: bool = True
    soft_penalty: float = 1e3
    disturbance_gain: float = 0.5
    preview: bool = False
    solver: QPSettings = field(default_factory=QPSettings)


@dataclass(frozen=True)
class MPCStep:
    """The result of one MPC sample.

    Attributes
    ----------
    current : float
        Valve current to hold over the next sample, A.
    status : str
        The QP's status (``"solved"``).
    iterations : int
        Active-set changes of the QP solve (0 when the shifted active set of the previous sample is optimal).
    solve_time : float
        Wall time of the QP solve (warm start included, the evaluation of its data excluded), s.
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
    def of(cls, servo: ValveControlledServo, point: OperatingPoint, sample_time: float) -> DiscreteModel:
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
    def of(cls, servo: ValveControlledServo, limits: MPCLimits, point: OperatingPoint, owner: str) -> Constraints:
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
    check_count("solver.max_iter", settings.solver.max_iter, OWNER)
    require_positive(OWNER, "solver.tolerance", settings.solver.tolerance, "(scaled)")
    check_weights(settings.weights, OWNER)
    require_positive(OWNER, "soft_penalty", settings.soft_penalty, "(scaled)")
    require_in_range(OWNER, "disturbance_gain", settings.disturbance_gain, 0.0, 1.0, "", open_low=True)


class QPSolution(NamedTuple):
    """The result of :meth:`ActiveSetQP.solve`.

    Attributes
    ----------
    status : str
        ``"solved"``, ``"primal infeasible"`` (no ``y`` meets every row) or ``"maximum iterations reached"``.
    iterations : int
        Active-set changes: rows added, dropped, and restarts from a refactorized active set.
    active : ndarray of int
        The rows held as equalities, linearly independent; the warm start of a following solve.
    primal : ndarray
        ``y``.
    """

    status: str
    iterations: int
    active: np.ndarray
    primal: np.ndarray


class ActiveSetQP:
    """The least-distance QP ``min ½‖y‖²  s.t.  rows·y ≥ w`` by the dual active-set method of Goldfarb & Idnani.

    Any strictly convex QP ``min ½zᵀHz + gᵀz  s.t.  M·z ≥ b`` takes this form with ``H = LLᵀ``,
    ``z = z₀ + L⁻ᵀy``, ``z₀ = −H⁻¹g``, ``rows = M·L⁻ᵀ`` and ``w = b − M·z₀``. The rows are scaled to
    unit length and their Gram matrix ``Q`` formed once (or its rows as a solve needs them, for rows used
    once); a solve works on ``Q`` only. It starts from
    a dual-feasible active set — the given one with the most negative multiplier dropped until
    none is — then adds the most violated row, stepping the primal and the multipliers together
    and dropping a row whose multiplier reaches zero first (Goldfarb & Idnani 1983, §3), until no
    row is violated by more than ``tolerance``. The inverse of the active Gram block is updated
    by bordering on an addition and by a rank-one downdate on a drop; at the end the multipliers
    are recomputed from it and the solution checked again, restarting from a fresh factorization
    if round-off has moved it.

    Parameters
    ----------
    rows : array_like, shape (m, n)
        No zero row.
    max_iter : int
        Active-set changes allowed per solve.
    tolerance : float
        Accepted violation of a unit row.
    gram : bool
        Form ``Q`` at construction (rows solved for many times), else only the rows of ``Q`` a solve uses.

    Attributes
    ----------
    norms : ndarray, shape (m,)
        The lengths of ``rows``: row ``i`` of the unit rows is ``rows[i]/norms[i]``, its right-hand side
        ``w[i]/norms[i]``.

    Examples
    --------
    The point of the half-plane ``y₀ + y₁ ≥ 2`` closest to the origin:

    >>> qp = ActiveSetQP([[1.0, 1.0]])
    >>> solution = qp.solve([2.0])
    >>> solution.status, solution.primal.round(12).tolist(), solution.active.tolist()
    ('solved', [1.0, 1.0], [0])
    """

    def __init__(self, rows, max_iter: int = 1000, tolerance: float = 1e-7, gram: bool = True):
        rows = np.asarray(rows, dtype=float)
        self.norms = np.linalg.norm(rows, axis=-1)
        if rows.ndim != 2 or not np.all(self.norms > 0):
            raise ValueError(f"ActiveSetQP needs a matrix of non-zero rows, not one of shape {rows.shape}")
        self.rows = rows / self.norms[:, None]
        self._transposed = np.ascontiguousarray(self.rows.T)
        self.gram = self.rows @ self._transposed if gram else None
        self.max_iter, self.tolerance = max_iter, tolerance
        self._unit = bool(np.all(np.abs(self.norms - 1.0) < 1e-15))  # rows given unit: w needs no scaling
        count, size = rows.shape
        # the active set (at most n independent rows), its multipliers, its Gram rows and the inverse of its
        # Gram block, zero outside the active block
        self._active, self._multipliers = np.zeros(size, dtype=int), np.zeros(size)
        self._block, self._inverse = np.zeros((size, count)), np.zeros((size, size))
        self._identity, self._border, self._gap = np.eye(size), np.zeros(size), np.empty(count)
        self._factored: np.ndarray | None = None  # the active set the buffers hold a fresh factorization of

    def solve(self, w, start=()) -> QPSolution:
        """Solve for the right-hand side ``w`` (shape (m,)), warm-started from the rows ``start``."""
        w = np.asarray(w, dtype=float) if self._unit else np.asarray(w, dtype=float) / self.norms
        active, lam, block, inverse, gap = self._active, self._multipliers, self._block, self._inverse, self._gap
        border, tolerance, iterations = self._border, self.tolerance, 0
        size = self._start(w, np.asarray(start, dtype=int))
        while True:
            np.subtract(w, lam[:size] @ block[:size], out=gap)
            gap[active[:size]] = -math.inf
            p = int(gap.argmax())
            violation = float(gap[p])
            if violation <= tolerance:
                if iterations == 0:  # the start's multipliers come straight from the factorization
                    break
                lam[:size] = inverse[:size, :size] @ w[active[:size]]
                if lam[:size].min() >= 0.0 and (w - lam[:size] @ block[:size]).max() <= tolerance:
                    break
                iterations += 1  # round-off moved the solution: refactorize and go on from there
                if iterations > self.max_iter:
                    return self._result("maximum iterations reached", iterations, size)
                size = self._start(w, active[:size].copy())
                continue
            added = 0.0
            while True:
                iterations += 1
                if iterations > self.max_iter:
                    return self._result("maximum iterations reached", iterations, size)
                if size:
                    g = block[:size, p]
                    r = inverse[:size, :size] @ g  # row p in the basis of the active rows
                    delta = 1.0 - float(g @ r)     # its squared distance from their span
                    ratios = np.divide(lam[:size], r, out=np.full(size, math.inf), where=r > 1e-12)
                    k = int(ratios.argmin())
                    dual = float(ratios[k])
                else:
                    delta, dual = 1.0, math.inf
                full = violation / delta if delta > DEPENDENCE else math.inf
                if full <= dual:  # row p becomes active
                    if full == math.inf:  # dependent on rows whose multipliers only grow: no y meets them all
                        return self._result("primal infeasible", iterations, size)
                    # bordered inverse: [[Q⁻¹, 0], [0, 0]] + (−r, 1)(−r, 1)ᵀ/δ
                    border[size] = 1.0
                    if size:
                        lam[:size] -= full * r
                        np.negative(r, out=border[:size])
                    grown = size + 1
                    inverse[:grown, :grown] += np.multiply.outer(border[:grown], border[:grown] / delta)
                    self._factored = None
                    active[size], lam[size] = p, added + full
                    block[size] = self.gram[p] if self.gram is not None else self.rows[p] @ self._transposed
                    size = grown
                    break
                # a multiplier reaches zero first: drop its row and take the rest of the step
                lam[:size] -= dual * r
                added += dual
                if delta > DEPENDENCE:
                    violation -= dual * delta
                size = self._drop(k, size)
        return self._result("solved", iterations, size)

    def _start(self, w: np.ndarray, start: np.ndarray) -> int:
        """Load ``start`` as the active set and drop the most negative multiplier until none is; an empty set
        if ``start`` is (nearly) dependent. Returns the size."""
        size = start.size
        factored = self._factored
        # a warm start that moves a saturated plan, or a plan with no state constraint active, by one stage
        # gives the rows of the last start again: the buffers still hold their factorization
        if factored is None or factored.size != size or not (factored == start).all():
            self._inverse[:] = 0.0
            self._factored = None
            if not size:
                return 0
            block = self.gram[start] if self.gram is not None else self.rows[start] @ self._transposed
            # one LAPACK call: the Cholesky factor of the Gram block (its pivots are the squared distances of
            # each row from the span of those before it) and the inverse
            factor, inverse, info = scipy.linalg.lapack.dposv(block[:, start], self._identity[:size, :size],
                                                              lower=1)
            if info != 0 or factor.diagonal().min() ** 2 <= DEPENDENCE:
                return 0
            self._active[:size], self._block[:size], self._inverse[:size, :size] = start, block, inverse
            self._factored = start
        lam = self._multipliers
        lam[:size] = self._inverse[:size, :size] @ w[start]
        while size:
            k = int(lam[:size].argmin())
            if lam[k] >= 0.0:
                break
            size = self._drop(k, size)
            lam[:size] = self._inverse[:size, :size] @ w[self._active[:size]]
        return size

    def _drop(self, k: int, size: int) -> int:
        """Remove active row ``k`` (inverse downdated, the last row moved into its place); returns the new size."""
        inverse, active, lam, block = self._inverse, self._active, self._multipliers, self._block
        self._factored = None
        column = inverse[:size, k].copy()
        inverse[:size, :size] -= np.multiply.outer(column, column / column[k])
        last = size - 1
        if k != last:
            inverse[k, :last] = inverse[last, :last]
            inverse[:last, k] = inverse[:last, last]
            inverse[k, k] = inverse[last, last]
            active[k], lam[k], block[k] = active[last], lam[last], block[last]
        inverse[last, :size] = 0.0
        inverse[:size, last] = 0.0
        return last

    def _result(self, status: str, iterations: int, size: int) -> QPSolution:
        active = self._active[:size].copy()
        return QPSolution(status, iterations, active, self._multipliers[:size] @ self.rows[active])


class LinearMPC:
    """Linear MPC of a valve-controlled servo with current, pressure and stroke constraints (exact dual active set).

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
        """Assemble the condensed QP once in least-distance form; :meth:`step` only evaluates its ``w``."""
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
        # predicted current u[k] − u_s = −K·ξ[k] + c[k]; predicted soft states x_j[k], k = 1 … N (stage-major)
        current_rows = -np.einsum("i,kij->kj", gain[0], response[:horizon]) + np.eye(horizon)
        state_rows = response[1:, soft, :].reshape(-1, horizon)
        current_free = -np.einsum("i,kij->kj", gain[0], np.array(powers[:horizon]))
        state_free = np.array(powers[1:])[:, soft, :].reshape(-1, n + 1)

        # the sample's data v = (x, u[−1], d, scaled position offset of the reference, 1); the target
        # (x_s, u_s) = T·(−d, offset) and ξ[0] = (x, u[−1]) − (x_s, u_s) are linear in v, and so are the
        # free (c = 0) predictions of the currents and the soft states
        target = np.zeros((n + 1, 2 * n + 3))
        target[:, n + 1:2 * n + 1] = -self._target_map[:, :-1]
        target[:, -2] = self._target_map[:, -1]
        deviation = np.eye(n + 1, 2 * n + 3) - target
        free_current = current_free @ deviation + target[n]
        free_state = state_free @ deviation + np.tile(target[soft], (horizon, 1))

        count = soft.size if settings.soft_constraints else 0  # slacks
        spread = np.kron(np.ones((horizon, 1)), np.eye(soft.size))[:, :count]
        zeros = np.zeros((horizon, count))
        # one-sided rows M·z ≥ b over z = (c, ε): current above its low and below its high limit, each soft
        # state likewise (relaxed by its slack), the slacks ≥ 0
        matrix = np.block([[current_rows, zeros], [-current_rows, zeros], [state_rows, spread],
                           [-state_rows, spread], [np.zeros((count, horizon)), np.eye(count)]])
        scale, origin = model.state_scale[soft], model.operating_state[soft]
        limits = np.array([self.state_limits[name] for name in self.state_limits])
        low, high = (np.asarray(self.current_limits) - model.operating_current) / model.current_scale
        self._current_bounds = (float(low), float(high))
        bounds = np.r_[np.full(horizon, low), np.full(horizon, -high), np.tile((limits[:, 0] - origin) / scale, horizon),
                       np.tile((origin - limits[:, 1]) / scale, horizon), np.zeros(count)]
        data = np.vstack([-free_current, free_current, -free_state, free_state, np.zeros((count, 2 * n + 3))])

        # cost h·Σc² + ρ·Σε + h·Σε² = ½zᵀ(2h·I)z + gᵀz: y = √(2h)·(z − z₀) with z₀ = −g/(2h) gives the
        # least-distance form, rows M/√(2h) and w = b − M·z₀
        curvature = 2.0 * (settings.weights.current + settings.weights.current_rate + float(b[:, 0] @ cost @ b[:, 0]))
        self._root = math.sqrt(curvature)
        slack_origin = -settings.soft_penalty / curvature
        # y > this on a slack: softened by more than SLACK_TOLERANCE
        self._slack_threshold = (SLACK_TOLERANCE - slack_origin) * self._root
        data[:, -1] += bounds - matrix[:, horizon:] @ np.full(count, slack_origin)
        norms = np.linalg.norm(matrix, axis=1)  # unit rows, so the solver takes w as it comes
        self._qp = ActiveSetQP(matrix / norms[:, None], settings.solver.max_iter, settings.solver.tolerance)
        # one product gives w and, in its last entry, the free first current
        self._data_map = np.vstack([data * (self._root / norms)[:, None], free_current[0]])
        # preview: the stage costs k = 1 … N−1 about r[k] add −2·w_p·Δr[k]·∂p[k]/∂c and the cost-to-go about
        # the target of r[N] adds −2·δ[N]ᵀ·P·∂ξ[N]/∂c (δ[N]: that target's shift in ξ, linear in Δr[N]); the
        # linear term g_c = G·Δr moves z₀ by −G·Δr/(2h)
        shift = self._target_map[:, -1]  # (x_s, u_s) per unit scaled position offset
        preview = np.column_stack([-2.0 * settings.weights.position * response[1:horizon, model.position_index].T,
                                   -2.0 * shift @ cost @ response[horizon]])
        self._preview_map = np.vstack([matrix[:, :horizon] @ preview * (self._root / curvature / norms)[:, None],
                                       -preview[0] / curvature])

        # warm start: an active row of stage k ≥ 1 is the same row of stage k − 1 one sample later, and an
        # active row of the last stage stays (the plan's end repeated, as for a move at saturated current)
        stride = np.r_[np.ones(2 * horizon, dtype=int), np.full(2 * horizon * soft.size, soft.size)]
        stage = np.r_[np.tile(np.arange(horizon), 2), np.tile(np.repeat(np.arange(horizon), soft.size), 2)]
        index = np.arange(stride.size)
        self._slack_rows = np.arange(stride.size, stride.size + count)
        self._successors = np.column_stack([np.r_[np.where(stage > 0, index - stride, -1), self._slack_rows],
                                            np.r_[np.where(stage == horizon - 1, index, -1), np.full(count, -1)]])
        self._soft, self._sizes = soft, (n, horizon, count)
        # the observer d ← d + L·(x − A·x[−1] − B·u[−1] − d) as L·x + this·(x[−1], u[−1], d)
        gain = settings.disturbance_gain
        self._observer = np.column_stack([-gain * model.state_matrix, -gain * model.input_matrix,
                                          (1.0 - gain) * np.eye(n)])

    def reset(self) -> None:
        """Forget the previous run: previous current = the operating current, disturbance estimate zero, and a
        start from the slack bounds as the active set (no state constraint relaxed)."""
        n = self._sizes[0]
        self._data = np.zeros(2 * n + 3)  # holds the last state and applied current between samples
        self._data[-1] = 1.0
        self._started = False
        self._disturbance = self._data[n + 1:2 * n + 1]
        self._active = self._slack_rows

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
            A measured state outside hard state limits, or hard state limits no current can meet
            (``soft_constraints=False``), or the QP's iteration limit reached.
        """
        model = self.model
        n, horizon, count = self._sizes
        measured = np.asarray(state, dtype=float).ravel()
        # one sum catches any NaN or infinity at a fraction of the cost of np.isfinite(...).all()
        if measured.shape != (n,) or not math.isfinite(measured.sum()):
            raise ParameterError("state", state, f"{n} finite values ordered as {model.state_names}", OWNER)
        low, high = self.state_limits["position"]
        if not low <= reference <= high:
            require_in_range(OWNER, "reference", reference, low, high, "m (the position limits)")
        if not self.settings.soft_constraints:
            self._require_inside(measured)
        x = model.scaled(measured)
        data = self._data  # (last x, last applied current, d, ...) until overwritten here
        if self._started:
            self._disturbance[:] = self.settings.disturbance_gain * x + self._observer @ data[:2 * n + 1]
        position = model.position_index
        data[:n], data[-2] = x, (reference - model.operating_state[position]) / model.state_scale[position]
        w = self._data_map @ data
        if self.settings.preview and preview is not None:
            # without a preview the reference is taken as constant over the horizon: no linear term
            shift = (np.asarray(preview, dtype=float).ravel() - reference) / model.state_scale[position]
            if shift.shape != (horizon,) or not math.isfinite(shift.sum()):
                raise ParameterError("preview", preview, f"{horizon} finite positions (m), one per stage", OWNER)
            w += self._preview_map @ shift
        start = self._successors[self._active].ravel()
        clock = time.perf_counter()
        solution = self._qp.solve(w[:-1], start[start >= 0])
        if solution.status != "solved":  # the shifted active set misled it: from scratch
            solution = self._qp.solve(w[:-1], self._slack_rows)
        elapsed = time.perf_counter() - clock
        if solution.status != "solved":
            reason = ("the hard state constraints cannot be met" if solution.status == "primal infeasible"
                      else "raise solver.max_iter")
            raise MPCSolveError(f"{OWNER}: the QP returned '{solution.status}' after {solution.iterations} "
                                f"active-set changes at state {measured.tolist()} and reference {reference:g} m "
                                f"({reason}); no current is returned")
        self._active = solution.active
        # the active set meets the hard current limits to the QP's tolerance: clip the round-off
        low, high = self._current_bounds
        current = min(max(float(w[-1]) + float(solution.primal[0]) / self._root, low), high)
        data[n], self._started = current, True
        softened = ()
        if count and solution.primal[horizon:].max() > self._slack_threshold:
            softened = tuple(model.state_names[j] for j, slack in zip(self._soft, solution.primal[horizon:])
                             if slack > self._slack_threshold)
        return MPCStep(current=model.operating_current + model.current_scale * current, status=solution.status,
                       iterations=solution.iterations, solve_time=elapsed, softened=softened)

    def _require_inside(self, state: np.ndarray) -> None:
        """Raise :class:`~workbench.errors.MPCSolveError` for a measured state outside a hard state limit."""
        for name, (low, high) in self.state_limits.items():
            value = state[self.model.state_names.index(name)]
            if not low <= value <= high:
                raise MPCSolveError(f"{OWNER}: measured {name} = {value:g} is outside its hard limits "
                                    f"[{low:g}, {high:g}] (soft_constraints=False); no current is returned")


__all__ = ["ActiveSetQP", "Constraints", "DiscreteModel", "LinearMPC", "MPCLimits", "MPCSettings", "MPCStep",
           "MPCWeights", "QPSettings", "QPSolution"]
