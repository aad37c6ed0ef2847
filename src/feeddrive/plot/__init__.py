"""Figures: matplotlib, Agg-safe, each returned with the data behind its curves.

Every function returns a :class:`Plot`: ``.figure`` (a
:class:`matplotlib.figure.Figure` made without ``pyplot``), ``.curves`` (the
drawn data by legend label, in display units) and ``.marks`` (scalars drawn on
the figure). Values are SI inside; lengths are shown in cm as in the paper.
"""

from __future__ import annotations

from feeddrive.plot._figure import Curve, Plot
from feeddrive.plot.bode import plot_bode, resonance
from feeddrive.plot.closed_loop import plot_closed_loop
from feeddrive.plot.orders import plot_order_tests
from feeddrive.plot.pzmap import plot_pole_zero
from feeddrive.plot.residuals import plot_residuals
from feeddrive.plot.response import parameter_text, plot_response
from feeddrive.plot.units import display_unit, gain_unit

__all__ = [
    "Curve",
    "Plot",
    "display_unit",
    "gain_unit",
    "parameter_text",
    "plot_bode",
    "plot_closed_loop",
    "plot_order_tests",
    "plot_pole_zero",
    "plot_residuals",
    "plot_response",
    "resonance",
]
