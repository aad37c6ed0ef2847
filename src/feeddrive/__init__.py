"""feeddrive: identification of discrete-time models for machine-tool feed drives.

Data flows one way: simulate -> record -> identify -> test order -> validate ->
design -> report.
"""

from __future__ import annotations

from importlib.metadata import PackageNotFoundError, version

from feeddrive.data import IOData
from feeddrive.exceptions import (
    ConvergenceWarning,
    DataError,
    ExcitationError,
    FeedDriveError,
    NotFittedError,
    ParameterError,
)
from feeddrive.ident import (
    ARMA,
    ARMAX,
    ARX,
    IV,
    OrderScan,
    OutputError,
    PulseTransferFunction,
    RecommendationRule,
    RecursiveARMAX,
    RecursiveLeastSquares,
    arx,
    dds_sequence,
    estimate_delay,
    order_scan,
)
from feeddrive.validate import compare, residual_analysis

try:
    __version__ = version("feeddrive")
except PackageNotFoundError:  # pragma: no cover - running from a source tree
    __version__ = "0.0.0"

__all__ = [
    "__version__",
    "FeedDriveError",
    "ParameterError",
    "DataError",
    "ExcitationError",
    "NotFittedError",
    "ConvergenceWarning",
    "IOData",
    "PulseTransferFunction",
    "ARX",
    "arx",
    "RecursiveLeastSquares",
    "IV",
    "ARMAX",
    "RecursiveARMAX",
    "OutputError",
    "ARMA",
    "dds_sequence",
    "estimate_delay",
    "order_scan",
    "OrderScan",
    "RecommendationRule",
    "compare",
    "residual_analysis",
]
