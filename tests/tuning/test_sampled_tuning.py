"""A sampled controller is tuned on the sampled loop: the symbolic loop, the gain ray and the certificate see
one discrete loop (ZOH plant, the controller's sampled law, z = e^{jωTs} up to π/Ts).

Appendix 1 (rydberg_ch8-9_appendix.md §3) with the P controller sampled at Ts = 0.1 s: the sampled loop's
phase crossover is at the Nyquist frequency, so the 6 dB margin allows a smaller gain than the continuous
design's K_sa = 0.0463 A/V.
"""

import dataclasses
import json
import math
from pathlib import Path

import casadi as ca
import control
import numpy as np
import pytest

from workbench.analysis import analyse_plant_loop
from workbench.analysis.frequency import evaluate, gain_margin
from workbench.cli import main
from workbench.controllers import PID, PressureFeedback, ServoController
from workbench.plants import (
    FirstOrderValve,
    Fluid,
    FourWayValve,
    MassLoad,
    SymmetricCylinder,
    ValveControlledServo,
)
from workbench.specs import GainMarginSpec, StaticStiffnessSpec
from workbench.tuning import CasadiTuner, Scenario, TuningProblem
from workbench.tuning.gain_ray import margin_limited_factor
from workbench.tuning.symbolic_loop import symbolic_loop

ROOT = Path(__file__).parents[2]
TS = 0.1
P_ONLY = ServoController(pid=PID(kp=0.2, bounds={"kp": (0.01, 10.0)}))


def appendix1(centre_leakage=1.2e-11, dynamics=None):
    """The Appendix-1 servo as sized (§3.0); optionally the low-leakage valve and a valve lag (slide c3)."""
    valve = FourWayValve(rated_flow=0.0015, rated_current=0.05, centre_leakage=centre_leakage)
    if dynamics is not None:
        valve = dataclasses.replace(valve, dynamics=dynamics)
    return ValveControlledServo(valve=valve, actuator=SymmetricCylinder(piston_area=0.002, stroke=1.0),
                                load=MassLoad(mass=900.0), fluid=Fluid(bulk_modulus=1.0e9), supply_pressure=21e6,
                                transducer_gain=10.0)

#: the tuner backs off the limit by its initial normalized margin (1e-6) and stops within IPOPT's tolerance, dB
ON_THE_LIMIT_DB = 1e-3


def with_sample_time(design: Path, sample_time: str, folder: Path) -> Path:
    """A copy of a design file with ``[controller] sample_time`` set."""
    text = design.read_text().replace("[controller.pid]", f'[controller]\nsample_time = "{sample_time}"\n\n'
                                                          "[controller.pid]", 1)
    path = folder / design.name
    path.write_text(text)
    return path


def appendix1_problem(controller):
    return TuningProblem(controller=controller, scenarios=(Scenario.at(appendix1(), 0.5),),
                         specs=(GainMarginSpec(limit=6.0), StaticStiffnessSpec(limit=5e6, hard=False)))


@pytest.fixture(scope="module")
def sampled_design():
    return CasadiTuner().tune(appendix1_problem(dataclasses.replace(P_ONLY, sample_time=TS)))


def test_sampled_p_gain_meets_the_sampled_margin_exactly(sampled_design):
    """Certified on the sampled loop: GM = 6 dB (on the limit) at ω = π/Ts, and kp below the continuous design's."""
    continuous = CasadiTuner().tune(appendix1_problem(P_ONLY))
    margin = sampled_design.worst("gain_margin")
    assert sampled_design.success
    assert 6.0 <= margin.value <= 6.0 + ON_THE_LIMIT_DB
    assert sampled_design.values["pid.kp"] < continuous.values["pid.kp"]
    assert "gain_margin @ x = 0.5 m" in sampled_design.active_constraints


def test_sampled_design_is_at_its_critical_gain_over_two(sampled_design):
    """The independent discrete analysis: L(−1) = −10^(−6/20) (the crossover at z = −1), and at kp·10^(GM/20)
    the closed loop has a pole on the unit circle."""
    servo = appendix1()
    plant = servo.linearize(servo.operating_point(position=0.5))
    controller = dataclasses.replace(P_ONLY, sample_time=TS).with_values(sampled_design.values)
    analysis = analyse_plant_loop(plant, controller)
    assert analysis.gain_margin.frequency == math.pi / TS
    assert complex(control.evalfr(analysis.loop.open_loop, -1.0)).real == pytest.approx(-10 ** (-6 / 20), rel=1e-3)
    critical = controller.with_values({"pid.kp": controller.pid.kp * analysis.gain_margin.value})
    poles = analyse_plant_loop(plant, critical).loop.system.poles()
    assert np.max(np.abs(poles)) == pytest.approx(1.0, abs=1e-9)


def test_gain_ray_on_a_sampled_loop_lands_on_the_nyquist_margin():
    """The margin-limited factor of the sampled P loop gives 6 dB exactly at z = −1."""
    servo = appendix1()
    plant = servo.linearize(servo.operating_point(position=0.5))
    loop = analyse_plant_loop(plant, dataclasses.replace(P_ONLY, sample_time=TS)).loop.open_loop
    factor = margin_limited_factor(loop, 6.0, None)
    scaled = gain_margin(factor * loop)
    assert scaled.value_db == pytest.approx(6.0, abs=1e-9) and scaled.frequency == math.pi / TS


SAMPLED_PID = ServoController(pid=PID(kp=0.4, ki=0.5, kd=0.002, derivative_filter_time=0.002),
                             feedbacks=(PressureFeedback(gain=3e-10, high_pass_time=0.05),), sample_time=2e-3)


