"""The servo loop as CasADi expressions of the controller parameters (the tuner's model).

The plant enters numerically (its linearization at a scenario's operating point); the controller
enters through its law evaluated on symbolic parameter values, so every loop quantity below is an
exact, differentiable function of the parameters. CasADi has no complex type: a frequency
response ``G(jω) = C·(jωI − A)⁻¹·B + D`` is computed from the real 2n-by-2n system
``[[−A, −ωI], [ωI, −A]]·[xr; xi] = [B; 0]`` and returned as (real, imaginary) parts.

A sampled controller is tuned on the sampled loop, the one its certificate analyses: the plant
sampled with a zero-order hold at the controller's ``Ts`` (once per plant, cached), the controller's
discrete matrices from its sampled law, responses at ``z = e^{jωTs} = c + js`` (``c = cos ωTs``,
``s = sin ωTs``; the real system becomes ``[[cI − A, −sI], [sI, cI − A]]``) up to the Nyquist
frequency π/Ts, DC quantities at ``z = 1`` and the step rollout in exact sample steps.
"""

from __future__ import annotations

import math
import weakref
from dataclasses import dataclass

import casadi as ca
import control
import numpy as np
from scipy.linalg import matrix_balance

from workbench.analysis.closed_loop import siso
from workbench.analysis.frequency import evaluate, sample_time, unit_circle
from workbench.controllers.protocol import Controller


def _point(omega, dt: float) -> tuple:
    """(Re, Im) of the frequency point: ``jω``, or ``z = e^{jωTs}`` for ``dt = Ts > 0`` (exactly −1 at π/Ts
    for a numeric ω)."""
    if not dt:
        return 0.0, omega
    if isinstance(omega, (ca.SX, ca.MX)):
        return ca.cos(omega * dt), ca.sin(omega * dt)
    z = complex(unit_circle(np.array([float(omega)]), dt)[0])
    return z.real, z.imag


def response(a, b, c, d, omega, dt: float = 0.0) -> tuple:
    """(Re, Im) of ``C·(zI − A)⁻¹·B + D`` at ``z = jω`` (``dt = 0``) or ``z = e^{jω·dt}`` for SISO
    ``(A, B, C, D)`` (numeric or symbolic), ``omega`` a scalar."""
    n = a.shape[0]
    if n == 0:
        return d[0, 0], 0.0 * omega
    eye = ca.DM.eye(n)
    if dt:
        cosine, sine = _point(omega, dt)
        system = ca.vertcat(ca.horzcat(cosine * eye - a, -sine * eye), ca.horzcat(sine * eye, cosine * eye - a))
    else:
        system = ca.vertcat(ca.horzcat(-a, -omega * eye), ca.horzcat(omega * eye, -a))
    solution = ca.solve(system, ca.vertcat(b, ca.DM.zeros(n, 1)))
    real, imag = c @ solution[:n] + d, c @ solution[n:]
    return real[0, 0], imag[0, 0]


def _balancing(a_numeric: np.ndarray) -> np.ndarray:
    """The diagonal similarity scaling that balances ``a_numeric`` (no permutation)."""
    _, (scaling, _) = matrix_balance(np.asarray(a_numeric, dtype=float), permute=False, separate=True)
    return scaling


def _balanced(a, b, c, d, scaling: np.ndarray):
    """Similarity-scale (A, B, C, D) (numeric or symbolic) by ``scaling``: ``S⁻¹AS, S⁻¹B, CS, D``."""
    left, right = ca.DM(np.diag(1.0 / scaling)), ca.DM(np.diag(scaling))
    return left @ a @ right, left @ b, c @ right, d


#: SISO channels and their modal responses, per plant object (plants are reused across tuner retries)
_CHANNELS: weakref.WeakKeyDictionary = weakref.WeakKeyDictionary()
_MODES: weakref.WeakKeyDictionary = weakref.WeakKeyDictionary()


def _channel(plant: control.StateSpace, output: str, input: str) -> control.StateSpace:
    """The SISO channel ``output ← input`` of ``plant``, built once."""
    cache = _CHANNELS.setdefault(plant, {})
    if (output, input) not in cache:
        cache[(output, input)] = siso(plant, output, input)
    return cache[(output, input)]


