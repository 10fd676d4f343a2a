"""Derivative-free tuning of MPC weights and horizon on the nonlinear closed loop (workbench.tuning.simulation_search)."""

import pytest

from workbench.analysis import comparison as study
from workbench.analysis.references import Constant, Step
from workbench.controllers import LinearMPC, MPCLimits, MPCSettings, MPCWeights
from workbench.errors import ParameterError
from workbench.tuning.simulation_search import SimulationSearch

STEP = study.Case("step", "50 mm step", Step(0.05, initial=0.5), Constant(0.0), 0.4)
SINE = study.sine_case(0.5, 0.01, 2.0, 0.6)  # 10 mm at 2 Hz, metrics after 0.25 s


def mpc_builder(servo):
    point = servo.operating_point(position=0.5)

    def build(values):
        settings = MPCSettings(sample_time=4e-3, horizon=values["horizon"],
                               weights=MPCWeights(position=values["position"], current=0.1,
                                                  current_rate=values["current_rate"]),
                               limits=MPCLimits(pressure=(1e6, 20e6)))
        return study.stepped("mpc", "LinearMPC", lambda: LinearMPC(servo, point, settings), values)
    return build


def test_search_improves_poor_mpc_weights_and_picks_a_horizon(appendix1_servo):
    """From position weight 1 and current-rate weight 100 (sluggish), the certified RMS error on a 10 mm, 2 Hz
    sine falls at least threefold (measured 7.8× with a 0.75 s sine and 25 evaluations per horizon), within the
    current and pressure limits."""
    search = SimulationSearch(appendix1_servo, mpc_builder(appendix1_servo),
                              bounds={"position": (0.1, 1e4), "current_rate": (1e-3, 1e3)}, cases=(SINE,),
                              choices=("horizon", (10, 20)), max_evaluations=20)
    poor = search._score({"position": 1.0, "current_rate": 100.0, "horizon": 10})[1][0]
    result = search.tune({"position": 1.0, "current_rate": 100.0})
    assert result.feasible and result.values["horizon"] in (10, 20)
    assert result.outcomes[0].rms_error < poor.rms_error / 3
    assert result.outcomes[0].peak_current <= appendix1_servo.valve.rated_current + 1e-9


@pytest.mark.parametrize("arguments, message", [
    ({"bounds": {}}, "at least one parameter"),
    ({"bounds": {"position": (10.0, 1.0)}}, "lower < upper"),
    ({"cases": ()}, "at least one case"),
    ({"choices": ("horizon", (0, 10))}, "positive integers"),
])
def test_bad_search_settings_are_refused(appendix1_servo, arguments, message):
    settings = {"bounds": {"position": (0.1, 1e4)}, "cases": (STEP,), **arguments}
    with pytest.raises(ParameterError, match=message):
        SimulationSearch(appendix1_servo, mpc_builder(appendix1_servo), **settings)
