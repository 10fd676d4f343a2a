"""Monte Carlo over any servo parameter: distributions, their design-file form, and the rank sensitivities."""

import math
import tomllib
from pathlib import Path

import numpy as np
import pytest

from workbench.design import parse_design
from workbench.errors import DesignFileError, ParameterError
from workbench.plants import Fluid
from workbench.run import run_design
from workbench.tuning.distributions import TRUNCATION, Distribution, with_values

PRESSURE = Path(__file__).parents[2] / "designs" / "rydberg_appendix1_pressure_feedback.toml"


@pytest.mark.parametrize("spread, low, high", [
    (Distribution("load.mass", "uniform", (800.0, 1000.0)), 800.0, 1000.0),
    (Distribution("load.mass", "normal", (900.0, 50.0)), 900.0 - TRUNCATION * 50.0, 900.0 + TRUNCATION * 50.0),
    (Distribution("valve.centre_leakage", "log_normal", (1e-11, 2.0)), 0.0, math.inf),
    (Distribution("actuator.line_volume", "choice", (0.0, 2e-4, 5e-4)), 0.0, 5e-4),
])
def test_draws_stay_in_their_support_and_follow_their_law(spread, low, high):
    draws = np.array([spread.draw(np.random.default_rng(k)) for k in range(2000)])
    assert np.all((low <= draws) & (draws <= high))
    if spread.kind == "normal":
        assert draws.mean() == pytest.approx(900.0, abs=5.0) and draws.std() == pytest.approx(50.0, rel=0.08)
    if spread.kind == "log_normal":  # median 1e-11, log-standard deviation ln 2
        assert np.median(draws) == pytest.approx(1e-11, rel=0.08)
        assert np.log(draws).std() == pytest.approx(math.log(2.0), rel=0.08)
    if spread.kind == "choice":
        assert set(draws) == {0.0, 2e-4, 5e-4}


@pytest.mark.parametrize("kind, values", [("normal", (100.0, 30.0)), ("uniform", (2.0, 1.0)),
                                          ("log_normal", (1e-11, 0.5)), ("gamma", (1.0, 2.0)), ("choice", ())])
def test_impossible_spreads_are_refused(kind, values):
    with pytest.raises(ParameterError):
        Distribution("load.mass", kind, values)


def test_a_path_sets_a_nested_parameter_and_a_wrong_one_is_named():
    assert with_values(Fluid(bulk_modulus=1e9), {"bulk_modulus": 1.4e9}).bulk_modulus == 1.4e9
    with pytest.raises(ParameterError, match="fluid.bulk_modulus"):
        with_values(Fluid(bulk_modulus=1e9), {"bulk": 1.0})


def _study(extra: str) -> dict:
    data = tomllib.loads(PRESSURE.read_text(encoding="utf-8") + "\n[monte_carlo]\ndraws = 24\nrequired_pass_rate = 0.5\n"
                         + extra)
    return data


SPREADS = '''
[monte_carlo.parameters]
"load.mass" = { distribution = "normal", mean = "900 kg", std = "60 kg" }
"valve.centre_leakage" = { distribution = "log_normal", median = "0.6e-11 m^5/(N*s)", factor = 1.5 }
"actuator.line_volume" = { distribution = "choice", values = ["0 cm^3", "200 cm^3", "500 cm^3"] }
'''


def test_spreads_are_read_in_the_parameters_units():
    settings = parse_design(_study(SPREADS)).monte_carlo
    spreads = {d.path: d for d in settings.distributions}
    assert spreads["load.mass"].values == (900.0, 60.0)
    assert spreads["valve.centre_leakage"].values == pytest.approx((0.6e-11, 1.5))
    assert spreads["actuator.line_volume"].values == pytest.approx((0.0, 2e-4, 5e-4))


@pytest.mark.parametrize("extra, message", [
    ('[monte_carlo.parameters]\n"fluid.viscosity_x" = { distribution = "uniform", range = [1, 2] }\n',
     "monte_carlo.parameters.fluid.viscosity_x: names no numeric parameter"),
    ('mass = ["800 kg", "1000 kg"]\n[monte_carlo.parameters]\n"load.mass" = { distribution = "uniform", '
     'range = ["800 kg", "900 kg"] }\n', "is also given as a range above"),
    ('[monte_carlo.parameters]\n"load.mass" = { distribution = "normal", mean = "900 kg", std = "300 kg" }\n',
     "mean > 4·std"),
    ('[monte_carlo.parameters]\n"load.mass" = { distribution = "uniform", range = ["800 kgg", "900 kg"] }\n',
     "monte_carlo.parameters.load.mass.range"),
])
def test_bad_spreads_are_refused_by_key(extra, message):
    with pytest.raises(DesignFileError, match=message):
        parse_design(_study(extra))


def test_the_study_ranks_what_each_verdict_depends_on():
    """On the pressure-feedback design with its book gains: the static stiffness S = K_v·A_p²/K_ce falls as the
    leakage K_c0 rises (its normalized value rises: ρ ≈ +1), and more line volume (lower ωh) brings the gain
    margin nearer its limit (ρ > 0)."""
    design = parse_design(_study(SPREADS))
    study = run_design(design, tune=False, advice=False)["monte_carlo"]
    sensitivity = study["sensitivity"]
    assert sensitivity["static_stiffness"]["valve.centre_leakage"] > 0.9
    assert sensitivity["gain_margin"]["actuator.line_volume"] > 0.3
    assert "closed_loop_stable" not in sensitivity  # stable in every draw: nothing to rank
    assert set(study["worst_draw"]["parameters"]) == {"load.mass", "valve.centre_leakage", "actuator.line_volume"}
