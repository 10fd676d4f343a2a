"""JSON-safe values: non-finite floats travel as the strings "inf", "-inf", "nan" (JSON has no infinity)."""

from __future__ import annotations

import math

import numpy as np

NON_FINITE = ("inf", "-inf", "nan")


def finite_json(value):
    """``value`` with non-finite floats as strings and numpy scalars and arrays as Python numbers and lists."""
    if isinstance(value, (float, np.floating)):
        value = float(value)
        return value if math.isfinite(value) else str(value)
    if isinstance(value, np.integer):
        return int(value)
    if isinstance(value, np.bool_):
        return bool(value)
    if isinstance(value, dict):
        return {str(k): finite_json(v) for k, v in value.items()}
    if isinstance(value, (list, tuple, np.ndarray)):
        return [finite_json(v) for v in value]
    return value


def restore_json(value):
    """The inverse of :func:`finite_json` for the non-finite strings."""
    if isinstance(value, str) and value in NON_FINITE:
        return float(value)
    if isinstance(value, dict):
        return {k: restore_json(v) for k, v in value.items()}
    if isinstance(value, list):
        return [restore_json(v) for v in value]
    return value