def _modes(plant: control.StateSpace, output: str, input: str) -> ca.Function | None:
    """``ω ↦ (Re, Im)`` of one channel from its eigen-decomposition, ``Σ r_k/(z − λ_k) + D`` at ``z = jω``
    (``z = e^{jωTs}`` for a sampled plant; cheap to differentiate), as a CasADi Function; ``None`` when the
    eigenvectors are ill-conditioned."""
    cache = _MODES.setdefault(plant, {})
    if (output, input) not in cache:
        channel = _channel(plant, output, input)
        a = np.asarray(channel.A, dtype=float)
        b, c = np.asarray(channel.B, dtype=float), np.asarray(channel.C, dtype=float)
        eigenvalues, vectors = np.linalg.eig(a)
        if np.linalg.cond(vectors) > 1e8:
            cache[(output, input)] = None
        else:
            residues = (c @ vectors).ravel() * np.linalg.solve(vectors, b).ravel()
            omega = ca.SX.sym("omega")
            sigma, nu = ca.DM(eigenvalues.real), ca.DM(eigenvalues.imag)
            r_re, r_im = ca.DM(residues.real), ca.DM(residues.imag)
            dt = sample_time(channel)
            if dt:
                # residue/(z − pole), z − pole = (cos ωTs − σ) + j(sin ωTs − ν): times the conjugate over its norm
                along, across = ca.cos(omega * dt) - sigma, ca.sin(omega * dt) - nu
                denominator = along**2 + across**2
                real = float(np.asarray(channel.D)[0, 0]) + ca.sum1((r_re * along + r_im * across) / denominator)
                imag = ca.sum1((r_im * along - r_re * across) / denominator)
            else:
                # residue/(jω − pole), pole = σ + jν: multiply by the conjugate of (−σ + j(ω − ν)); vectorised
                offset = omega - nu
                denominator = sigma**2 + offset**2
                real = float(np.asarray(channel.D)[0, 0]) + ca.sum1((-r_re * sigma + r_im * offset) / denominator)
                imag = ca.sum1((-r_im * sigma - r_re * offset) / denominator)
            cache[(output, input)] = ca.Function("modal_response", [omega], [real, imag])
    return cache[(output, input)]


def _modal_response(plant: control.StateSpace, output: str, input: str, omega):
    """(Re, Im) of a numeric plant channel at a symbolic ω: the modal form of :func:`_modes`, or a balanced
    symbolic solve if the eigenvectors are ill-conditioned."""
    modes = _modes(plant, output, input)
    if modes is None:
        channel = _channel(plant, output, input)
        a, b, c, d = (ca.DM(np.asarray(m, dtype=float)) for m in (channel.A, channel.B, channel.C, channel.D))
        return response(*_balanced(a, b, c, d, _balancing(channel.A)), omega, sample_time(channel))
    real, imag = modes(omega)
    return real, imag


def _multiply(x, y):
    return x[0] * y[0] - x[1] * y[1], x[0] * y[1] + x[1] * y[0]


def _divide(x, y):
    norm = y[0] ** 2 + y[1] ** 2
    return (x[0] * y[0] + x[1] * y[1]) / norm, (x[1] * y[0] - x[0] * y[1]) / norm


