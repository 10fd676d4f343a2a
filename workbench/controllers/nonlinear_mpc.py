"""Nonlinear model predictive control of a valve-controlled servo with CasADi.

The prediction model is the servo's own nonlinear ODE (:meth:`~workbench.plants.base.Plant.function`:
turbulent orifice flows with √Δp, chamber volumes that change with the stroke, the valve's
current saturation and spool dynamics; Rydberg §4.1), in the servo's scaled states, integrated
over each sample by ``substeps`` classical Runge–Kutta (RK4) steps with the current held.
Multiple shooting (Bock & Plitt 1984, "A multiple shooting algorithm for direct solution of
optimal control problems", IFAC World Congress; Rawlings, Mayne & Diehl, *Model Predictive
Control*, 2nd ed., 2017, §8.5): the states at every sample are decision variables and the
dynamics equality constraints, so the NLP stays sparse and well conditioned::

    min  Σ_{k=1}^{N} w_p·((p[k] − r)/p_scale)² + Σ_{k<N} [ w_i·(u[k] − u_s)² + w_r·(u[k] − u[k−1])² ] + V_f
    s.t. x[0] = measured,  x[k+1] = F_RK4(x[k], u[k], F_L),  u_min ≤ u[k] ≤ u_max,
         lo ≤ pressures[k], position[k] ≤ hi          (k = 1 … N, hard)

with ``u = i/i_N``, ``u_s`` the holding current at the design point, ``F_L`` the (known, constant)
load force of the settings and ``V_f`` the terminal cost of the LQR of the linearized servo at the
design point (as in :mod:`workbench.controllers.mpc`), about the set-point state. The cost and
limits use :class:`~workbench.controllers.mpc.MPCWeights` and
:class:`~workbench.controllers.mpc.MPCLimits`, so a linear and a nonlinear MPC compare on equal terms.

Solvers. ``"rti"`` (the default) is the real-time iteration (Diehl, Bock & Schlöder 2005, "A
real-time iteration scheme for nonlinear optimization in optimal feedback control", SIAM J.
Control Optim. 43; Gros et al. 2020, "From linear to nonlinear MPC: bridging the gap via the
real-time iteration", Int. J. Control 93): one Gauss–Newton SQP iteration per sample, from the
previous solution shifted by one sample with the measured state as its first node (initial-value
embedding), so the iterations of a converging SQP are spread over the samples. The N shooting
nodes are linearized by one CasADi function — the RK4 step and its exact Jacobians, mapped over
the nodes — compiled to C by CasADi's JIT where a C compiler exists (once per process for a servo,
sample time, substeps and load force). The QP is condensed onto the N currents: the linearized
dynamics of all nodes, stacked, are one unit lower block-bidiagonal system, solved by one
triangular solve for the state sensitivities; the cost is quadratic in states and currents, so its
Hessian is exact (Gauss–Newton drops only the dynamics' curvature); and
:class:`~workbench.controllers.mpc.ActiveSetQP` solves it exactly, warm-started from the previous
active set shifted by one stage. ``"sqpmethod"`` solves the NLP to convergence every sample: it
is built once, each sample updates its parameters (measured state, reference, previous current)
and warm-starts from the previous primal and dual solution shifted by one sample, and the solver
is CasADi's ``sqpmethod`` with the ``qrqp`` active-set QP solver (both ship with the casadi wheel;
exact Hessian); ``"ipopt"`` solves the same NLP with IPOPT. The state constraints are hard (in the
QP of a real-time iteration as in the NLP): a failed solve raises
:class:`~workbench.errors.MPCSolveError`. No disturbance estimation: unlike the linear MPC this
controller is not offset-free against an unknown load.
"""

from __future__ import annotations

import hashlib
import os
import shutil
import tempfile
import time
from dataclasses import dataclass, field

import casadi as ca
import numpy as np
import scipy.linalg.lapack

from workbench.controllers.mpc import (
    ActiveSetQP,
    Constraints,
    DiscreteModel,
    MPCLimits,
    MPCWeights,
    QPSettings,
    check_count,
    check_weights,
)
from workbench.errors import MPCSolveError, ParameterError
from workbench.plants.base import OperatingPoint
from workbench.plants.servo import ValveControlledServo
from workbench.plants.validation import require_current_input, require_in_range, require_positive

