"""Compare a model's free-run response with a measured record.

This is the paper's test of a model (its Figures 2-5): drive the identified
pulse transfer function with the measured input alone, from rest, and set its
response beside the measured output. The paper judges the agreement by the
mean squared *response error* and by the phase: "the slide velocity predicted
by the model is in phase with the system slide velocity". :func:`compare`
returns those figures and the ones users know from MATLAB's ``compare``.
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import cached_property
from typing import Any

import numpy as np
from numpy.typing import NDArray
from scipy import signal

from feeddrive.exceptions import DataError, ParameterError

__all__ = ["Comparison", "compare", "turning_points"]

FloatArray = NDArray[np.float64]


def check_same_dt(model: Any, data: Any) -> None:
    """Raise DataError unless a model and a record share their sampling interval [s]."""
    if not np.isclose(float(model.dt), float(data.dt), rtol=1e-9, atol=0.0):
        raise DataError(f"model dt == {model.dt} s but data dt == {data.dt} s, must be equal")


def turning_points(y: FloatArray) -> NDArray[np.intp]:
    """Indices of the local extrema of a sampled signal.

    A turning point is a sample where the first difference changes sign;
    samples with a zero difference (a plateau) are skipped over, and the
    extremum of a plateau is its first sample. The end points are never
    turning points.

    Parameters
    ----------
    y : array_like, shape (n,)
        Sampled signal [any unit].

    Returns
    -------
    ndarray of int
        Ascending indices ``k`` with ``0 < k < n - 1``.
    """
    d = np.diff(np.asarray(y, dtype=float))
    moving = np.flatnonzero(d)
    if moving.size < 2:
        return np.empty(0, dtype=np.intp)
    slope = np.sign(d[moving])
    change = np.flatnonzero(slope[1:] != slope[:-1])
    return (moving[change] + 1).astype(np.intp)


@dataclass(frozen=True, eq=False)
class Comparison:
    """A model's simulated response beside the measured output of one record.

    Built by :func:`compare`; every statistic is a cached property. The error
    is ``e = y - y_model``, in the unit of the record's output.

    Attributes
    ----------
    model : object
        The model compared (a :class:`~feeddrive.ident.model.PulseTransferFunction`
        or anything with ``simulate(u)`` and ``dt``).
    data : object
        The record (an :class:`~feeddrive.IOData` or anything with ``u``,
        ``y`` and ``dt``).
    y_model : ndarray, shape (n,)
        The model's response to ``data.u`` from rest [unit of y].
    max_lag : int
        Largest lag searched for the cross-correlation peak [samples].
    polarity_tol : float
        Dead band of the polarity test, as a fraction of ``max |y|``.
    """

    model: Any
    data: Any
    y_model: FloatArray
    max_lag: int
    polarity_tol: float

    @property
    def dt(self) -> float:
        """Sampling interval [s]."""
        return float(self.data.dt)

    @cached_property
    def t(self) -> FloatArray:
        """Sample instants ``k * dt`` [s]."""
        return np.arange(self.y.size, dtype=np.float64) * np.float64(self.dt)

    @cached_property
    def u(self) -> FloatArray:
        """Measured input [unit of u]."""
        return np.asarray(self.data.u, dtype=float)

    @cached_property
    def y(self) -> FloatArray:
        """Measured output [unit of y]."""
        return np.asarray(self.data.y, dtype=float)

    @cached_property
    def error(self) -> FloatArray:
        """Response error ``y - y_model`` per sample [unit of y]."""
        return self.y - self.y_model

    @cached_property
    def response_error(self) -> float:
        """Mean of the squared response error per sampling instant [unit of y squared].

        The paper's "average of the squared response error", ``Er``.
        """
        return float(np.mean(self.error**2))

    @cached_property
    def relative_error(self) -> float:
        """RMS response error over the RMS measured output (dimensionless)."""
        return float(np.sqrt(self.response_error / np.mean(self.y**2)))

    @cached_property
    def fit_percent(self) -> float:
        """Normalised-RMSE fit, ``100 (1 - ||e|| / ||y - mean(y)||)`` [%].

        As MATLAB's ``compare`` reports it: 100 is a perfect fit, 0 is no
        better than the mean of the output, and it is negative when worse.
        """
        spread = np.linalg.norm(self.y - self.y.mean())
        return float(100.0 * (1.0 - np.linalg.norm(self.error) / spread))

    @cached_property
    def peak_error(self) -> float:
        """Largest absolute response error [unit of y]."""
        return float(np.max(np.abs(self.error)))

    @cached_property
    def lag(self) -> int:
        """Lag of the model behind the record at the best cross-correlation [samples].

        The shift ``l`` (``|l| <= max_lag``) that maximises
        ``sum_k (y_model[k + l] - mean) (y[k] - mean)``: positive when the
        model's response comes late, zero when the two are in phase.
        """
        ym = self.y_model - self.y_model.mean()
        yc = self.y - self.y.mean()
        corr = signal.correlate(ym, yc, mode="full")
        lags = signal.correlation_lags(ym.size, yc.size, mode="full")
        window = np.abs(lags) <= self.max_lag
        return int(lags[window][np.argmax(corr[window])])

    @property
    def lag_s(self) -> float:
        """:attr:`lag` as a time [s]."""
        return self.lag * self.dt

    @cached_property
    def turning_points(self) -> NDArray[np.intp]:
        """Indices of the turning points (local extrema) of the measured output."""
        return turning_points(self.y)

    @cached_property
    def polarity_agrees(self) -> NDArray[np.bool_]:
        """Whether the model's output has the record's sign at each turning point.

        One entry per :attr:`turning_points`. A point disagrees only when the
        measured and model outputs there have opposite signs, each beyond the
        dead band ``polarity_tol * max |y|``; inside the band the sign is
        taken as undetermined and the point agrees.
        """
        band = self.polarity_tol * np.max(np.abs(self.y))
        k = self.turning_points

        def sign(v: FloatArray) -> FloatArray:
            return np.where(np.abs(v) > band, np.sign(v), 0.0)

        return sign(self.y[k]) * sign(self.y_model[k]) >= 0.0

    @property
    def polarity_ok(self) -> bool:
        """True when the model has the record's polarity at every turning point."""
        return bool(np.all(self.polarity_agrees))

    def to_dict(self) -> dict[str, float | int | bool]:
        """The scalar statistics, JSON-ready, in the record's units."""
        return {
            "response_error": self.response_error,
            "relative_error": self.relative_error,
            "fit_percent": self.fit_percent,
            "peak_error": self.peak_error,
            "lag_samples": self.lag,
            "turning_points": int(self.turning_points.size),
            "polarity_disagreements": int(np.count_nonzero(~self.polarity_agrees)),
        }


