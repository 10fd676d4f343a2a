"""The HTML report: one self-contained page rendered from a results dictionary.

The page is a pure function of the results (``schema.md``): inline CSS, figures as inline SVG,
no scripts and no external requests, so ``index.html`` can be mailed or archived on its own.
"""

from __future__ import annotations

import json
import os
import uuid
from collections.abc import Mapping
from importlib.resources import files
from pathlib import Path

import jinja2
from markupsafe import Markup

from workbench.errors import ResultsError
from workbench.files import write_atomic
from workbench.report.figures import comparison_figures, figure_svg, report_figures
from workbench.report.folder import replace_folder
from workbench.report.formatting import format_display, format_percent, format_unit, format_value
from workbench.report.rest import block as rest_block
from workbench.report.rest import inline as rest_inline
from workbench.report.rest import plain as rest_plain

SCHEMA = "workbench.results/1"
REQUIRED_KEYS = ("design", "plant", "sizing", "controller", "loop", "specs", "passed", "tuning", "scenarios",
                 "monte_carlo", "reproduction", "series", "log", "provenance")

#: section id -> heading, in page order
SECTIONS = {
    "requirements": "Requirements", "advice": "Ways forward", "plant": "Plant", "sizing": "Sizing derivation", "controller": "Controller",
    "loop": "Loop measures", "figures": "Figures", "scenarios": "Scenarios", "monte_carlo": "Monte Carlo",
    "comparison": "Controllers compared on the nonlinear plant", "reproduction": "Published vs computed", "log": "Tuning and solver log", "provenance": "Provenance",
}

#: results key -> (label, unit) for the loop measures and the plant characteristics
QUANTITIES = {
    "K_v": ("velocity gain K_v", "1/s"),
    "gain_margin_db": ("gain margin A_m", "dB"),
    "gain_margin_frequency_rad_s": ("phase crossover ω_180", "rad/s"),
    "phase_margin_deg": ("phase margin φ_m", "deg"),
    "phase_margin_frequency_rad_s": ("gain crossover ω_c", "rad/s"),
    "gain_margin_at": ("gain margin smallest at", ""),
    "phase_margin_at": ("phase margin smallest at", ""),
    "bandwidth_rad_s": ("bandwidth ω_b, reference to position (feed-forward included)", "rad/s"),
    "feedback_bandwidth_rad_s": ("bandwidth of the feedback loop L/(1 + L)", "rad/s"),
    "static_stiffness_N_per_m": ("static stiffness", "N/m"),
    "low_frequency_stiffness_N_per_m": ("stiffness at the lowest frequency", "N/m"),
    "low_frequency_rad_s": ("lowest frequency", "rad/s"),
    "scenario": ("scenario", ""),
    "stable": ("closed loop stable", ""),
    "position": ("position x_p", "m"),
    "omega_h": ("hydraulic resonance ω_h", "rad/s"),
    "delta_h": ("hydraulic damping δ_h", ""),
    "K_h": ("hydraulic spring K_h", "N/m"),
    "omega_h_spring": ("√(K_h/M_t)", "rad/s"),
    "K_qi": ("flow gain K_qi", "m^3/(s*A)"),
    "K_ce": ("flow-pressure coefficient K_ce", "m^5/(N*s)"),
    "K_pi": ("pressure gain K_pi", "Pa/A"),
}


def flatten(value, path: str = "") -> list[tuple[str, object]]:
    """Rows ``(key.path, value)`` of nested mappings (and lists of mappings), depth first.

    Examples
    --------
    >>> flatten({"valve": {"rated_flow": 0.0015}, "feedbacks": [{"gain": 2e-10}], "output_limits": [-0.05, 0.05]})
    [('valve.rated_flow', 0.0015), ('feedbacks[0].gain', 2e-10), ('output_limits', [-0.05, 0.05])]
    """
    if isinstance(value, Mapping):
        return [row for key, item in value.items() for row in flatten(item, f"{path}.{key}" if path else str(key))]
    if isinstance(value, (list, tuple)) and any(isinstance(item, Mapping) for item in value):
        return [row for index, item in enumerate(value) for row in flatten(item, f"{path}[{index}]")]
    return [(path, value)]


def _check(results: Mapping) -> None:
    if results.get("schema") != SCHEMA:
        raise ResultsError(f"results schema is {results.get('schema')!r}; this report renders {SCHEMA!r}")
    missing = [key for key in REQUIRED_KEYS if key not in results]
    if missing:
        raise ResultsError(f"results lack the keys {missing} of schema {SCHEMA!r}")


