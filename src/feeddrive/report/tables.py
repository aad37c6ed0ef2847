"""Report tables: our figures beside the paper's, with their ratio."""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from feeddrive.report.html import Cell, Table

__all__ = ["ratio", "side_by_side"]

Values = Sequence[float | None]


def ratio(ours: float | None, paper: float | None) -> float | None:
    """``ours / paper``, or None when either is missing or the paper's is zero."""
    if ours is None or paper is None or paper == 0 or not np.isfinite(ours):
        return None
    return float(ours) / float(paper)


def side_by_side(
    caption: str,
    columns: Sequence[int | str],
    quantities: Sequence[tuple[str, Values, Values | None]],
) -> Table:
    """A table laid out like the paper's: one column per order, three rows per quantity.

    Parameters
    ----------
    caption : str
        Table caption.
    columns : sequence
        Column heads (the model orders).
    quantities : sequence of (label, ours, paper)
        For each quantity its label (with unit), our values and the paper's
        (None where the paper has no row), one per column; a value may be
        None.

    Returns
    -------
    Table
        Rows ``ours``, ``paper`` and ``ours / paper`` for each quantity (the
        last two only where the paper has values), with row classes for styling.
    """
    rows: list[list[Cell]] = []
    classes: list[str] = []
    for label, ours, paper in quantities:
        rows.append([label, "ours", *ours])
        classes.append("ours group-start")
        if paper is not None:
            rows.append(["", "paper", *paper])
            rows.append(
                ["", "ours / paper", *(ratio(o, p) for o, p in zip(ours, paper, strict=True))]
            )
            classes += ["paper", "ratio"]
    return Table(caption, ["quantity", "", *map(str, columns)], rows, classes)