@dataclass(frozen=True)
class SymbolicLoop:
    """One scenario's loop as CasADi expressions of the controller parameters ``p``.

    The plant's frequency responses are exact complex numbers (numpy); the controller's are
    symbolic; they combine by complex arithmetic on (real, imaginary) pairs:
    ``L = −Σ K_j·P_j`` (loop broken at the valve input), ``T = P_x·K_r/(1 + L)``.
    The DC compliance and the step rollout use the closed-loop state space, balanced at the
    reference parameters. With ``sample_time`` > 0 every matrix is discrete (plant sampled with a
    zero-order hold, controller from its sampled law) and ω runs up to the Nyquist frequency π/Ts.
    """

    plant: control.StateSpace
    signals: tuple[str, ...]
    controller_matrices: tuple
    compliance: tuple
    tracking: tuple
    tracking_output: ca.DM
    sample_time: float = 0.0

    @property
    def nyquist(self) -> float:
        """π/Ts, the end of a sampled loop's frequency axis (``inf`` if continuous), rad/s."""
        return math.pi / self.sample_time if self.sample_time else math.inf

    def _plant(self, output: str, input: str, omega):
        """Plant response as (Re, Im): exact numpy values (1×N DM) for numeric ω (scalar or array), a
        balanced symbolic solve for a symbolic scalar ω."""
        if isinstance(omega, (ca.SX, ca.MX)):
            return _modal_response(self.plant, output, input, omega)
        channel = _channel(self.plant, output, input)
        values = evaluate(channel, np.atleast_1d(omega))
        return ca.DM(values.real).T, ca.DM(values.imag).T

    def _controller(self, signal: str, omega):
        """Controller response from ``signal`` as (Re, Im), 1×N for numeric ω.

        With a constant Ac (filter constants fixed, gains tunable) the resolvent ``(zI − Ac)⁻¹``
        (``z = jω``, or ``e^{jωTs}`` if sampled) is numeric and the response is one symbolic product for
        all frequencies.
        """
        a, b, c, d = self.controller_matrices
        k = self.signals.index(signal)
        bk, dk = b[:, k], d[:, k]
        if isinstance(omega, (ca.SX, ca.MX)) or not a.is_constant():
            pairs = [response(a, bk, c, dk, w, self.sample_time) for w in (np.atleast_1d(omega) if not isinstance(
                omega, (ca.SX, ca.MX)) else [omega])]
            return ca.horzcat(*[pr[0] for pr in pairs]), ca.horzcat(*[pr[1] for pr in pairs])
        omega = np.atleast_1d(np.asarray(omega, dtype=float))
        n = a.shape[0]
        ones = ca.DM.ones(1, omega.size)
        if n == 0:
            return dk @ ones, 0.0 * (dk @ ones)
        points = unit_circle(omega, self.sample_time) if self.sample_time else 1j * omega
        resolvent = np.linalg.inv(points[:, None, None] * np.eye(n) - np.asarray(ca.evalf(a)))
        weights = resolvent.reshape(omega.size, n * n).T  # row-major (i, j) pairs × frequencies
        products = ca.reshape((c.T @ bk.T).T, 1, n * n)  # c_i·b_j in the same (i, j) order
        return products @ ca.DM(weights.real) + dk @ ones, products @ ca.DM(weights.imag)

    def open_loop_response(self, omega: float):
        """(Re, Im) of L(jω)."""
        total = (0.0, 0.0)
        for signal in self.signals:
            if signal == "reference":
                continue
            term = _multiply(self._controller(signal, omega), self._plant(signal, "current", omega))
            total = (total[0] - term[0], total[1] - term[1])
        return total

    def position_loop_response(self, omega: float):
        """(Re, Im) of the loop broken at the position feedback, the other feedbacks closed: ``L_x/(1 + L_inner)``."""
        return self.broken_loop_response("position", omega)

    def feedback_response(self, omega: float):
        """(Re, Im) of the complementary sensitivity ``L_x/(1 + L_x)`` of the position loop (no feed-forward)."""
        loop = self.position_loop_response(omega)
        return _divide(loop, (1.0 + loop[0], loop[1]))

    def broken_loop_response(self, signal: str, omega: float):
        """(Re, Im) of the loop broken at the measured ``signal`` with every other feedback closed,
        ``L_s/(1 + L_others)`` (``""``: broken at the valve input, :meth:`open_loop_response`)."""
        if not signal:
            return self.open_loop_response(omega)
        broken, others = (0.0, 0.0), (0.0, 0.0)
        for name in self.signals:
            if name == "reference":
                continue
            term = _multiply(self._controller(name, omega), self._plant(name, "current", omega))
            if name == signal:
                broken = (-term[0], -term[1])
            else:
                others = (others[0] - term[0], others[1] - term[1])
        return _divide(broken, (1.0 + others[0], others[1]))

    def tracking_response(self, omega: float):
        """(Re, Im) of the position/reference closed loop T(jω)."""
        loop = self.open_loop_response(omega)
        forward = _multiply(self._plant("position", "current", omega), self._controller("reference", omega))
        return _divide(forward, (1.0 + loop[0], loop[1]))

    def compliance_response(self, omega: float):
        """(Re, Im) of the closed-loop compliance Xp/F_L(jω), m/N: ``P_xF + P_xi·(Σ K_j·P_jF)/(1 + L)``."""
        if "load_force" not in self.plant.input_labels:
            raise ValueError("the plant has no load_force input")
        total = (0.0, 0.0)
        for signal in self.signals:
            if signal == "reference":
                continue
            term = _multiply(self._controller(signal, omega), self._plant(signal, "load_force", omega))
            total = (total[0] + term[0], total[1] + term[1])
        current = _divide(total, self.sensitivity_denominator(omega))
        through = _multiply(self._plant("position", "current", omega), current)
        direct = self._plant("position", "load_force", omega)
        return direct[0] + through[0], direct[1] + through[1]

    def step_error_energy(self, omega: np.ndarray):
        """Infinite-horizon ISE of the unit step, ``∫₀^∞ e(t)² dt = (1/π)∫₀^∞ |1 − T(jω)|²/ω² dω`` (Parseval),
        by the trapezoidal rule in ln ω over ``omega`` (which must span the loop's dynamics).

        Sampled: ``Ts·Σ e[k]² = (Ts²/π)∫₀^{π/Ts} |1 − T(e^{jωTs})|²/(4 sin²(ωTs/2)) dω`` (discrete Parseval with
        the step's ``z/(z − 1)``; → the continuous integral as Ts → 0), over ``omega`` cut at π/Ts.
        """
        omega = np.asarray(omega, dtype=float)
        if self.sample_time:
            omega = np.append(omega[omega < self.nyquist], self.nyquist)
        real, imag = self.tracking_response(omega)
        if self.sample_time:
            chord = 2 * np.sin(omega * self.sample_time / 2) / self.sample_time  # |e^{jωTs} − 1|/Ts → ω
            integrand = ((1.0 - real) ** 2 + imag**2) * ca.DM(omega / chord**2).T  # times ω: d(ln ω)
        else:
            integrand = ((1.0 - real) ** 2 + imag**2) / ca.DM(omega).T  # the integrand times ω: d(ln ω)
        steps = np.diff(np.log(omega))
        weights = np.zeros(omega.size)
        weights[:-1] += steps / 2
        weights[1:] += steps / 2
        return (integrand @ ca.DM(weights))[0, 0] / math.pi

    def step_rollout(self, step: float, duration: float, count: int):
        """Position samples of the linear closed loop for a reference step, trapezoidal rule (``count`` steps);
        a sampled loop runs its own exact sample steps instead, ``round(duration/Ts)`` of them (at least one)."""
        a, b = self.tracking
        n = a.shape[0]
        if self.sample_time:
            count = max(1, round(duration / self.sample_time))
            propagate, drive = a, b * step
        else:
            h = duration / count
            inverse = ca.inv(ca.DM.eye(n) - 0.5 * h * a)
            propagate, drive = inverse @ (ca.DM.eye(n) + 0.5 * h * a), inverse @ b * (h * step)
        x, positions = ca.DM.zeros(n, 1), []
        for _ in range(count):
            x = propagate @ x + drive
            positions.append((self.tracking_output @ x)[0, 0])
        return positions

    def sensitivity_denominator(self, omega: float):
        """(Re, Im) of 1 + L(jω)."""
        loop = self.open_loop_response(omega)
        return 1.0 + loop[0], loop[1]

    def static_compliance(self):
        """Closed-loop DC compliance Xp/F_L (m/N; negative: the servo pushes back): at ``s = 0``, or ``z = 1``
        if sampled (``D + C·(I − A)⁻¹·B``)."""
        a, b, c, d = self.compliance
        if self.sample_time:
            a = a - ca.DM.eye(a.shape[0])
        return (d - c @ ca.solve(a, b))[0, 0]


