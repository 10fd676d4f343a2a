"""Shared fixtures of the example tests: each test module names its script in ``EXAMPLE``."""

import pytest

from workbench.reproduction import load_example


@pytest.fixture(scope="module")
def example(request):
    """The module's example script, imported."""
    return load_example(request.module.EXAMPLE)


@pytest.fixture(scope="module")
def rows(example):
    """The script's published-vs-computed rows, by quantity (from the same import as ``example``)."""
    return {row["quantity"]: row for row in (comparison.row() for comparison in example.comparisons())}


@pytest.fixture(scope="module")
def failing(rows):
    """The quantities of the rows that do not reproduce."""
    return {quantity for quantity, row in rows.items() if not row["ok"]}
