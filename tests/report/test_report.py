"""HTML report: content, escaping, self-containment, figures, atomic writing and a headless-browser render.

The example results follow the Rydberg Appendix-1 design (rydberg_ch8-9_appendix.md): ωh = 94.3 rad/s,
δh = 0.127, K_v = 12 1/s, so the loop L(s) = K_v / (s·(s²/ωh² + 2δh·s/ωh + 1)) has A_m = 6.0 dB at
ω180 = ωh, and the static stiffness K_v·A_p²/K_ce = 4.0e6 N/m fails a 5e6 N/m requirement.
"""

import copy
import json
import os
import re
import shutil
import subprocess
from html.parser import HTMLParser

import numpy as np
import pytest
from scipy import signal

from workbench.errors import WorkbenchError
from workbench.report import render_html, write_report
from workbench.report.figures import (
    bode_figure,
    figure_svg,
    nyquist_figure,
    report_figures,
    step_figure,
    stiffness_figure,
)

OMEGA_H, DELTA_H, K_V = 94.3, 0.127, 12.0
PISTON_AREA, K_CE, BULK_MODULUS, VOLUME = 0.002, 1.2e-11, 1.0e9, 0.002
SECTION_TITLES = ("Requirements", "Plant", "Sizing derivation", "Controller", "Loop measures", "Figures",
                  "Scenarios", "Monte Carlo", "Published vs computed", "Tuning and solver log", "Provenance")
MALICIOUS = "<script>alert(1)</script>"


def loop_response(omega, k_v=K_V):
    """L(jω) of the Appendix-1 proportional loop."""
    s = 1j * omega
    return k_v / (s * (s**2 / OMEGA_H**2 + 2 * DELTA_H * s / OMEGA_H + 1))


def gain_margin_db(k_v):
    """A_m = −20·log10|L(jωh)|: the phase is −180° at ωh."""
    return -20 * float(np.log10(abs(loop_response(OMEGA_H, k_v))))


def bode_arrays(omega, k_v=K_V):
    response = loop_response(omega, k_v)
    return {"omega_rad_s": omega.tolist(), "magnitude_db": (20 * np.log10(abs(response))).tolist(),
            "phase_deg": np.degrees(np.unwrap(np.angle(response))).tolist()}


def step_positions(time, k_v):
    """Closed-loop step of 10 mm: T(s) = K_v·ωh² / (s³ + 2δhωh·s² + ωh²·s + K_v·ωh²)."""
    system = signal.lti([k_v * OMEGA_H**2], [1, 2 * DELTA_H * OMEGA_H, OMEGA_H**2, k_v * OMEGA_H**2])
    return 0.01 * signal.step(system, T=time)[1]