OWNER = "NonlinearMPC"

SOLVERS = ("rti", "sqpmethod", "ipopt")

JIT_FLAGS = ["-O3", "-march=native", "-fno-math-errno"]
"""C compiler flags of the compiled node function of a real-time iteration."""

JIT_WORK = 1e8
"""Interpreted work (node-function instructions × evaluations) after which the node function is compiled.

About one compile time: the RK4 step of the Appendix-1 servo with its Jacobians is 7 285 instructions,
so with N = 20 the node function is compiled after about 690 real-time iterations (2 s interpreted
on the test machine; its compile takes 2–3 s).
"""


@dataclass
class _Node:
    """The node function of a real-time iteration (a shooting node's RK4 end and Jacobians), interpreted,
    compiled once it pays, and the interpreted work spent on it so far."""

    interpreted: ca.Function
    compiled: ca.Function | None = None
    work: float = 0.0

    def compile(self) -> None:
        """Compile to C with CasADi's JIT where a C compiler can build it; otherwise stay interpreted."""
        compiler = _compiler()
        if compiler is None:
            return
        node = self.interpreted
        options = {"jit": True, "compiler": "shell", "jit_name": f"workbench_{node.name()}",
                   "jit_options": {"compiler": compiler, "linker": compiler, "flags": JIT_FLAGS,
                                   "directory": tempfile.gettempdir() + os.sep}}
        inputs = [node.sx_in(k) for k in range(node.n_in())]
        try:
            self.compiled = ca.Function(node.name(), inputs, node.call(inputs), options)
        except RuntimeError:  # the compiler cannot build CasADi's code: interpreted from now on
            self.work = -float("inf")


#: the node functions of this process, by digest
_NODES: dict[str, _Node] = {}


@dataclass(frozen=True)
class NMPCSettings:
    """Structure and tuning of a :class:`NonlinearMPC`.

    Attributes
    ----------
    sample_time : float
        Ts, s.
    horizon : int
        N in samples, ≥ 1.
    substeps : int
        RK4 steps per sample, ≥ 1 (the step ``Ts/substeps`` must resolve the spool and pressure dynamics).
    weights : MPCWeights
    limits : MPCLimits
    load_force : float
        Load force assumed over the horizon, N.
    solver : {"rti", "sqpmethod", "ipopt"}
        One real-time iteration per sample, or the NLP solved to convergence by SQP (qrqp) or IPOPT.
    max_iter : int
        Iteration limit of the NLP solver (``"sqpmethod"``, ``"ipopt"``).
    tolerance : float
        Optimality tolerance of the NLP solver (scaled; ``"sqpmethod"``, ``"ipopt"``).
    preview : bool
        Use the future reference over the horizon (``step(..., preview=...)``): stage k's position
        cost and the terminal target are about ``r[k]``.
    jit : bool, optional
        ``"rti"``: compile the node function (RK4 and its Jacobians) to C with CasADi's JIT now
        (``True``), never (``False``), or, by default, once the interpreted work of this process's
        iterations on it reaches :data:`JIT_WORK`, about one compile time. Without a C compiler it
        stays interpreted.
    """

    sample_time: float = 5e-3
    horizon: int = 20
    substeps: int = 4
    weights: MPCWeights = field(default_factory=MPCWeights)
    limits: MPCLimits = field(default_factory=MPCLimits)
    load_force: float = 0.0
    solver: str = "rti"
    max_iter: int = 50
    tolerance: float = 1e-6
    preview: bool = False
    jit: bool | None = None


@dataclass(frozen=True)
class NMPCStep:
    """The result of one nonlinear MPC sample.

    Attributes
    ----------
    current : float
        Valve current to hold over the next sample, A.
    status : str
        The NLP solver's return status, or the QP's (``"solved"``) for a real-time iteration.
    iterations : int
        SQP or interior-point iterations, or the QP's active-set changes for a real-time iteration.
    solve_time : float
        Wall time of the solve, s: the NLP solver call, or the whole real-time iteration (the
        linearization, the condensing and the QP; the linear MPC's ``MPCStep.solve_time`` is the QP's alone).
    """

    current: float
    status: str
    iterations: int
    solve_time: float


