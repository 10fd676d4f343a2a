"""The page of one reproduction script: its published-versus-computed table and its figures.

Example scripts in ``designs/examples/`` define ``comparisons()`` (the rows) and ``figures()``
(``(caption, Figure)`` pairs computed from the models); :func:`workbench.reproduction.run_example`
collects them into an :class:`ExampleReport`, which is written as ``index.html`` (self-contained:
inline CSS, inline SVG) and ``results.json`` next to it, the pair replaced as one unit
(:func:`workbench.report.folder.replace_folder`). :func:`write_reproductions_index` writes the
``index.html`` of a ``workbench reproduce`` folder, linking every page with its status.
"""

from __future__ import annotations

import json
import os
from dataclasses import dataclass
from pathlib import Path

from markupsafe import Markup
from matplotlib.figure import Figure

from workbench.files import write_atomic
from workbench.report.figures import figure_svg
from workbench.report.folder import replace_folder
from workbench.report.render import render_page
from workbench.serialization import finite_json

SCHEMA = "workbench.reproduction/1"


@dataclass(frozen=True)
class ExampleReport:
    """One reproduction, ready to render.

    Attributes
    ----------
    name : str
        The script's stem, as ``workbench reproduce`` lists it.
    title, description : str, tuple of str
        The first line and the following paragraphs of the script's docstring.
    file : str
        The script's path.
    rows : tuple of dict
        :meth:`workbench.reproduction.Comparison.row` of every checked number.
    figures : tuple of (str, Figure)
        Captioned figures.
    provenance : dict
        :func:`workbench.results.provenance` of the script.
    """

    name: str
    title: str
    description: tuple[str, ...]
    file: str
    rows: tuple[dict, ...]
    figures: tuple[tuple[str, Figure], ...]
    provenance: dict

    def to_json(self) -> dict:
        """The ``results.json`` of the page (figures by caption; their data live in the script)."""
        return finite_json({"schema": SCHEMA, "name": self.name, "title": self.title,
                            "description": list(self.description), "file": self.file, "rows": list(self.rows),
                            "figures": [caption for caption, _ in self.figures], "provenance": self.provenance})


def render_example_html(report: ExampleReport) -> str:
    """The self-contained HTML page of ``report``."""
    figures = [(caption, Markup(figure_svg(figure))) for caption, figure in report.figures]
    return render_page("example.html.j2", report=report, figures=figures)


def write_example_report(report: ExampleReport, directory: str | os.PathLike) -> Path:
    """Render, then replace ``results.json`` and ``index.html`` in ``directory`` as one unit (a kill or Ctrl-C at any
    moment leaves the old pair or the new pair); returns the page's path."""
    files = {"index.html": render_example_html(report),
             "results.json": json.dumps(report.to_json(), indent=1, ensure_ascii=False)}
    return replace_folder(directory, files) / "index.html"


#: the counts of an entry of the reproductions index (:func:`workbench.reproduction.tally`)
INDEX_COUNTS = ("rows", "ok", "explained", "failed")


def render_reproductions_index(entries: list[dict]) -> str:
    """The index page of a reproductions folder.

    Parameters
    ----------
    entries : list of dict
        One per reproduction, in page order: ``name``, ``title``, ``file``, ``href`` (its page, relative to the
        index) and :func:`workbench.reproduction.tally`'s ``rows``, ``ok``, ``explained``, ``failed`` and
        ``status`` (``"pass"``, ``"explained"`` or ``"fail"``).
    """
    from workbench.results import provenance
    totals = {key: sum(entry[key] for entry in entries) for key in INDEX_COUNTS}
    return render_page("reproductions.html.j2", entries=entries, totals=totals, provenance=provenance(""))


def write_reproductions_index(entries: list[dict], directory: str | os.PathLike) -> Path:
    """Write :func:`render_reproductions_index` as ``directory/index.html`` atomically; returns its path."""
    return write_atomic(Path(directory) / "index.html", render_reproductions_index(entries))
