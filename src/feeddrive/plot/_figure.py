"""The result of every plotting function: the figure and the data behind it.

Figures are built on :class:`matplotlib.figure.Figure` directly, never through
``pyplot``: no global state, no GUI backend, safe in threads, tests and
servers. Each curve's data travels with the figure so that tests (and users)
check curves by their numbers, not by pixels.
"""

from __future__ import annotations

import io
from dataclasses import dataclass, field
from functools import cached_property
from pathlib import Path

import numpy as np
from matplotlib.figure import Figure
from numpy.typing import NDArray

__all__ = ["Curve", "Plot", "DPI"]

#: resolution of the PNG figures [dots per inch]
DPI = 110


@dataclass(frozen=True)
class Curve:
    """The data of one drawn curve, in the units shown on its axes.

    Attributes
    ----------
    x, y : ndarray
        Abscissae and ordinates as drawn (display units, e.g. cm/s).
    axes : str
        Name of the panel the curve is on (e.g. ``"output"``, ``"phase"``).
    """

    x: NDArray[np.float64]
    y: NDArray[np.float64]
    axes: str


@dataclass(frozen=True)
class Plot:
    """A figure with the data of its curves and the scalars it marks.

    Attributes
    ----------
    figure : matplotlib.figure.Figure
        The figure, ready for :meth:`save`.
    curves : dict of str to Curve
        Every drawn curve by its legend label.
    marks : dict of str to float
        Scalars drawn on the figure (e.g. a marked resonance frequency [Hz]).
    """

    figure: Figure
    curves: dict[str, Curve]
    marks: dict[str, float] = field(default_factory=dict)

    @cached_property
    def png(self) -> bytes:
        """The figure as PNG bytes at :data:`DPI`, rendered once (on first use)."""
        buf = io.BytesIO()
        self.figure.savefig(buf, format="png", dpi=DPI)
        return buf.getvalue()

    def save(self, path: str | Path) -> Path:
        """Write the figure to ``path``, in the format of its suffix; return the path.

        A PNG is :attr:`png`, so a figure both saved and embedded in a page is
        rendered once.
        """
        path = Path(path)
        if path.suffix.lower() == ".png":
            path.write_bytes(self.png)
        else:
            self.figure.savefig(path, dpi=DPI)
        return path
