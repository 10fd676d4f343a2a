"""Conformance checks every plant must pass (the library's ``parametrize_with_checks``)."""

from __future__ import annotations

import numpy as np

from workbench.plants.base import OperatingPoint, Plant


def finite_difference_jacobians(plant: Plant, point: OperatingPoint, relative_step: float = 1e-6):
    """Central-difference ``[A B]`` and ``[C D]`` of the compiled model at ``point``.

    Each state and input is perturbed by ``relative_step`` times its typical magnitude
    (``state_scale``, ``input_scale``), so badly scaled states (pressures ~1e7 Pa, positions
    ~1e-2 m) get steps of the right size.
    """
    base = np.concatenate([point.state, point.input])
    scale = np.concatenate([plant.state_scale, plant.input_scale])
    n = len(point.state)
    blocks = []
    for function in (plant.derivatives, plant.outputs):
        columns = []
        for k in range(base.size):
            step = relative_step * scale[k]
            up, down = base.copy(), base.copy()
            up[k] += step
            down[k] -= step
            columns.append((function(up[:n], up[n:]) - function(down[:n], down[n:])) / (2 * step))
        blocks.append(np.column_stack(columns))
    return blocks[0], blocks[1]


def assert_exact_jacobian_matches_finite_differences(plant: Plant, point: OperatingPoint, rtol: float = 1e-6) -> None:
    """Raise AssertionError unless the exact (AD) Jacobians equal central differences to ``rtol`` (scaled).

    The comparison is on Jacobians scaled by the state and input magnitudes, with an absolute
    floor of ``rtol`` times the largest scaled entry.
    """
    a, b, c, d = plant.jacobians(point)
    scale = np.concatenate([plant.state_scale, plant.input_scale])
    for exact, approximate in zip((np.hstack([a, b]), np.hstack([c, d])), finite_difference_jacobians(plant, point)):
        scaled = exact * scale
        np.testing.assert_allclose(scaled, approximate * scale, rtol=rtol, atol=rtol * np.abs(scaled).max())
