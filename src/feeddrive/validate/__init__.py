"""Validation of identified models: response comparison and residual analysis.

:func:`compare` runs a model free on a record's input and measures its
agreement with the record's output (the paper's Figures 2-5);
:func:`residual_analysis` tests the equation error for whiteness and for
independence of the input.
"""

from __future__ import annotations

from feeddrive.validate.compare import Comparison, compare, turning_points
from feeddrive.validate.residuals import ResidualAnalysis, residual_analysis

__all__ = ["Comparison", "compare", "turning_points", "ResidualAnalysis", "residual_analysis"]
