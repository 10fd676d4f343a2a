"""[comparison] in a design file: the nonlinear controllers against the tuned design on the same plant."""

import copy
import tomllib
from pathlib import Path

import pytest

from workbench.comparison_run import DESIGN_LABEL, run_comparison
from workbench.design import parse_design
from workbench.errors import DesignFileError

SOURCE = Path(__file__).parents[2] / "designs" / "rydberg_appendix1_acceleration_feedback.toml"
DATA = tomllib.loads(SOURCE.read_text(encoding="utf-8"))


def with_comparison(**changes) -> dict:
    data = copy.deepcopy(DATA)
    data["comparison"].update(changes)
    return data


def test_the_shipped_comparison_parses_in_si():
    settings = parse_design(DATA, "x.toml").comparison
    assert settings.sine == pytest.approx((0.05, 1.0, 2.0))            # "50 mm", "1 Hz", "2 s"
    assert settings.load_step == pytest.approx((5e3, 0.2, 1.0))
    assert settings.model_errors == ((1.3, 1.3), (1.3, 0.7), (0.7, 1.3), (0.7, 0.7))
    bsmc, mpc, nmpc = settings.controllers
    assert bsmc.kind == "backstepping_sliding_mode" and bsmc.values["k3"] == 200.0
    assert mpc.values["pressure_limits"] == (1e6, 20e6) and mpc.values["horizon"] == 20 and mpc.values["preview"]
    assert nmpc.values["sample_time"] == 5e-3 and nmpc.values["substeps"] == 4


@pytest.mark.parametrize("changes, message", [
    ({"sine": {"amplitude": "50 mm", "frequency": "1 Hz"}}, "comparison.sine.duration: is required"),
    ({"sine": {"amplitude": "-5 mm", "frequency": "1 Hz", "duration": "1 s"}}, "comparison.sine.amplitude: must be > 0"),
    ({"sine": {"amplitude": "5 kg", "frequency": "1 Hz", "duration": "1 s"}}, "comparison.sine.amplitude"),
    ({"controllers": [{"kind": "fuzzy_logic"}]}, "comparison.controllers[0].kind"),
    ({"model_errors": [[1.3]]}, "comparison.model_errors: must be a list of"),
    ({"model_errors": [[1.3, -0.7]]}, "comparison.model_errors"),
    ({"controllers": [{"kind": "linear_mpc", "horizon": 0}]}, "comparison.controllers[0].horizon"),
    ({"controllers": [{"kind": "linear_mpc", "name": "a"}, {"kind": "linear_mpc", "name": "a"}]}, "distinct"),
    ({"controllers": [{"kind": "backstepping_sliding_mode", "k1": "1 1/s", "gain": 2}]},
     "unknown key 'comparison.controllers[0].gain'"),
])
def test_a_malformed_comparison_names_the_key(changes, message):
    with pytest.raises(DesignFileError) as caught:
        parse_design(with_comparison(**changes), "bad.toml")
    assert str(caught.value).startswith("bad.toml: ") and message.replace("\\", "") in str(caught.value)


def test_a_comparison_needs_a_case():
    data = copy.deepcopy(DATA)
    data["comparison"] = {"controllers": []}
    with pytest.raises(DesignFileError, match="give at least one case"):
        parse_design(data, "bad.toml")


@pytest.mark.parametrize("controller, message", [
    ({"kind": "backstepping_sliding_mode", "k1": "-1 1/s", "k2": "1 1/s", "k3": "1 1/s",
      "switching_gain": "0 N/s", "boundary_layer": "1 N"}, "k1"),
    ({"kind": "linear_mpc", "pressure_limits": ["20 MPa", "1 MPa"]}, "pressure"),
    ({"kind": "nonlinear_mpc", "sample_time": "-5 ms"}, "sample_time"),
])
def test_a_controller_that_rejects_its_settings_names_the_file_and_the_entry(controller, message):
    design = parse_design(with_comparison(controllers=[controller]), "bad.toml")
    point = design.scenarios()[0].point
    with pytest.raises(DesignFileError) as caught:
        run_comparison(design, design.controller, point)
    text = str(caught.value)
    assert text.startswith("bad.toml: comparison.controllers[0]") and message in text


def test_the_backstepping_law_beats_the_design_and_mpc_keeps_its_limits():
    """Shipped comparison (without the slower nonlinear MPC) with the design's starting gains (kp 0.2 A/m):
    BSMC tracks the sine and the trapezoid over 10× better in RMS; the MPC's current stays within ±50 mA and
    its pressures inside (0, ps)."""
    design = parse_design(with_comparison(controllers=DATA["comparison"]["controllers"][:2]), "x.toml")
    comparison = run_comparison(design, design.controller, design.scenarios()[0].point)
    for case in (c.name for c in comparison.cases if c.name != "load_step"):  # with the ±30 % plants
        assert comparison.ratio(DESIGN_LABEL, "backstepping sliding mode", case) > 10
    for outcome in (o for o in comparison.outcomes if o.contender == "linear MPC (active-set QP, reference preview)"):
        assert outcome.peak_current <= 0.05 + 1e-9
        assert 0 < outcome.pressure_range[0] and outcome.pressure_range[1] < 21e6
    assert comparison.margins["linear MPC (active-set QP, reference preview)"] is None
    assert comparison.margins["backstepping sliding mode"]["stable"]
