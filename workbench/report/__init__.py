"""Reports: figures (data -> matplotlib Figure) and the self-contained HTML page of a results dictionary.

``render_html(results)`` gives the page, ``write_report(results, directory)`` writes it
atomically as ``directory/index.html``; the results layout is ``workbench/report/schema.md``.
"""

from workbench.report.render import render_html, write_report

__all__ = ["render_html", "write_report"]
