"""A self-contained HTML page: tables, embedded PNG figures, verdicts; no network.

The page is built from plain content objects (:class:`Section`,
:class:`Table`, :class:`Image`) and rendered by :func:`render_page`. Images
are embedded as base64 ``data:`` URIs, styles are inline, there are no
scripts: the file opens the same anywhere, offline. Every number cell carries
its exact value in a ``data-value`` attribute (``repr`` of the float) beside
the rounded text, so that tools and tests read the page's numbers exactly.
"""

from __future__ import annotations

import base64
import html
import math
from collections.abc import Sequence
from dataclasses import dataclass, field
from datetime import UTC, datetime
from pathlib import Path

__all__ = ["Image", "Section", "Table", "format_number", "render_page", "write_page"]

Cell = str | float | int | None

_STYLE = """
body { font-family: system-ui, sans-serif; margin: 2em auto; max-width: 72em; color: #222; }
h1 { font-size: 1.6em; margin-bottom: 0.2em; }
h2 { border-bottom: 1px solid #ccc; padding-bottom: 0.2em; margin-top: 2em; }
p.meta { color: #666; margin-top: 0; }
p.verdict { padding: 0.5em 0.8em; border-left: 4px solid #888; background: #f6f6f6; }
p.verdict.pass { border-color: #2a8a3a; }
p.verdict.fail { border-color: #c0392b; }
table { border-collapse: collapse; margin: 0.8em 0 1.6em; font-size: 0.9em; }
caption { text-align: left; font-weight: 600; padding-bottom: 0.3em; }
th, td { border: 1px solid #ddd; padding: 0.25em 0.6em; white-space: pre-line; }
th { background: #f0f0f0; }
td.num { text-align: right; font-variant-numeric: tabular-nums; }
tr.paper td { color: #555; }
tr.ratio td { color: #555; font-style: italic; }
tr.group-start td { border-top: 2px solid #999; }
figure { margin: 1em 0 2em; }
figure img { max-width: 100%; border: 1px solid #eee; }
figcaption { color: #555; font-size: 0.9em; }
"""


def format_number(value: float | int) -> str:
    """A number as the page shows it: integers in full, floats to 4 significant digits."""
    if isinstance(value, int):
        return str(value)
    if not math.isfinite(value):
        return str(value)
    return f"{value:.4g}"


@dataclass(frozen=True)
class Table:
    """A table of text and number cells.

    Attributes
    ----------
    caption : str
        Title shown above the table.
    columns : sequence of str
        Header cells.
    rows : sequence of sequence of Cell
        Body rows; a cell is text, a number (rounded for display, exact in
        ``data-value``) or None (shown as a dash: no value).
    row_classes : sequence of str, optional
        CSS class per row (e.g. ``"ours"``, ``"paper"``, ``"ratio"``).
    """

    caption: str
    columns: Sequence[str]
    rows: Sequence[Sequence[Cell]]
    row_classes: Sequence[str] = ()


@dataclass(frozen=True)
class Image:
    """A PNG figure with its caption.

    Attributes
    ----------
    png : bytes
        PNG file content.
    caption : str
        Caption, also the image's alt text.
    """

    png: bytes
    caption: str


@dataclass(frozen=True)
class Section:
    """One experiment (or one part) of the page.

    Attributes
    ----------
    heading : str
        Section title.
    verdict : str
        A short verdict, shown first.
    passed : bool or None
        Colours the verdict green (True) or red (False); None is neutral.
    paragraphs : sequence of str
        Plain-text paragraphs after the verdict.
    tables, images : sequence
        Tables, then figures.
    """

    heading: str
    verdict: str = ""
    passed: bool | None = None
    paragraphs: Sequence[str] = ()
    tables: Sequence[Table] = ()
    images: Sequence[Image] = field(default_factory=tuple)


def _cell(value: Cell, tag: str = "td") -> str:
    if value is None:
        return f'<{tag} class="num">&#8212;</{tag}>'
    if isinstance(value, bool) or isinstance(value, str):
        return f"<{tag}>{html.escape(str(value))}</{tag}>"
    exact = repr(value if isinstance(value, int) else float(value))
    return f'<{tag} class="num" data-value="{exact}">{format_number(value)}</{tag}>'


def _table(table: Table) -> str:
    classes = list(table.row_classes) or [""] * len(table.rows)
    head = "".join(f"<th>{html.escape(c)}</th>" for c in table.columns)
    body = []
    for cls, row in zip(classes, table.rows, strict=True):
        attr = f' class="{html.escape(cls)}"' if cls else ""
        body.append(f"<tr{attr}>" + "".join(_cell(v) for v in row) + "</tr>")
    return (
        f"<table>\n<caption>{html.escape(table.caption)}</caption>\n"
        f"<thead><tr>{head}</tr></thead>\n<tbody>\n" + "\n".join(body) + "\n</tbody>\n</table>"
    )


def _image(image: Image) -> str:
    data = base64.b64encode(image.png).decode("ascii")
    text = html.escape(image.caption)
    return (
        f'<figure><img src="data:image/png;base64,{data}" alt="{text}">'
        f"<figcaption>{text}</figcaption></figure>"
    )


def _section(section: Section) -> str:
    parts = [f"<section>\n<h2>{html.escape(section.heading)}</h2>"]
    if section.verdict:
        cls = {True: " pass", False: " fail", None: ""}[section.passed]
        parts.append(f'<p class="verdict{cls}">{html.escape(section.verdict)}</p>')
    parts += [f"<p>{html.escape(p)}</p>" for p in section.paragraphs]
    parts += [_table(t) for t in section.tables]
    parts += [_image(i) for i in section.images]
    parts.append("</section>")
    return "\n".join(parts)


def render_page(title: str, sections: Sequence[Section], *, subtitle: str = "") -> str:
    """The complete HTML document of a report.

    Parameters
    ----------
    title : str
        Page title and main heading.
    sections : sequence of Section
        The page's sections, in order.
    subtitle : str, optional
        A line under the title; the generation time (UTC) is appended.

    Returns
    -------
    str
        An HTML5 document with no external references.
    """
    stamp = datetime.now(UTC).strftime("%Y-%m-%d %H:%M UTC")
    meta = f"{html.escape(subtitle)} &#183; generated {stamp}" if subtitle else f"generated {stamp}"
    body = "\n".join(_section(s) for s in sections)
    return (
        '<!DOCTYPE html>\n<html lang="en">\n<head>\n<meta charset="utf-8">\n'
        f"<title>{html.escape(title)}</title>\n<style>{_STYLE}</style>\n</head>\n<body>\n"
        f'<h1>{html.escape(title)}</h1>\n<p class="meta">{meta}</p>\n'
        f"{body}\n</body>\n</html>\n"
    )


def write_page(
    path: str | Path, title: str, sections: Sequence[Section], *, subtitle: str = ""
) -> Path:
    """Render the page and write it to ``path`` (UTF-8); return the path."""
    path = Path(path)
    path.write_text(render_page(title, sections, subtitle=subtitle), encoding="utf-8")
    return path
