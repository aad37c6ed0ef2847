"""Inspect a report page: well-formed, self-contained, and its numbers.

:func:`inspect_page` parses a page with the standard library's
:class:`html.parser.HTMLParser` and reports every unclosed or mismatched tag
and every reference outside the file (an ``<img>`` whose ``src`` is not a
``data:`` URI, a ``<link>``, a ``<script src>``, an ``http`` address in an
attribute). The report commands run it on what they write.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from html.parser import HTMLParser

__all__ = ["PageInspection", "inspect_page"]

_VOID = {
    "area",
    "base",
    "br",
    "col",
    "embed",
    "hr",
    "img",
    "input",
    "link",
    "meta",
    "source",
    "wbr",
}


@dataclass
class PageInspection:
    """What :func:`inspect_page` found.

    Attributes
    ----------
    problems : list of str
        Unclosed or mismatched tags and outside references; empty for a good page.
    images : int
        Number of ``<img>`` elements.
    values : list of float
        The ``data-value`` of every number cell, in document order.
    tables : int
        Number of ``<table>`` elements.
    """

    problems: list[str] = field(default_factory=list)
    images: int = 0
    values: list[float] = field(default_factory=list)
    tables: int = 0

    @property
    def ok(self) -> bool:
        """True when no problem was found."""
        return not self.problems


class _Inspector(HTMLParser):
    def __init__(self) -> None:
        super().__init__(convert_charrefs=True)
        self.found = PageInspection()
        self.stack: list[str] = []

    def handle_starttag(self, tag: str, attrs: list[tuple[str, str | None]]) -> None:
        attr = dict(attrs)
        line = self.getpos()[0]
        if tag == "img":
            self.found.images += 1
            if not (attr.get("src") or "").startswith("data:image/"):
                self.found.problems.append(f"line {line}: <img> src is not a data: URI")
        if tag == "table":
            self.found.tables += 1
        if tag == "link" or (tag == "script" and "src" in attr):
            self.found.problems.append(f"line {line}: <{tag}> loads an outside file")
        for name, value in attrs:
            if (
                value
                and value.split(":", 1)[0].lower() in ("http", "https", "file")
                and name != "alt"
            ):
                self.found.problems.append(f"line {line}: {name}= refers outside the page")
        if "data-value" in attr:
            self.found.values.append(float(attr["data-value"] or "nan"))
        if tag not in _VOID:
            self.stack.append(tag)

    def handle_startendtag(self, tag: str, attrs: list[tuple[str, str | None]]) -> None:
        self.handle_starttag(tag, attrs)
        if tag not in _VOID:
            self.stack.pop()

    def handle_endtag(self, tag: str) -> None:
        line = self.getpos()[0]
        if tag in _VOID:
            return
        if not self.stack or self.stack[-1] != tag:
            open_tag = self.stack[-1] if self.stack else "nothing"
            self.found.problems.append(f"line {line}: </{tag}> closes <{open_tag}>")
            if tag in self.stack:
                del self.stack[len(self.stack) - 1 - self.stack[::-1].index(tag) :]
            return
        self.stack.pop()


def inspect_page(text: str) -> PageInspection:
    """Check that an HTML page is well formed and self-contained, and collect its numbers.

    Parameters
    ----------
    text : str
        The HTML document.

    Returns
    -------
    PageInspection
    """
    parser = _Inspector()
    parser.feed(text)
    parser.close()
    if not text.lstrip().lower().startswith("<!doctype html>"):
        parser.found.problems.append("the page does not start with <!DOCTYPE html>")
    parser.found.problems += [f"<{tag}> is never closed" for tag in parser.stack]
    return parser.found
