"""Smooth stand-ins for the non-smooth functions of hydraulics.

Every function here works on plain floats and on CasADi symbols (it uses only arithmetic and
``casadi`` elementary functions, which return floats for float input), so a model written with
them has one source for simulation and for automatic differentiation. Each states its
regularisation; away from the kink the error is below the stated bound.
"""

from __future__ import annotations

import casadi as ca


def signed_sqrt(x, width: float):
    """``sign(x)·sqrt(|x|)``, smoothed: ``x / (x² + width²)^(1/4)``.

    The relative error is below ``width² / (4 x²)`` for ``|x| > width``; the slope at 0 is
    ``1/sqrt(width)`` instead of infinite. Used for orifice flow ``q ∝ sign(Δp)·√|Δp|``
    (Rydberg eq. 3-1) with ``width`` a pressure in Pa.
    """
    return x / (x * x + width * width) ** 0.25


def step(x, width: float):
    """Smooth unit step ``(1 + tanh(x/width)) / 2``; equals 1/2 at 0, within 2e-9 of the step for ``|x| > 10·width``."""
    return 0.5 * (1.0 + ca.tanh(x / width))


def ramp(x, width: float):
    """Smooth ``max(x, 0)``: ``(x + sqrt(x² + width²)) / 2``; error below ``width² / (4|x|)`` for ``|x| > width``."""
    return 0.5 * (x + (x * x + width * width) ** 0.5)


def clip(x, limit: float, width: float):
    """Smooth symmetric saturation ``min(max(x, -limit), limit)`` built from two :func:`ramp` corners."""
    return x - ramp(x - limit, width) + ramp(-x - limit, width)


def sign(x, width: float):
    """Smooth ``sign(x) = tanh(x/width)``; used for Coulomb friction with ``width`` a velocity."""
    return ca.tanh(x / width)


def magnitude(x, width: float):
    """Smooth ``|x| = √(x² + width²)`` (≥ width, exact for ``|x| ≫ width``); used for speeds in friction laws."""
    return (x * x + width**2) ** 0.5
