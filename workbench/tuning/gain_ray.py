"""A start point on the ray of the loop gains: the largest common factor the margin specs allow.

When every tunable parameter enters the loop as a gain (``L(k·p) = k·L(p)``: PID gains,
feedback gains), scaling them by one factor ``k`` scales the open loop, and the margins of
``k·L`` follow from one frequency response of ``L``. Moving the start to the largest ``k``
the gain- and phase-margin limits allow is the loop-shaping rule "raise the gain until the
margins bind", done exactly on the sampled response; the optimiser then shapes the loop from
there instead of walking its crossovers up by a factor two per certificate-driven round. The
start is only a start: every verdict still comes from the certificate of the final design.
"""

from __future__ import annotations

import math

import casadi as ca
import control
import numpy as np

from workbench.analysis.frequency import gain_margin, sampled_response

#: the factor stays this far inside the margin limit, so the first solve starts strictly feasible
BACK_OFF = 0.98


def margin_limited_factor(loop: control.StateSpace, gain_margin_db: float | None,
                          phase_margin_deg: float | None) -> float:
    """Largest ``k`` for which ``k·L`` keeps the gain margin ≥ ``gain_margin_db`` and the phase margin
    ≥ ``phase_margin_deg`` (``None``: no such limit), from the sampled response of ``L``.

    A grid point ω_i is a gain crossover of ``k·L`` at ``k = 1/|L(jω_i)|``; where its phase margin
    ``180° − |∠L(jω_i)|`` is below the limit, that ``k`` must not be reached, so the bound is the
    smallest such ``1/|L|``. The gain margin scales exactly: ``k ≤ 10^((A_m − limit)/20)`` with A_m the
    upward margin (raising k only widens a gain-reduction margin). A sampled loop's response is taken up
    to π/Ts, where its grid ends, so a crossover at the Nyquist frequency bounds k like any other.

    Examples
    --------
    >>> loop = control.ss(control.tf([100.0], [1.0, 10.0, 0.0]))  # 100/(s(s + 10)): crossover at 7.86 rad/s
    >>> round(margin_limited_factor(loop, None, 45.0), 2)           # k·100/(s(s + 10)) has φm = 45° at ω = 10
    1.41
    """
    factor = math.inf
    if gain_margin_db is not None:
        factor = 10 ** ((gain_margin(loop).value_db - gain_margin_db) / 20)  # inf without a phase crossover
    if phase_margin_deg is not None:
        _, response = sampled_response(loop)
        magnitude = np.abs(response)
        # the larger neighbour of each grid point bounds |L| between grid points: conservative by one step
        padded = np.pad(magnitude, 1, mode="edge")
        envelope = np.maximum(magnitude, np.maximum(padded[:-2], padded[2:]))
        short = (180.0 - np.abs(np.degrees(np.angle(response))) < phase_margin_deg) & (magnitude > 0)
        if np.any(short):
            factor = min(factor, float(np.min(1.0 / envelope[short])))
    return factor


def scales_linearly(loop, parameters: ca.SX, values: np.ndarray, tunable: list[int], omega: np.ndarray) -> bool:
    """True if doubling the ``tunable`` parameters doubles the symbolic loop's ``L(jω)`` at ``omega``."""
    real, imag = loop.open_loop_response(omega)
    response = ca.Function("loop", [parameters], [ca.vertcat(real, imag)])
    doubled = np.array(values, dtype=float)
    doubled[tunable] *= 2.0
    base, twice = (np.asarray(response(v), dtype=float).ravel() for v in (values, doubled))
    return bool(np.allclose(twice, 2.0 * base, rtol=1e-9, atol=1e-12 * np.max(np.abs(base), initial=1.0)))
