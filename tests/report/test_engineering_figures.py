"""The engineer's figures of a real design: adaptive frequency grids, Nichols, |S|/|T|, poles and zeros, and the step
with valve current and chamber pressures (issue "an engineer-grade report")."""

import json
import re
import shutil
import subprocess
from pathlib import Path

import control
import numpy as np
import pytest

from workbench.analysis.frequency import peak, sampled_response
from workbench.analysis.plot_grid import MAX_CHORD, MAX_PHASE_STEP, adaptive_response, plot_range
from workbench.design import load_design
from workbench.report.figures import pole_zero_figure, report_figures, step_figure
from workbench.report.render import render_html, write_report
from workbench.run import run_design
from workbench.serialization import finite_json

ROOT = Path(__file__).parents[2]


def _design(name):
    return load_design(ROOT / "designs" / f"{name}.toml")


@pytest.fixture(scope="module")
def appendix1():
    """The Appendix-1 design analysed with its book gain, through results.json as the report reads it."""
    return json.loads(json.dumps(finite_json(run_design(_design("rydberg_appendix1"), tune=False))))


@pytest.fixture(scope="module")
def acceleration_analysis():
    design = _design("rydberg_appendix1_acceleration_feedback")
    problem = design.problem()
    return problem.evidences(problem.controller)[0].analysis


def test_every_engineering_figure_is_in_the_report(appendix1):
    captions = [caption for caption, _ in report_figures(appendix1)]
    assert captions[2].startswith("Nichols chart") and captions[3].startswith("Sensitivity |S|")
    assert "Closed-loop poles and zeros" in captions
    assert "Step response: position, valve current and chamber pressures" in captions
    assert render_html(appendix1).count("<svg") == len(captions) == 8


def _steps(response):
    """Between neighbours: the turn of L (deg) and the Nyquist chord relative to |L| or to |1 + L|, whichever is
    smaller (the refinement limits of workbench.analysis.plot_grid)."""
    first, second = response[:-1], response[1:]
    chord = np.abs(second - first)
    relative = np.minimum(chord / np.minimum(np.abs(first), np.abs(second)),
                          chord / np.minimum(np.abs(1 + first), np.abs(1 + second)))
    return np.degrees(np.abs(np.angle(second / first))), relative, np.minimum(np.abs(first), np.abs(second))


