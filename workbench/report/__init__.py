"""Reports: figures (data -> matplotlib Figure) and self-contained HTML pages.

``render_html(results)`` gives the page of a design, ``write_report(results, directory)`` writes
it atomically as ``directory/index.html``; the results layout is ``workbench/report/schema.md``.
``write_example_report`` writes the page of a reproduction script, ``write_reproductions_index``
the index of a reproductions folder.
"""

from workbench.report.example_report import (
    ExampleReport,
    render_example_html,
    render_reproductions_index,
    write_example_report,
    write_reproductions_index,
)
from workbench.report.render import render_html, write_report

__all__ = ["ExampleReport", "render_example_html", "render_html", "render_reproductions_index", "write_example_report",
           "write_reproductions_index", "write_report"]
