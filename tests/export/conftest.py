"""Fixtures of the export tests."""

import pytest
from export_harness import PRESSURE_FEEDBACK, results_of


@pytest.fixture(scope="session")
def pressure_feedback_results() -> dict:
    """The tuned Appendix-1 pressure-feedback design (continuous), as results.json holds it."""
    return results_of(PRESSURE_FEEDBACK, tune=True)