#: ZOH-sampled plants per continuous plant object and sample time (a scenario's linearization is reused)
_SAMPLED: weakref.WeakKeyDictionary = weakref.WeakKeyDictionary()


def sampled_plant(plant: control.StateSpace, sample_time: float) -> control.StateSpace:
    """``plant`` sampled with a zero-order hold at ``sample_time`` s, signal names kept; built once per
    (plant, Ts): the discrete plant :func:`workbench.analysis.closed_loop.connect` certifies a sampled
    controller on."""
    cache = _SAMPLED.setdefault(plant, {})
    if sample_time not in cache:
        discrete = control.sample_system(plant, sample_time, method="zoh")
        cache[sample_time] = control.ss(discrete.A, discrete.B, discrete.C, discrete.D, dt=sample_time,
                                        inputs=list(plant.input_labels), outputs=list(plant.output_labels))
    return cache[sample_time]


def _controller_matrices(controller: Controller, p: ca.SX):
    """Symbolic (Ac, Bc, Cc, Dc) of the linear controller at parameter values ``p``: continuous, or the
    discrete matrices of its sampled law (``x[k+1] = Ac·x[k] + Bc·s[k]``)."""
    x = ca.SX.sym("xc", len(controller.state_names))
    s = ca.SX.sym("s", len(controller.signals))
    values = {param.name: p[k] for k, param in enumerate(controller.parameters)}
    nxt, _, command = controller.law(x, s, values)
    zero_x, zero_s = ca.DM.zeros(x.shape[0]), ca.DM.zeros(s.shape[0])
    return tuple(ca.substitute(ca.jacobian(expr, var), ca.vertcat(x, s), ca.vertcat(zero_x, zero_s))
                 for expr, var in ((nxt, x), (nxt, s), (command, x), (command, s)))