def build_results():
    omega = np.logspace(-1, 3, 400)
    response = loop_response(omega)
    crossover = float(np.interp(0.0, -20 * np.log10(abs(response)), omega))   # |L| falls through 1
    phase_margin = 180 + float(np.degrees(np.angle(loop_response(crossover))))
    gain_margin = gain_margin_db(K_V)                                          # 6.0 dB
    s = 1j * omega
    stiffness = (PISTON_AREA**2 / K_CE * abs(s * (s**2 / OMEGA_H**2 + 2 * DELTA_H * s / OMEGA_H + 1) + K_V)
                 / abs(1 + s * VOLUME / (4 * BULK_MODULUS * K_CE)))
    time = np.linspace(0.0, 1.0, 501)
    loop = {"K_v": K_V, "gain_margin_db": gain_margin, "gain_margin_frequency_rad_s": OMEGA_H,
            "phase_margin_deg": phase_margin, "phase_margin_frequency_rad_s": crossover, "bandwidth_rad_s": 15.2,
            "static_stiffness_N_per_m": 4.0e6, "stable": True}
    results = {
        "schema": "workbench.results/1",
        "design": {"name": "rydberg_appendix1", "title": "Rydberg Appendix 1 position servo",
                   "file": "designs/rydberg_appendix1.toml", "description": "Valve-controlled cylinder, 900 kg."},
        "plant": {
            "kind": "ValveControlledServo",
            "parameters": {"valve": {"rated_flow": 0.0015, "rated_current": 0.05, "centre_leakage": K_CE},
                           "actuator": {"piston_area": PISTON_AREA, "stroke": 1.0}, "load": {"mass": 900.0},
                           "fluid": {"bulk_modulus": BULK_MODULUS}, "supply_pressure": 21e6,
                           "transducer_gain": 10.0},
            "operating_point": {"position": 0.5, "load_force": 0.0},
            "characteristics": {"position": 0.5, "omega_h": OMEGA_H, "delta_h": DELTA_H, "K_h": 8.0e6,
                                "omega_h_spring": 94.28, "K_qi": 0.05196, "K_ce": K_CE, "K_pi": 4.33e9},
        },
        "sizing": [
            {"symbol": "A_p", "name": "piston area", "value": 0.002, "unit": "m^2",
             "formula": "A_p = F_L,max / p_L,max", "reference": "App. 1 a)", "note": ""},
            {"symbol": "omega_h,min", "name": "hydraulic resonance at mid-stroke", "value": 94.28, "unit": "rad/s",
             "formula": "ω_h = √(4·β_e·A_p² / (M_t·V_t))", "reference": "Rydberg eq. (4-21); App. 1 b3)",
             "note": ""},
            {"symbol": "K_c0", "name": "required null flow-pressure coefficient", "value": 1.197e-11,
             "unit": "m^5/(N*s)", "formula": "K_c0 = (K_v·10^(A_m/20) − B_p/M_t)·V_t/(4·β_e)",
             "reference": "Rydberg eq. (4-26b)", "note": "the book takes K_v = δ_hω_h and gets 1.2e-11"},
            {"symbol": "S_c", "name": "static closed-loop stiffness", "value": 4.009e6, "unit": "N/m",
             "formula": "S_c = K_v·A_p² / K_c0", "reference": "App. 1 c1), c2)", "note": ""},
        ],
        "controller": {"kind": "ServoController",
                       "structure": {"pid": {"form": "parallel", "derivative_on": "measurement"},
                                     "feedforward": [],
                                     "feedbacks": [{"kind": "PressureFeedback", "gain": 2e-10, "high_pass_time": 0.05}],
                                     "output_limits": [-0.05, 0.05]},
                       "parameters": [{"name": "kp", "value": 0.4619, "unit": "A/m", "tunable": True,
                                       "lower": 0.01, "upper": 10.0},
                                      {"name": "ki", "value": 0.0, "unit": "A/(m*s)", "tunable": False,
                                       "lower": None, "upper": None}]},
        "loop": loop,
        "specs": [
            {"kind": "gain_margin", "scenario": "nominal", "value": gain_margin, "limit": 6.0, "unit": "dB",
             "hard": True, "passed": True, "normalized": 0.9995},
            {"kind": "phase_margin", "scenario": "nominal", "value": phase_margin, "limit": 45.0, "unit": "deg",
             "hard": True, "passed": True, "normalized": 0.51},
            {"kind": "static_stiffness", "scenario": "nominal", "at": "static", "value": 4.0e6, "limit": 5.0e6,
             "unit": "N/m", "hard": True, "passed": False, "normalized": 1.25},
            {"kind": "overshoot", "scenario": "nominal", "value": 0.0, "limit": 0.05, "unit": "", "hard": False,
             "passed": True, "normalized": 0.0},
        ],
        "passed": False,
        "tuning": {"success": True, "iterations": 23, "wall_time_s": 1.84, "message": "Solve_Succeeded",
                   "objective": K_V, "active_constraints": ["gain_margin"], "conflicting": [], "retries": 1},
        "scenarios": [{"name": name, "position": position, "load_force": 0.0,
                       "loop": dict(loop, K_v=k_v, gain_margin_db=gain_margin_db(k_v))}
                      for name, position, k_v in (("end of stroke", 0.9, 11.0), ("mid-stroke", 0.5, K_V))],
        "monte_carlo": {"draws": 200, "passed": 183, "pass_rate": 0.915},
        "reproduction": [
            {"quantity": "omega_h", "published": 94.3, "computed": 94.28, "unit": "rad/s", "rel_error": 2.1e-4,
             "ok": True, "note": ""},
            {"quantity": "S_c", "published": 4.0e6, "computed": 4.009e6, "unit": "N/m", "rel_error": 2.4e-3,
             "ok": True, "note": ""},
            {"quantity": "K_c0", "published": 1.2e-11, "computed": 1.197e-11, "unit": "m^5/(N*s)",
             "rel_error": 2.4e-3, "ok": False, "note": "the book rounds K_v = δ_h·ω_h"},
        ],
        "series": {
            "bode": dict(bode_arrays(omega), gain_margin_db=gain_margin, gain_margin_frequency_rad_s=OMEGA_H,
                         phase_margin_deg=phase_margin, phase_margin_frequency_rad_s=crossover,
                         scenario="mid-stroke", point="valve_input"),
            "nyquist": {"real": response.real.tolist(), "imag": response.imag.tolist()},
            "step": {"time_s": time.tolist(), "reference_m": np.where(time > 0, 0.01, 0.0).tolist(),
                     "linear_m": step_positions(time, K_V).tolist(), "nonlinear_m": step_positions(time, 11.5).tolist(),
                     "overshoot_limit": 0.05, "settling_band": 0.02},
            "stiffness": {"omega_rad_s": omega.tolist(), "stiffness_N_per_m": stiffness.tolist(),
                          "requirement_N_per_m": 5.0e6},
            "scenario_bode": [dict(bode_arrays(omega, 11.0), name="end of stroke")],
        },
        "log": ["IPOPT 3.14: 23 iterations", "certificate: gain margin refined at 94.3 rad/s"],
        "provenance": {"workbench": "0.1.0", "python": "3.11.2",
                       "dependencies": {"casadi": "3.6.7", "control": "0.10.1", "numpy": "2.1.0"},
                       "design_sha256": "9f" * 32, "created": "2025-01-01T00:00:00Z"},
    }
    return json.loads(json.dumps(results))   # exactly what a results.json holds


