"""Identification: equation-error least squares (batch and recursive), delay, order tests.

Public names: the model :class:`PulseTransferFunction`; the estimators
:class:`ARX` and :class:`RecursiveLeastSquares` and the function :func:`arx`;
:func:`estimate_delay`; order selection :func:`order_scan` with its result
:class:`OrderScan`, the :class:`RecommendationRule` and :class:`Verdict`.
"""

from __future__ import annotations

from feeddrive.ident.arx import ARX, arx
from feeddrive.ident.delay import estimate_delay
from feeddrive.ident.model import PulseTransferFunction
from feeddrive.ident.recommend import TESTS, RecommendationRule, Verdict
from feeddrive.ident.rls import RecursiveLeastSquares
from feeddrive.ident.scan import OrderScan, order_scan

__all__ = [
    "PulseTransferFunction",
    "ARX",
    "arx",
    "RecursiveLeastSquares",
    "estimate_delay",
    "order_scan",
    "OrderScan",
    "RecommendationRule",
    "Verdict",
    "TESTS",
]