def symbolic_loop(plant: control.StateSpace, controller: Controller, p: ca.SX, reference: np.ndarray) -> SymbolicLoop:
    """Build the :class:`SymbolicLoop` of ``controller`` around the linear ``plant``.

    Parameters
    ----------
    plant : control.StateSpace
        Continuous plant with inputs ``current`` (and optionally ``load_force``) and named outputs
        including ``position`` and every measured signal of the controller; sampled here with a
        zero-order hold (:func:`sampled_plant`) when the controller is sampled.
    controller : Controller
        A continuous or sampled controller.
    p : casadi.SX
        Symbolic parameter vector.
    reference : ndarray
        Parameter values at which the closed loop is balanced for the DC solve.
    """
    dt = float(controller.sample_time) if controller.sampled else 0.0
    if dt:
        plant = sampled_plant(plant, dt)
    ac, bc, cc, dc = _controller_matrices(controller, p)
    outputs, inputs = list(plant.output_labels), list(plant.input_labels)
    a, b, c, d = (ca.DM(np.asarray(m, dtype=float)) for m in (plant.A, plant.B, plant.C, plant.D))
    b_current = b[:, inputs.index("current")]
    b_force = b[:, inputs.index("load_force")] if "load_force" in inputs else ca.DM.zeros(a.shape[0], 1)
    d_force = d[:, inputs.index("load_force")] if "load_force" in inputs else ca.DM.zeros(d.shape[0], 1)
    measured = [name for name in controller.signals if name != "reference"]
    c_m = ca.vertcat(*[c[outputs.index(name), :] for name in measured])
    d_mf = ca.vertcat(*[d_force[outputs.index(name)] for name in measured])
    if any(float(d[outputs.index(name), inputs.index("current")]) != 0 for name in measured):
        raise ValueError("measured signals with direct feed-through from the valve current form an algebraic loop")
    meas = [controller.signals.index(name) for name in measured]
    bc_m = ca.horzcat(*[bc[:, k] for k in meas])
    dc_m = ca.horzcat(*[dc[:, k] for k in meas])
    m = ac.shape[0]
    position = outputs.index("position")
    a_closed = ca.vertcat(ca.horzcat(a + b_current @ dc_m @ c_m, b_current @ cc), ca.horzcat(bc_m @ c_m, ac))
    force_b = ca.vertcat(b_force + b_current @ dc_m @ d_mf, bc_m @ d_mf)
    c_position = ca.horzcat(c[position, :], ca.SX(1, m))
    tracking_b = ca.vertcat(b_current @ dc[:, controller.signals.index("reference")],
                            bc[:, controller.signals.index("reference")])
    scaling = _balancing(ca.Function("at_reference", [p], [a_closed])(reference))  # once, at the reference
    compliance = _balanced(a_closed, force_b, c_position, d_force[position], scaling)
    a_t, b_t, c_t, _ = _balanced(a_closed, tracking_b, c_position, 0.0, scaling)
    return SymbolicLoop(plant=plant, signals=tuple(controller.signals), controller_matrices=(ac, bc, cc, dc),
                        compliance=compliance, tracking=(a_t, b_t), tracking_output=c_t, sample_time=dt)