BASE_RESULTS = build_results()


@pytest.fixture
def results():
    return copy.deepcopy(BASE_RESULTS)


def compact(page):
    """The page without the whitespace between tags, so tests read rows as one string."""
    return re.sub(r">\s+<", "><", page)


@pytest.fixture(scope="module")
def page():
    return compact(render_html(BASE_RESULTS))


class References(HTMLParser):
    """Tags and the attributes that may point outside the page."""

    LINKS = {"href", "src", "xlink:href", "action", "data", "poster", "srcset"}

    def __init__(self):
        super().__init__()
        self.tags, self.links = set(), []

    def handle_starttag(self, tag, attrs):
        self.tags.add(tag)
        self.links += [value for name, value in attrs if name in self.LINKS]


def test_gain_margin_of_the_example_is_six_db():
    assert BASE_RESULTS["loop"]["gain_margin_db"] == pytest.approx(6.0, abs=0.01)   # Rydberg App. 1 b3)


def test_spec_rows_and_failing_row_are_shown(page):
    assert '<tr class="fail hard"><td>static_stiffness</td><td>nominal</td><td>static</td><td class="number">4×10⁶</td>' \
           '<td class="number">5×10⁶</td><td>N/m</td>' in page
    assert page.count('<tr class="pass hard">') == 2 and page.count('<tr class="pass soft">') == 1


def test_failing_design_has_fail_badge_naming_the_failed_hard_specs(page):
    assert '<span class="badge fail">FAIL</span>' in page and "badge pass" not in page
    assert "exits with code 1" in page
    assert "Not met: static_stiffness (nominal, static)." in page


def test_passing_design_has_pass_badge_and_exit_status_zero(results):
    results["passed"] = True
    page = render_html(results)
    assert '<span class="badge pass">PASS</span>' in page and "exits with code 0" in page


def test_every_section_title_is_shown(page):
    for title in SECTION_TITLES:
        assert f"<h2>{title}</h2>" in page and f">{title}</a>" in page


def test_figures_are_inline_svg(page):
    assert page.count("<svg") == 5
    for caption in ("Bode diagram of the loop broken at valve_input, mid-stroke with the scenario loops overlaid",
                    "Nyquist diagram of the loop broken at valve_input, mid-stroke", "Step response",
                    "Nichols chart of the loop broken at valve_input, mid-stroke, with closed-loop magnitude contours",
                    "Dynamic stiffness"):
        assert f"<figcaption>{caption}</figcaption>" in page