@pytest.fixture(scope="module")
def discrete_loops():
    """The symbolic loop and the certified analysis of a sampled PID with dynamic pressure feedback."""
    servo = appendix1(0.6e-11, FirstOrderValve(bandwidth=200.0))
    plant = servo.linearize(servo.operating_point(position=0.5))
    p = ca.SX.sym("p", len(SAMPLED_PID.parameters))
    return symbolic_loop(plant, SAMPLED_PID, p, SAMPLED_PID.parameter_vector), p, analyse_plant_loop(plant, SAMPLED_PID)


def numeric(expression, p):
    value = ca.Function("f", [p], [ca.vertcat(*expression) if isinstance(expression, tuple) else expression])
    return np.asarray(value(SAMPLED_PID.parameter_vector)).ravel()


OMEGA = np.array([0.3, 3.0, 30.0, 300.0, math.pi / 2e-3])  # rad/s, the last one the Nyquist frequency


def test_symbolic_loop_is_the_certified_discrete_loop(discrete_loops):
    """L, T and the compliance at z = e^{jωTs} (numeric ω and a symbolic ω) equal the exact analysis (1e-12 relative)."""
    loop, p, analysis = discrete_loops
    for response, exact in ((loop.open_loop_response, analysis.loop.open_loop),
                            (loop.tracking_response, analysis.loop.channel("position", "reference")),
                            (loop.compliance_response, analysis.loop.channel("position", "load_force"))):
        values = evaluate(exact, OMEGA)
        scale = np.max(np.abs(values))
        real, imag = numeric(response(OMEGA), p).reshape(2, -1)
        assert np.max(np.abs(real + 1j * imag - values)) <= 1e-12 * scale
    omega = ca.SX.sym("omega")
    at = ca.Function("at", [p, omega], [ca.vertcat(*loop.open_loop_response(omega))])
    symbolic = np.array([np.asarray(at(SAMPLED_PID.parameter_vector, w)).ravel() for w in OMEGA])
    values = evaluate(analysis.loop.open_loop, OMEGA)
    assert np.max(np.abs(symbolic[:, 0] + 1j * symbolic[:, 1] - values)) <= 1e-12 * np.max(np.abs(values))


def test_symbolic_static_compliance_is_at_z_equal_one(discrete_loops):
    """Integral action: the DC compliance at z = 1 is zero, and equals python-control's dcgain of the channel."""
    loop, p, analysis = discrete_loops
    dc = control.dcgain(analysis.loop.channel("position", "load_force"))
    assert numeric(loop.static_compliance(), p)[0] == pytest.approx(dc, abs=1e-15)


def test_symbolic_step_rollout_runs_in_sample_steps(discrete_loops):
    """One position per sample, equal to python-control's discrete step response (1e-12)."""
    loop, p, analysis = discrete_loops
    positions = numeric(ca.vertcat(*loop.step_rollout(1.0, 0.2, 400)), p)
    assert positions.size == 100
    steps = control.step_response(analysis.loop.channel("position", "reference"), T=np.arange(101) * 2e-3).outputs
    assert np.max(np.abs(positions - steps[1:])) <= 1e-12


def test_symbolic_step_error_energy_is_the_sampled_ise(discrete_loops):
    """Discrete Parseval up to π/Ts equals Ts·Σ e[k]² of the simulated unit step (0.1 %)."""
    loop, p, analysis = discrete_loops
    energy = numeric(loop.step_error_energy(np.logspace(-3, 5, 2000)), p)[0]
    errors = 1.0 - control.step_response(analysis.loop.channel("position", "reference"),
                                         T=np.arange(20000) * 2e-3).outputs
    assert energy == pytest.approx(2e-3 * np.sum(errors**2), rel=1e-3)


def test_cli_tunes_the_sampled_appendix1_design_on_the_sampled_loop(tmp_path):
    """`workbench tune` of the Appendix-1 file with Ts = 0.1 s: GM on the 6 dB limit at π/Ts (not inf),
    kp below the book's 0.462 A/m; the stiffness still fails (exit 1), as for the continuous design."""
    design = with_sample_time(ROOT / "designs" / "rydberg_appendix1.toml", "0.1 s", tmp_path)
    code = main(["tune", str(design), "-o", str(tmp_path / "out"), "--quiet"])
    results = json.loads((tmp_path / "out" / "results.json").read_text())
    assert code == 1
    loop = results["loop"]
    assert 6.0 <= loop["gain_margin_db"] <= 6.0 + ON_THE_LIMIT_DB
    assert loop["gain_margin_frequency_rad_s"] == pytest.approx(math.pi / TS, rel=1e-12)
    kp = next(p["value"] for p in results["controller"]["parameters"] if p["name"] == "pid.kp")
    assert kp < 0.462
    margin = next(s for s in results["specs"] if s["kind"] == "gain_margin")
    assert margin["passed"]


def test_cli_tunes_and_certifies_the_sampled_pressure_feedback_design(tmp_path):
    """The low-leakage valve with dynamic pressure feedback, sampled at 2 ms: every hard spec certified (exit 0)."""
    design = with_sample_time(ROOT / "designs" / "rydberg_appendix1_pressure_feedback.toml", "2 ms", tmp_path)
    code = main(["tune", str(design), "-o", str(tmp_path / "out"), "--quiet"])
    results = json.loads((tmp_path / "out" / "results.json").read_text())
    assert code == 0 and results["passed"]
    assert results["controller"]["structure"]["sample_time"] == 2e-3
    assert all(spec["passed"] for spec in results["specs"])
    assert min(s["value"] for s in results["specs"] if s["kind"] == "gain_margin") >= 6.0