def _sections(results: Mapping, figures: list) -> dict[str, str]:
    shown = {"sizing": results["sizing"] is not None, "figures": bool(figures), "scenarios": bool(results["scenarios"]),
             "monte_carlo": results["monte_carlo"] is not None, "reproduction": bool(results["reproduction"]),
             "comparison": bool(results.get("comparison")), "advice": bool((results.get("advice") or {}).get("remedies")),
             "log": results["tuning"] is not None or bool(results["log"])}
    return {key: title for key, title in SECTIONS.items() if shown.get(key, True)}


def _resource(name: str) -> str:
    return files("workbench.report").joinpath(name).read_text(encoding="utf-8")


def render_page(template_name: str, **context) -> str:
    """Render one of the package's page templates with the shared stylesheet and filters."""
    return _environment().from_string(_resource(template_name)).render(style=Markup(_resource("style.css")),
                                                                     **context)


def _environment() -> jinja2.Environment:
    environment = jinja2.Environment(autoescape=True, undefined=jinja2.StrictUndefined, trim_blocks=True,
                                     lstrip_blocks=True)
    environment.filters.update(num=format_value, percent=format_percent, unit=format_unit, flatten=flatten,
                               display=format_display,
                               rest=rest_inline, rest_plain=rest_plain, rest_block=rest_block)
    return environment


def render_html(results: Mapping) -> str:
    """The HTML report of one results dictionary, as a self-contained page.

    Parameters
    ----------
    results : mapping
        A ``"workbench.results/1"`` dictionary (``workbench/report/schema.md``), e.g. a loaded
        ``results.json``.

    Returns
    -------
    str
        The page: inline CSS, figures as inline SVG, no scripts, no external references. Every
        text from the results is HTML-escaped.

    Raises
    ------
    ResultsError
        The schema tag is not ``"workbench.results/1"`` or a top-level key is missing.

    Examples
    --------
    >>> results = {"schema": "workbench.results/1", "passed": True, "sizing": None, "tuning": None,
    ...     "monte_carlo": None, "specs": [], "scenarios": [], "reproduction": [], "series": {}, "log": [],
    ...     "design": {"name": "demo", "title": "Demo servo", "file": None, "description": ""},
    ...     "plant": {"kind": "ValveControlledServo", "parameters": {}, "characteristics": {},
    ...               "operating_point": {"position": 0.5, "load_force": 0.0}},
    ...     "controller": {"kind": "ServoController", "structure": {}, "parameters": []},
    ...     "loop": {"K_v": 12.0, "stable": True},
    ...     "provenance": {"workbench": "0.1.0", "python": "3.11", "dependencies": {}, "design_sha256": "",
    ...                    "created": "2025-01-01T00:00:00Z"}}
    >>> page = render_html(results)
    >>> page.startswith("<!DOCTYPE html>"), '<span class="badge pass">PASS</span>' in page
    (True, True)
    """
    _check(results)
    figures = [(caption, Markup(figure_svg(figure))) for caption, figure in report_figures(results)]
    compared = [(caption, Markup(figure_svg(figure))) for caption, figure in comparison_figures(results)]
    return render_page("template.html.j2", results=results, figures=figures, comparison_figures=compared,
                       sections=_sections(results, figures), quantities=QUANTITIES)


def write_report(results: Mapping, directory: str | os.PathLike, with_results: bool = False) -> Path:
    """Write ``index.html`` of ``results`` (and, ``with_results``, ``results.json``) into ``directory`` atomically.

    The page is rendered first (bad results write nothing). The page alone is written by
    :func:`workbench.files.write_atomic` (a temporary file in ``directory``, fsync, ``os.replace``):
    a reader sees the old page or the new one. With ``results.json`` the pair is replaced as one
    unit by :func:`workbench.report.folder.replace_folder` (a staging folder swapped in by
    ``renameat2(RENAME_EXCHANGE)``): a kill at any moment leaves the old pair or the new pair, never
    a mix. Both files then carry the same ``provenance.run_id`` (kept if the results have one, else
    a new random one). An interrupted write leaves no temporary file behind.

    Parameters
    ----------
    results : mapping
        A results dictionary (see :func:`render_html`).
    directory : str or path-like
        Report directory, created with its parents if needed; with ``results.json`` it may hold
        nothing else (:func:`workbench.report.folder.check_output_folder`).
    with_results : bool
        Write ``results.json`` beside the page (after rendering, so bad results write neither).

    Returns
    -------
    pathlib.Path
        The path of ``index.html``.
    """
    if not with_results:
        return write_atomic(Path(directory) / "index.html", render_html(results))
    _check(results)
    provenance = {**results["provenance"], "run_id": results["provenance"].get("run_id") or uuid.uuid4().hex}
    results = {**results, "provenance": provenance}
    files = {"index.html": render_html(results), "results.json": json.dumps(results, indent=1, ensure_ascii=False)}
    return replace_folder(directory, files) / "index.html"