def test_page_references_nothing_outside_itself(page):
    references = References()
    references.feed(page)
    assert not references.tags & {"script", "link", "img", "iframe", "object", "embed", "base"}
    assert references.links and all(link.startswith("#") for link in references.links)
    assert 'src="http' not in page and 'href="http' not in page and "<script src" not in page
    assert "@import" not in page and page.count("url(") == page.count("url(#")


def test_rendering_is_deterministic(results):
    assert render_html(results) == render_html(copy.deepcopy(results))


def test_names_are_escaped(results):
    results["design"]["name"] = results["design"]["title"] = MALICIOUS
    results["scenarios"][0]["name"] = results["series"]["scenario_bode"][0]["name"] = MALICIOUS
    page = render_html(results)
    assert "<script" not in page.lower()
    assert "&lt;script&gt;alert(1)&lt;/script&gt;" in page


def test_numbers_are_formatted(page):
    assert '<td class="number">94.3</td>' in page                 # omega_h
    assert '<td class="number">1.2×10⁻¹¹</td><td>m⁵/(N·s)</td>' in page   # K_ce
    assert '<td class="number">0.24 %</td>' in page                # rel_error 2.4e-3
    assert "<strong>91.5 %</strong>" in page                        # Monte Carlo pass rate


def test_nested_parameters_are_flattened(page):
    assert '<code>valve.centre_leakage</code></th><td class="number">1.2×10⁻¹¹</td>' in page
    assert '<code>feedbacks[0].gain</code></th><td class="number">2×10⁻¹⁰</td>' in page
    assert '<code>output_limits</code></th><td class="number">-0.05, 0.05</td>' in page


def test_not_ok_reproduction_row_is_highlighted_with_its_note(page):
    assert '<tr class="fail"><td>K_c0</td>' in page
    assert "the book rounds K_v = δ_h·ω_h</td></tr>" in page


def test_null_sizing_omits_the_derivation(results):
    results["sizing"] = None
    page = render_html(results)
    assert "Sizing derivation" not in page and "<h2>Plant</h2>" in page


def test_empty_reproduction_monte_carlo_and_tuning_are_omitted(results):
    results.update(reproduction=[], monte_carlo=None, tuning=None, log=[], scenarios=[])
    page = render_html(results)
    for title in ("Published vs computed", "Monte Carlo", "Tuning and solver log", "Scenarios"):
        assert title not in page


def test_non_finite_strings_are_shown_as_infinity(results):
    results["loop"].update(gain_margin_db="inf", gain_margin_frequency_rad_s="nan")
    results["series"]["bode"].update(gain_margin_db="inf", gain_margin_frequency_rad_s="nan")
    results["specs"][0].update(value="inf", normalized="-inf")
    page = render_html(results)
    assert '<td class="number">∞</td>' in page and '<td class="number">-∞</td>' in page
    assert "NaN" not in page and '<td class="number">—</td>' in page  # ω_180 of an infinite margin: not defined
    assert page.count("<svg") == 5


def test_missing_series_are_omitted(results):
    results["series"] = {"bode": {}, "step": {"time_s": []}}
    page = render_html(results)
    assert "<svg" not in page and "<h2>Figures</h2>" not in page


def test_wrong_schema_is_refused(results):
    results["schema"] = "workbench.results/0"
    with pytest.raises(WorkbenchError, match="workbench.results/1"):
        render_html(results)


def test_figures_are_pyplot_free_and_labelled_with_units(results):
    series = results["series"]
    figures = {caption: figure for caption, figure in report_figures(results)}
    assert all(figure.canvas.manager is None for figure in figures.values())   # never registered with pyplot
    magnitude, phase = bode_figure(series["bode"]).axes
    assert (magnitude.get_ylabel(), phase.get_ylabel(), phase.get_xlabel()) == (
        "magnitude |L(jω)| [dB]", "phase ∠L(jω) [deg]", "angular frequency ω [rad/s]")
    stiffness = stiffness_figure(series["stiffness"]).axes[0]
    assert (stiffness.get_xscale(), stiffness.get_yscale(), stiffness.get_ylabel()) == (
        "log", "log", "dynamic stiffness [N/m]")
    assert step_figure(series["step"]).axes[0].get_xlabel() == "time t [s]"