def _check_settings(settings: NMPCSettings) -> None:
    require_positive(OWNER, "sample_time", settings.sample_time, "s")
    for name in ("horizon", "substeps", "max_iter"):
        check_count(name, getattr(settings, name), OWNER)
    check_weights(settings.weights, OWNER)
    if settings.solver not in SOLVERS:
        raise ParameterError("solver", settings.solver, f"one of {SOLVERS}", OWNER)
    require_positive(OWNER, "tolerance", settings.tolerance, "(scaled)")
    if settings.jit not in (None, True, False):
        raise ParameterError("jit", settings.jit, "True, False or None (compile once it pays)", OWNER)


class NonlinearMPC:
    """Nonlinear MPC of a valve-controlled servo: multiple shooting, RK4, real-time iterations or SQP / IPOPT.

    Parameters
    ----------
    servo : ValveControlledServo
        Its first input must be the valve current.
    point : OperatingPoint
        Design point: the terminal cost is the LQR cost-to-go of the servo linearized here, and its
        pressures and current are the set-point values (only the position follows the reference).
        It should hold ``settings.load_force``, e.g. ``servo.operating_point(0.5, load_force=...)``.
    settings : NMPCSettings

    Raises
    ------
    ParameterError
        Bad settings or limits (see :class:`~workbench.controllers.mpc.LinearMPC`), an operating
        point outside the limits.

    Examples
    --------
    >>> from workbench.plants import FourWayValve, SymmetricCylinder, MassLoad, Fluid, ValveControlledServo
    >>> servo = ValveControlledServo(
    ...     valve=FourWayValve(rated_flow=0.0015, rated_current=0.05, centre_leakage=1.2e-11),
    ...     actuator=SymmetricCylinder(piston_area=0.002, stroke=1.0),
    ...     load=MassLoad(mass=900.0), fluid=Fluid(bulk_modulus=1e9), supply_pressure=21e6)
    >>> point = servo.operating_point(position=0.5)
    >>> nmpc = NonlinearMPC(servo, point, NMPCSettings(horizon=10))
    >>> step = nmpc.step(point.state, reference=0.52)
    >>> step.status, 0 < step.current <= 0.05
    ('solved', True)
    """

    def __init__(self, servo: ValveControlledServo, point: OperatingPoint, settings: NMPCSettings = NMPCSettings()):
        require_current_input(servo, OWNER, "MPC")
        _check_settings(settings)
        self.settings = settings
        self.servo = servo
        low_force, high_force = servo.load_force_range
        require_in_range(OWNER, "load_force", settings.load_force, low_force, high_force, "N",
                         open_low=True, open_high=True)
        constraints = Constraints.of(servo, settings.limits, point, OWNER)
        self.current_limits, self.state_limits = constraints.current, constraints.states
        self._point = point
        self._build(DiscreteModel.of(servo, point, settings.sample_time))
        self.reset()

    @property
    def sample_time(self) -> float:
        """Ts, s."""
        return self.settings.sample_time

    def _build(self, model: DiscreteModel) -> None:
        """The shooting nodes' flow, and the NLP and its solver or the real-time iteration's QP data, once."""
        servo, settings = self.servo, self.settings
        n, scale, current_scale = len(servo.state_names), model.state_scale, model.current_scale
        xs, us = ca.SX.sym("x", n), ca.SX.sym("u")
        rate = ca.Function("rate", [xs, us], [servo.function(xs * scale, ca.vertcat(us * current_scale,
                                                                                      settings.load_force))[0] / scale])
        h = settings.sample_time / settings.substeps
        x = xs
        for _ in range(settings.substeps):
            k1 = rate(x, us)
            k2 = rate(x + h / 2 * k1, us)
            k3 = rate(x + h / 2 * k2, us)
            k4 = rate(x + h * k3, us)
            x = x + h / 6 * (k1 + 2 * k2 + 2 * k3 + k4)
        flow = ca.Function("rk4", [xs, us], [x])
        bounds = np.asarray(self.current_limits) / current_scale
        self._sizes = (n, settings.horizon, scale, current_scale, model.position_index)
        self._current_bounds = bounds
        self._hold = float(self._point.input[0]) / current_scale
        _, self._terminal = model.lqr(settings.weights)
        if settings.solver == "rti":
            self._build_iteration(flow)
        else:
            self._build_nlp(flow)

    def _build_nlp(self, flow: ca.Function) -> None:
        """The multiple-shooting NLP and its solver."""
        settings, weights = self.settings, self.settings.weights
        n, horizon, scale, current_scale, position = self._sizes
        states, currents = ca.MX.sym("X", n, horizon + 1), ca.MX.sym("U", 1, horizon)
        # the reference at samples 1 … N (all equal to the present one without preview)
        measured, reference, previous = ca.MX.sym("x0", n), ca.MX.sym("r", horizon), ca.MX.sym("u_prev")
        setpoint = ca.DM(self._point.state / scale)
        hold = self._hold
        target = ca.vertcat(setpoint[:position], reference[horizon - 1], setpoint[position + 1:])
        cost, constraints = 0, [states[:, 0] - measured]
        last = previous
        for k in range(horizon):
            cost += weights.current * (currents[k] - hold) ** 2 + weights.current_rate * (currents[k] - last) ** 2
            constraints.append(flow(states[:, k], currents[k]) - states[:, k + 1])
            if k + 1 < horizon:
                cost += weights.position * (states[position, k + 1] - reference[k]) ** 2
            last = currents[k]
        # the LQR ξ is in deviations over the scaled state: the NLP states are absolute over the scale
        tail = ca.vertcat(states[:, horizon] - target, currents[horizon - 1] - hold)
        cost += ca.bilin(ca.DM(self._terminal), tail, tail)
        variables = ca.veccat(states, currents)
        nlp = {"x": variables, "p": ca.vertcat(measured, reference, previous), "f": cost,
               "g": ca.vertcat(*constraints)}
        if settings.solver == "sqpmethod":
            options = {"qpsol": "qrqp", "qpsol_options": {"print_iter": False, "print_header": False,
                                                          "error_on_fail": False},
                       "print_header": False, "print_iteration": False, "print_status": False, "print_time": False,
                       "max_iter": settings.max_iter, "tol_du": settings.tolerance, "tol_pr": settings.tolerance,
                       "error_on_fail": False, "show_eval_warnings": False}
        else:
            options = {"ipopt": {"print_level": 0, "max_iter": settings.max_iter, "tol": settings.tolerance,
                                 "warm_start_init_point": "yes", "sb": "yes"},
                       "print_time": False, "error_on_fail": False, "show_eval_warnings": False}
        self._solver = ca.nlpsol("nmpc", settings.solver, nlp, options)

        lower, upper = np.full((n, horizon + 1), -np.inf), np.full((n, horizon + 1), np.inf)
        for name, (low, high) in self.state_limits.items():
            j = self.servo.state_names.index(name)
            lower[j, 1:], upper[j, 1:] = low / scale[j], high / scale[j]
        bounds = self._current_bounds
        self._lbx = np.concatenate([lower.ravel(order="F"), np.full(horizon, bounds[0])])
        self._ubx = np.concatenate([upper.ravel(order="F"), np.full(horizon, bounds[1])])

    def _build_iteration(self, flow: ca.Function) -> None:
        """The real-time iteration: the compiled linearization and condensing, and the fixed parts of its QP."""
        settings, weights = self.settings, self.settings.weights
        n, horizon, scale, _, position = self._sizes
        soft = np.array([self.servo.state_names.index(name) for name in self.state_limits])
        xs, us = ca.SX.sym("x", n), ca.SX.sym("u")
        end = flow(xs, us)
        node = ca.Function("nmpc_node", [xs, us], [end, ca.densify(ca.jacobian(end, xs)),
                                                    ca.densify(ca.jacobian(end, us))])
        self._node = _NODES.setdefault(hashlib.sha256(node.serialize().encode()).hexdigest(), _Node(node))
        self._work = horizon * node.n_instructions()  # of one interpreted iteration
        if settings.jit and self._node.compiled is None:
            self._node.compile()
        # CasADi's column-major (n, N) matrices are these row-major (N, n) arrays; the Jacobian blocks come out
        # transposed: jacobians[k] = A_kᵀ
        self._nodes, self._node_currents = np.zeros((horizon + 1, n)), np.zeros(horizon)
        self._ends, self._jacobians, self._inputs = (np.zeros((horizon, n)), np.zeros((horizon, n, n)),
                                                     np.zeros((horizon, n)))
        self._soft = soft
        self._bind()
        # the sensitivities δx[k+1] = S_k·(δU, 1): S_k = A_k·S_{k−1} + (B_k in column k, defect k in column N)
        self._sensitivity, self._product = np.zeros((horizon, n, horizon + 1)), np.zeros((n, horizon + 1))
        self._node_index = np.arange(horizon)
        # the cost's constant current part: w_i·Σ(u − u_s)² + w_r·Σ(u[k] − u[k−1])², u[−1] the last current
        self._difference = np.eye(horizon) - np.eye(horizon, k=-1)
        self._current_hessian = 2.0 * (weights.current * np.eye(horizon)
                                       + weights.current_rate * self._difference.T @ self._difference)
        self._setpoint = self._point.state / scale
        self._tail = np.zeros((n + 1, horizon))
        self._tail[n, -1] = 1.0
        # one-sided rows over δU: the currents above their low and below their high limit, then each soft
        # state likewise at nodes 1 … N (node-major)
        limits = np.array([self.state_limits[name] for name in self.state_limits]) / scale[soft, None]
        count = soft.size * horizon
        self._rows = np.zeros((2 * horizon + 2 * count, horizon))
        self._rows[:horizon], self._rows[horizon:2 * horizon] = np.eye(horizon), -np.eye(horizon)
        self._limits = (np.tile(limits[:, 0], horizon), np.tile(limits[:, 1], horizon))
        self._bounds = np.zeros(self._rows.shape[0])
        # warm start: an active row of node k ≥ 1 is the same row of node k − 1 one sample later; one of the
        # last node stays
        stride = np.r_[np.ones(2 * horizon, dtype=int), np.full(2 * count, soft.size)]
        stage = np.r_[np.tile(np.arange(horizon), 2), np.tile(np.repeat(np.arange(horizon), soft.size), 2)]
        index = np.arange(stride.size)
        self._successors = np.column_stack([np.where(stage > 0, index - stride, -1),
                                            np.where(stage == horizon - 1, index, -1)])
        self._qp_settings = QPSettings()

    def reset(self) -> None:
        """Forget the previous run: cold start from the design point, previous current = its holding current."""
        n, horizon, scale, _, _ = self._sizes
        states = np.tile(self._point.state / scale, (horizon + 1, 1))
        if self.settings.solver == "rti":
            self._nodes[:], self._node_currents[:] = states, self._hold
            self._active = np.zeros(0, dtype=int)
        else:
            self._guess = np.concatenate([states.ravel(), np.full(horizon, self._hold)])
            self._multipliers: tuple[np.ndarray, np.ndarray] | None = None
        self._previous_current = self._hold

    def step(self, state, reference: float, preview=None) -> NMPCStep:
        """One sample: solve the NLP from the measured ``state`` (SI) for ``reference`` (m); return the first current.

        ``preview`` (``settings.preview``) is the reference at the next ``horizon`` samples, m.

        Raises
        ------
        ParameterError
            A state of the wrong shape or not finite, a reference outside the position limits.
        MPCSolveError
            The NLP solver did not succeed (infeasible hard constraints, iteration limit).
        """
        n, horizon, scale, current_scale, position = self._sizes
        measured = np.asarray(state, dtype=float).ravel()
        if measured.shape != (n,) or not np.all(np.isfinite(measured)):
            raise ParameterError("state", state, f"{n} finite values ordered as {self.servo.state_names}", OWNER)
        require_in_range(OWNER, "reference", reference, *self.state_limits["position"], "m (the position limits)")
        x0 = measured / scale
        ahead = np.full(horizon, reference)
        if self.settings.preview and preview is not None:
            ahead = np.asarray(preview, dtype=float).ravel()
            if ahead.shape != (horizon,) or not np.all(np.isfinite(ahead)):
                raise ParameterError("preview", preview, f"{horizon} finite positions (m), one per stage", OWNER)
        if self.settings.solver == "rti":
            return self._iterate(x0, ahead / scale[position], measured, reference)
        guess = self._guess.copy()
        guess[:n] = x0
        arguments = {"x0": guess, "p": np.concatenate([x0, ahead / scale[position], [self._previous_current]]),
                     "lbx": self._lbx, "ubx": self._ubx, "lbg": 0.0, "ubg": 0.0}
        if self._multipliers is not None:
            arguments["lam_x0"], arguments["lam_g0"] = self._multipliers
        start = time.perf_counter()
        solution = self._solver(**arguments)
        elapsed = time.perf_counter() - start
        stats = self._solver.stats()
        if not stats["success"]:
            raise MPCSolveError(f"{OWNER}: {self.settings.solver} returned '{stats['return_status']}' after "
                                f"{stats.get('iter_count', '?')} iterations at state {measured.tolist()} and "
                                f"reference {reference:g} m; no current is returned")
        primal = np.asarray(solution["x"]).ravel()
        current = float(np.clip(primal[n * (horizon + 1)], *self._current_bounds))
        self._guess = self._shifted(primal, n)
        self._multipliers = (self._shifted(np.asarray(solution["lam_x"]).ravel(), n),
                             np.concatenate([np.asarray(solution["lam_g"]).ravel()[n:], np.zeros(n)]))
        self._previous_current = current
        return NMPCStep(current=current * current_scale, status=stats["return_status"],
                        iterations=int(stats.get("iter_count", 0)), solve_time=elapsed)

    def _bind(self) -> None:
        """Map the present node function (compiled if it is) over the nodes and bind its arguments and results to
        this controller's arrays, which CasADi then reads and writes in place."""
        horizon = self.settings.horizon
        node = self._node.compiled if self._node.compiled is not None and self.settings.jit is not False \
            else self._node.interpreted
        self._linearization = node.map(horizon)
        self._buffer, self._linearize = self._linearization.buffer()
        self._buffer.set_arg(0, memoryview(self._nodes[:horizon]))
        self._buffer.set_arg(1, memoryview(self._node_currents))
        for k, result in enumerate((self._ends, self._jacobians, self._inputs)):
            self._buffer.set_res(k, memoryview(result))
        self._compiled = node is self._node.compiled

    def _iterate(self, x0: np.ndarray, ahead: np.ndarray, measured: np.ndarray, reference: float) -> NMPCStep:
        """One real-time iteration from the shifted previous solution; ``ahead`` is the scaled reference at nodes
        1 … N."""
        n, horizon, _, current_scale, _ = self._sizes
        nodes, currents, rows, bounds = self._nodes, self._node_currents, self._rows, self._bounds
        if not self._compiled and self.settings.jit is None:
            if self._node.compiled is None:
                self._node.work += self._work
                if self._node.work >= JIT_WORK:
                    self._node.compile()
            if self._node.compiled is not None:
                self._bind()
        weights, position, soft = self.settings.weights, self._sizes[4], self._soft
        start = time.perf_counter()
        nodes[0] = x0
        self._linearize()  # the RK4 ends and Jacobians at every node
        sensitivity, product = self._sensitivity, self._product
        sensitivity[:] = 0.0
        sensitivity[self._node_index, :, self._node_index] = self._inputs
        sensitivity[:, :, horizon] = self._ends - nodes[1:]
        for k in range(1, horizon):  # causal: S_{k−1} is zero from column k on, so column k keeps B_k
            np.matmul(self._jacobians[k].T, sensitivity[k - 1], out=product)
            sensitivity[k] += product
        # cost ½δUᵀHδU + gᵀδU: positions at nodes 1 … N−1, currents, and the cost-to-go at node N
        tracked = sensitivity[:-1, position, :horizon]
        error = nodes[1:horizon, position] + sensitivity[:-1, position, horizon] - ahead[:-1]
        rate = self._difference @ currents
        rate[0] -= self._previous_current
        tail = self._tail
        tail[:n] = sensitivity[-1, :, :horizon]
        deviation = np.append(nodes[horizon] + sensitivity[-1, :, horizon] - self._setpoint, currents[-1] - self._hold)
        deviation[position] -= ahead[-1] - self._setpoint[position]
        weighted = self._terminal @ tail
        hessian = self._current_hessian + (2.0 * weights.position) * (tracked.T @ tracked) + 2.0 * (tail.T @ weighted)
        gradient = (2.0 * weights.current) * (currents - self._hold) + (2.0 * weights.current_rate) * (
            self._difference.T @ rate) + (2.0 * weights.position) * (tracked.T @ error) + 2.0 * (weighted.T @ deviation)
        # the constraints on δU: current limits, then the soft states at nodes 1 … N
        states = sensitivity[:, soft, :horizon].reshape(-1, horizon)
        predicted = (nodes[1:, soft] + sensitivity[:, soft, horizon]).ravel()
        count = predicted.size
        rows[2 * horizon:2 * horizon + count], rows[2 * horizon + count:] = states, -states
        low, high = self._current_bounds
        bounds[:horizon], bounds[horizon:2 * horizon] = low - currents, currents - high
        bounds[2 * horizon:2 * horizon + count] = self._limits[0] - predicted
        bounds[2 * horizon + count:] = predicted - self._limits[1]
        # least-distance form: H = LLᵀ (positive definite: w_i + w_r > 0), δU = δU₀ + L⁻ᵀy with δU₀ = −H⁻¹g
        factor, _ = scipy.linalg.lapack.dpotrf(hessian, lower=1)
        inverse, _ = scipy.linalg.lapack.dtrtri(factor, lower=1)
        unconstrained = -(inverse.T @ (inverse @ gradient))
        qp = ActiveSetQP(rows @ inverse.T, self._qp_settings.max_iter, self._qp_settings.tolerance, gram=False)
        w = bounds - rows @ unconstrained
        warm = self._successors[self._active].ravel()
        solution = qp.solve(w, warm[warm >= 0])
        if solution.status != "solved" and self._active.size:  # the shifted active set misled it: from scratch
            solution = qp.solve(w)
        if solution.status != "solved":
            raise MPCSolveError(f"{OWNER}: the real-time iteration's QP returned '{solution.status}' after "
                                f"{solution.iterations} active-set changes at state {measured.tolist()} and "
                                f"reference {reference:g} m (the hard state constraints cannot be met on the "
                                "linearized plan); no current is returned")
        step = unconstrained + inverse.T @ solution.primal
        # the new plan, shifted one sample for the next iteration (its last node and current repeated)
        planned = nodes[1:] + sensitivity @ np.append(step, 1.0)
        current = float(min(max(currents[0] + step[0], low), high))
        currents += step
        currents[:-1] = currents[1:].copy()
        nodes[:horizon], nodes[horizon] = planned, planned[-1]
        self._active, self._previous_current = solution.active, current
        elapsed = time.perf_counter() - start
        return NMPCStep(current=current * current_scale, status=solution.status, iterations=solution.iterations,
                        solve_time=elapsed)

    def _shifted(self, vector: np.ndarray, n: int) -> np.ndarray:
        """A primal (or bound-multiplier) vector advanced one sample, the last state and current repeated."""
        horizon = self.settings.horizon
        states, currents = vector[:n * (horizon + 1)].reshape(horizon + 1, n), vector[n * (horizon + 1):]
        return np.concatenate([np.vstack([states[1:], states[-1:]]).ravel(), currents[1:], currents[-1:]])


def _compiler() -> str | None:
    """The C compiler of CasADi's JIT: ``$CC``, else cc, gcc or clang on the PATH; None without one."""
    return next((path for name in (os.environ.get("CC"), "cc", "gcc", "clang") if name and (path := shutil.which(name))),
                None)


__all__ = ["NMPCSettings", "NMPCStep", "NonlinearMPC"]