def test_the_grid_follows_the_resonance(acceleration_analysis):
    """On every loop of the acceleration-feedback design neighbouring points are at most 3 % of |L| (or of
    |1 + L|) apart and turn by at most 2° (but where the locus passes through the origin, at the loop's zeros on
    the imaginary axis); the certificate's grid thinned to 400 points, which the figures used before, jumped by up
    to 64 % of |L| there. Every plotted value is the exact response."""
    for point in acceleration_analysis.loop_points:
        loop = acceleration_analysis.loop.broken_at(point)
        margins = acceleration_analysis.margins(point)
        omega, response = adaptive_response(loop, (margins.gain.frequency, margins.phase.frequency))
        turn, chord, size = _steps(response)
        assert chord.max() <= MAX_CHORD + 1e-9
        assert turn[size > 1e-3 * np.median(np.abs(response))].max() <= MAX_PHASE_STEP + 1e-9
        np.testing.assert_allclose(response, [complex(control.evalfr(loop, 1j * w)) for w in omega], rtol=1e-9)
    grid, dense = sampled_response(acceleration_analysis.loop.broken_at("acceleration_feedback"))
    assert _steps(dense[::max(1, grid.size // 400)])[1].max() > 10 * MAX_CHORD


def test_a_parasitic_pole_does_not_stretch_the_axis():
    """A pole at 10¹⁸ rad/s (a numerical left-over) leaves the axis at four decades above the crossover."""
    loop = control.ss(control.tf([12.0], [1.0, 0.0]) * control.tf([1.0], [1e-18, 1.0]))
    low, high = plot_range(loop, anchors=[12.0])
    assert high == pytest.approx(12.0e4) and low == pytest.approx(12.0e-2)


def test_the_sensitivity_peak_is_the_certified_one(appendix1):
    """The Ms marked on the figure is the exact peak of 1/|1 + L| (refined as the sensitivity_peak spec certifies
    it), and no point of the plotted curve lies above it."""
    design = _design("rydberg_appendix1")
    problem = design.problem()
    loop = problem.evidences(problem.controller)[0].analysis.loop.broken_at("position_feedback")
    exact, where = peak(loop, lambda value: 1.0 / abs(1.0 + value))
    shown = appendix1["series"]["sensitivity"]
    assert 10 ** (shown["peak_db"] / 20) == pytest.approx(exact, rel=1e-12)
    assert shown["peak_frequency_rad_s"] == pytest.approx(where, rel=1e-12)
    assert max(shown["sensitivity_db"]) <= shown["peak_db"] + 1e-9
    assert shown["bandwidth_rad_s"] == pytest.approx(appendix1["loop"]["feedback_bandwidth_rad_s"], rel=1e-12)


def test_the_pole_zero_map_shows_the_closed_loop_poles(appendix1):
    design = _design("rydberg_appendix1")
    problem = design.problem()
    system = problem.evidences(problem.controller)[0].analysis.loop.system
    shown = appendix1["series"]["pole_zero"]
    poles = np.sort_complex(np.asarray(shown["poles_real"]) + 1j * np.asarray(shown["poles_imag"]))
    np.testing.assert_allclose(poles, np.sort_complex(system.poles()), rtol=1e-9)
    figure = pole_zero_figure(shown)
    assert figure.axes[0].get_xlim()[0] <= min(shown["poles_real"])


def test_the_step_shows_current_and_pressures_with_their_limits(appendix1):
    step = appendix1["series"]["step"]
    position, current, pressure = step_figure(step).axes
    assert max(map(abs, step["current_A"])) < 0.05  # a 1 mm step uses a fraction of the rated current
    labels = {line.get_label() for line in current.lines}
    assert "rated ±50 mA (off scale)" in labels and "valve current" in labels
    assert {"chamber A", "chamber B"} <= {line.get_label() for line in pressure.lines}
    low, high = pressure.get_ylim()
    assert low <= min(step["pressure_a_Pa"]) / 1e5 and max(step["pressure_b_Pa"]) / 1e5 <= high
    assert position.get_ylabel() == "position x_p [mm]"


def test_results_straight_from_a_run_render_as_loaded_ones():
    """The report of a run's own results (numpy arrays, float infinities) is the page of its results.json."""
    results = run_design(_design("rydberg_appendix1"), tune=False, advice=False)
    loaded = json.loads(json.dumps(finite_json(results)))
    assert render_html(results) == render_html(loaded)


def test_quantities_are_shown_as_engineers_read_them(appendix1):
    """Beside SI the page shows bar, L/min, cm², mm, mA, Hz and kN/mm, converted from the results' SI values;
    results.json stays SI."""
    page = render_html(appendix1)
    for shown in ("90 L/min", "70 bar", "210 bar", "20 cm²", "1000 mm", "50 mA"):
        assert f'<td class="number display">{shown}</td>' in page, shown
    stiffness = next(s["value"] for s in appendix1["specs"] if s["kind"] == "static_stiffness")
    assert f'{stiffness * 1e-6:.4g} kN/mm vs 5 kN/mm</td>' in page
    assert appendix1["plant"]["parameters"]["valve"]["rated_flow"] == pytest.approx(0.0015, rel=1e-3)
    assert appendix1["plant"]["units"]["valve.rated_flow"] == "m^3/s"


def test_the_stroke_curve_has_the_books_lowest_resonance(appendix1):
    """Rydberg App. 1: the lowest ωh = √(K_h/M_t) = 94.3 rad/s lies mid-stroke (a sized design shows the curve)."""
    stroke = appendix1["series"]["stroke"]
    assert stroke["minimum_rad_s"] == pytest.approx(94.3, rel=1e-3)
    assert stroke["minimum_position_m"] == pytest.approx(0.5, abs=1e-6)
    assert min(stroke["omega_h_rad_s"]) >= stroke["minimum_rad_s"] - 1e-9
    assert "Hydraulic resonance ω_h over the stroke" in report_figures(appendix1)[-1][0]


BROWSER = next(filter(None, map(shutil.which, ("chromium", "chromium-browser", "google-chrome"))), None)
HEADLESS = ["--headless", "--no-sandbox", "--disable-gpu", "--disable-background-networking", "--disable-component-update",
            "--disable-sync", "--no-first-run", "--enable-logging=stderr", "--v=0"]


def _headless(tmp_path, page: Path, *options) -> subprocess.CompletedProcess:
    return subprocess.run([BROWSER, *HEADLESS, f"--user-data-dir={tmp_path / 'profile'}", *options, page.as_uri()],
                          capture_output=True, text=True, timeout=120)


@pytest.mark.skipif(BROWSER is None, reason="chromium not installed: the headless rendering check needs Debian's chromium")
@pytest.mark.parametrize("name", ["rydberg_appendix1", "rydberg_appendix1_acceleration_feedback"])
def test_the_real_reports_render_print_and_screenshot_in_chromium(tmp_path, name):
    """Headless Chromium takes a screenshot of each real report without a console error, and prints it to a PDF of
    at most 14 A4 pages (the print stylesheet: tables fit the page, rows and figures not split)."""
    page = write_report(json.loads(json.dumps(finite_json(run_design(_design(name), tune=False, advice=True)))),
                        tmp_path / "report")
    shot = _headless(tmp_path, page, "--hide-scrollbars", "--window-size=1280,2400",
                     f"--screenshot={tmp_path / 'page.png'}")
    assert shot.returncode == 0, shot.stderr
    assert (tmp_path / "page.png").read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    errors = [line for line in shot.stderr.splitlines()
              if any(marker in line for marker in ("Uncaught", "ERROR:CONSOLE", "Console error"))]
    assert not errors
    printed = _headless(tmp_path, page, "--no-pdf-header-footer", f"--print-to-pdf={tmp_path / 'page.pdf'}")
    assert printed.returncode == 0, printed.stderr
    pdf = (tmp_path / "page.pdf").read_bytes()
    pages = len(re.findall(rb"/Type\s*/Page[^s]", pdf))
    assert pdf.startswith(b"%PDF") and 3 <= pages <= 14, pages
