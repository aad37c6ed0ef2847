"""The self-contained HTML report: tables beside the paper's, figures, verdicts.

:func:`render_page` and :func:`write_page` turn :class:`Section` objects into
one offline HTML file; :func:`side_by_side` lays a quantity out as ours,
paper's and their ratio; :func:`inspect_page` checks a written page.
"""

from __future__ import annotations

from feeddrive.report.check import PageInspection, inspect_page
from feeddrive.report.html import Image, Section, Table, format_number, render_page, write_page
from feeddrive.report.tables import ratio, side_by_side

__all__ = [
    "Image",
    "PageInspection",
    "Section",
    "Table",
    "format_number",
    "inspect_page",
    "ratio",
    "render_page",
    "side_by_side",
    "write_page",
]