def compare(
    model: Any,
    data: Any,
    *,
    max_lag: int | None = None,
    polarity_tol: float = 0.01,
) -> Comparison:
    """Simulate a model on a record's input and compare it with the record's output.

    The model runs free from rest on ``data.u`` (``model.simulate``); no
    measured output enters its response, so this is the paper's response
    error, not the one-step equation error (see
    :func:`feeddrive.validate.residual_analysis` for that).

    Parameters
    ----------
    model : PulseTransferFunction
        Identified model, or anything with ``simulate(u) -> y`` and ``dt`` [s].
    data : IOData
        Validation record, or anything with arrays ``u``, ``y`` and ``dt`` [s].
    max_lag : int, optional
        Largest shift searched for the cross-correlation peak [samples];
        default a quarter of the record.
    polarity_tol : float, default 0.01
        Dead band of the polarity test as a fraction of ``max |y|``: signs of
        smaller values are not judged.

    Returns
    -------
    Comparison
        Immutable result with the model's response and the statistics.

    Raises
    ------
    DataError
        If the sampling intervals differ, the output is constant or the
        model's response has the wrong length or is not finite.
    ParameterError
        If ``max_lag`` is negative or ``polarity_tol`` is outside [0, 1).
    """
    check_same_dt(model, data)
    y = np.asarray(data.y, dtype=float)
    if np.ptp(y) == 0.0:
        raise DataError("data.y is constant, a response cannot be compared with it")
    if max_lag is None:
        max_lag = y.size // 4
    if max_lag < 0:
        raise ParameterError(f"max_lag == {max_lag}, must be >= 0")
    if not 0.0 <= polarity_tol < 1.0:
        raise ParameterError(f"polarity_tol == {polarity_tol}, must be in [0, 1)")
    y_model = np.array(model.simulate(np.asarray(data.u, dtype=float)), dtype=float)
    if y_model.shape != y.shape or not np.all(np.isfinite(y_model)):
        raise DataError(
            f"the model's response has shape {y_model.shape} or non-finite values, "
            f"expected {y.shape} finite samples"
        )
    y_model.setflags(write=False)
    return Comparison(model, data, y_model, int(max_lag), float(polarity_tol))
