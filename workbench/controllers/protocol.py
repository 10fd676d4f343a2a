"""What the closed-loop assembly, the simulator and the tuner need of a controller."""

from __future__ import annotations

from typing import Protocol

import casadi as ca
import control
import numpy as np

from workbench.controllers.parameters import Parameter


class Controller(Protocol):
    """A servo controller: measured signals in, valve current out.

    Attributes
    ----------
    signals : tuple of str
        Signals read, in :data:`workbench.controllers.blocks.SIGNALS` order, ``reference`` first.
    state_names : tuple of str
        Internal states.
    parameters : tuple of Parameter
        All parameters (qualified names) with values, bounds and units.
    sample_time : float or None
        Ts for a sampled controller, ``None`` for a continuous one.
    output_limits : (float, float) or None
        Current saturation, A.
    function : casadi.Function
        ``(x, signals, p) -> (dx/dt or x[k+1], current, unsaturated current)``, ``p`` ordered as
        ``parameters``; it accepts CasADi symbols for ``p`` (the tuner) as well as numbers.
    """

    signals: tuple[str, ...]
    state_names: tuple[str, ...]
    parameters: tuple[Parameter, ...]
    sample_time: float | None
    output_limits: tuple[float, float] | None
    function: ca.Function

    @property
    def sampled(self) -> bool: ...

    @property
    def parameter_vector(self) -> np.ndarray: ...

    def with_values(self, values) -> Controller: ...

    def to_statespace(self) -> control.StateSpace: ...

    def initial_state(self, signals: np.ndarray) -> np.ndarray:
        """Internal states at the start of a simulation whose measured ``signals`` are at rest."""
        ...


def rest_state(controller: Controller, signals: np.ndarray) -> np.ndarray:
    """States of a linear controller in equilibrium with constant ``signals``: ``A·x + B·s = 0`` (continuous) or
    ``x = A·x + B·s`` (sampled), the minimum-norm solution, so integrators stay empty.

    Filters charged this way (a derivative filter on the measured position, a feed-forward filter
    on the reference) give no spurious kick at t = 0.
    """
    linear = controller.to_statespace()
    a, b = np.asarray(linear.A, dtype=float), np.asarray(linear.B, dtype=float)
    if a.size == 0:
        return np.zeros(0)
    matrix = np.eye(a.shape[0]) - a if controller.sampled else a
    rhs = b @ np.asarray(signals, dtype=float).ravel()
    return np.linalg.lstsq(matrix, rhs if controller.sampled else -rhs, rcond=1e-12)[0]


def saturate(command, limits: tuple[float, float] | None):
    """``command`` clipped to ``limits`` (lower, upper) with CasADi ``fmin``/``fmax``; unchanged without limits."""
    if limits is None:
        return command
    lower, upper = limits
    return ca.fmin(ca.fmax(command, lower), upper)


def linearized_law(x: ca.SX, s: ca.SX, rate, command, signals, state_names, sample_time: float | None):
    """The linear controller ``(rate or next state, command)`` of a law in ``(x, s)``, as a named StateSpace."""
    jacobians = ca.Function("linear_law", [x, s], [ca.jacobian(rate, x), ca.jacobian(rate, s),
                                                   ca.jacobian(command, x), ca.jacobian(command, s)])
    n, m = x.shape[0], s.shape[0]
    a, b, c, d = (np.asarray(matrix, dtype=float) for matrix in jacobians(np.zeros(n), np.zeros(m)))
    return control.ss(a.reshape(n, n), b.reshape(n, m), c.reshape(1, n), d.reshape(1, m), dt=sample_time or 0,
                      inputs=list(signals), outputs=["current"], states=list(state_names) or None)
