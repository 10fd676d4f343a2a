"""Picking the hydraulic mode out of a set of poles."""

from __future__ import annotations

import math

import numpy as np


def pole_pair_near(poles: np.ndarray, frequency: float) -> tuple[float, float]:
    """Natural frequency and damping ratio of the pole pair whose natural frequency is nearest ``frequency``.

    Candidate pairs are complex-conjugate pairs and pairs of real poles (an overdamped mode);
    poles at the origin are ignored. For a pair λ1, λ2: ``ω = √(λ1·λ2)``, ``ζ = −(λ1 + λ2)/(2ω)``.

    Raises
    ------
    ValueError
        If fewer than two non-zero poles exist.
    """
    poles = np.asarray(poles, dtype=complex)
    poles = poles[np.abs(poles) > 1e-9 * frequency]
    pairs = [(a, b) for k, a in enumerate(poles) for b in poles[k + 1:]
             if (a.imag != 0 and np.isclose(a, np.conj(b))) or (a.imag == 0 and b.imag == 0)]
    if not pairs:
        raise ValueError("no pole pair to identify a resonance")
    a, b = min(pairs, key=lambda ab: abs(math.log(math.sqrt(abs(ab[0] * ab[1])) / frequency)))
    omega = math.sqrt(abs((a * b).real))
    return omega, float(-(a + b).real / (2 * omega))