def test_bode_marks_margins_and_overlays_scenarios(results):
    series = results["series"]
    magnitude, phase = bode_figure(series["bode"], series["scenario_bode"]).axes
    assert magnitude.texts[0].get_text() == "A_m = 6.003 dB at 94.3 rad/s"
    assert phase.texts[0].get_text().startswith("φ_m = 88")
    assert [line.get_label() for line in magnitude.lines[:2]] == ["end of stroke", "mid-stroke, valve input"]


def test_nyquist_shows_critical_point_unit_circle_and_margin(results):
    axes = nyquist_figure(results["series"]["nyquist"], 6.0).axes[0]
    labels = {line.get_label(): line for line in axes.lines}
    assert tuple(labels["−1"].get_xydata()[0]) == (-1.0, 0.0)
    assert np.allclose(np.hypot(*labels["unit circle"].get_xydata().T), 1.0)
    assert labels["−1/A_m (A_m = 6 dB)"].get_xydata()[0, 0] == pytest.approx(-0.501, abs=1e-3)


def test_step_draws_overshoot_bound_and_settling_band(results):
    axes = step_figure(results["series"]["step"]).axes[0]
    bound = next(line for line in axes.lines if line.get_label() == "overshoot limit 5 %")
    assert bound.get_ydata()[0] == pytest.approx(10.5)  # mm
    assert [patch.get_label() for patch in axes.patches] == ["±2 % settling band"]
    assert {"reference", "linear", "nonlinear"} <= {line.get_label() for line in axes.lines}


def test_figure_svg_is_embeddable(results):
    svg = figure_svg(stiffness_figure(results["series"]["stiffness"]))
    assert svg.startswith("<svg") and "<?xml" not in svg and "DOCTYPE" not in svg and "<metadata" not in svg


def test_write_report_writes_index_html(results, tmp_path):
    path = write_report(results, tmp_path / "reports" / "rydberg")
    assert path == tmp_path / "reports" / "rydberg" / "index.html"
    assert path.read_text(encoding="utf-8") == render_html(results)


@pytest.mark.parametrize("step, error", [("replace", OSError), ("fsync", KeyboardInterrupt)])
def test_interrupted_write_keeps_the_old_page(results, tmp_path, monkeypatch, step, error):
    (tmp_path / "index.html").write_text("old page", encoding="utf-8")

    def interrupt(*args):
        raise error("interrupted")

    monkeypatch.setattr(os, step, interrupt)
    with pytest.raises(error):
        write_report(results, tmp_path)
    monkeypatch.undo()
    assert (tmp_path / "index.html").read_text(encoding="utf-8") == "old page"
    assert os.listdir(tmp_path) == ["index.html"]


def test_bad_results_write_nothing(results, tmp_path):
    del results["series"]
    with pytest.raises(WorkbenchError, match="series"):
        write_report(results, tmp_path / "report")
    assert not (tmp_path / "report").exists()


def chromium():
    return next(filter(None, map(shutil.which, ("chromium", "chromium-browser", "google-chrome"))), None)


def test_headless_chromium_renders_the_page_without_errors(results, tmp_path):
    browser = chromium()
    if browser is None:
        pytest.skip("chromium not installed: the headless rendering check needs Debian's chromium")
    path = write_report(results, tmp_path / "report")
    run = subprocess.run(
        [browser, "--headless", "--no-sandbox", "--disable-gpu", "--disable-background-networking",
         "--disable-component-update", "--disable-sync", "--no-first-run", f"--user-data-dir={tmp_path / 'profile'}",
         "--enable-logging=stderr", "--v=0", "--dump-dom", path.as_uri()],
        capture_output=True, text=True, timeout=60)
    assert run.returncode == 0, run.stderr
    assert "<title>Rydberg Appendix 1 position servo — workbench report</title>" in run.stdout
    assert run.stdout.count("<svg") == 5
    errors = [line for line in run.stderr.splitlines()
              if any(marker in line for marker in ("Uncaught", "ERROR:CONSOLE", "Console error"))]
    assert not errors
