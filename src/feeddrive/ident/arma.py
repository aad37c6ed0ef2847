"""ARMA time-series models of output-only signals, and the dynamic-data-system sequence.

A y = C e, e white: vibration, cutting force, following error, recorded
without a measured input. The estimate is the one of :mod:`feeddrive.ident.armax`
without the B columns: extended least squares, then the prediction-error
refinement. The dynamic-data-system approach (Pandit and Wu) fits the
sequence ARMA(2n, 2n-1), n = 1, 2, ..., on the same rows and stops at the
first n for which going to n + 1 does not lower the residual sum of squares
significantly (F-test at level ``alpha``):

    F = ((RSS_n - RSS_{n+1}) / 4) / (RSS_{n+1} / (N - p_{n+1}))

with p_n = 4n - 1 parameters.
"""

from __future__ import annotations

import warnings
from collections.abc import Mapping
from dataclasses import dataclass
from types import MappingProxyType

import numpy as np
import pandas as pd

from feeddrive.data import IOData
from feeddrive.exceptions import ConvergenceWarning, DataError, ParameterError
from feeddrive.ident import criteria
from feeddrive.ident.armax import check_degree, fit_noise_model, noise_transfer
from feeddrive.ident.base import Estimator
from feeddrive.ident.iv import check_iterations
from feeddrive.ident.lagged import check_one_experiment, root_radius
from feeddrive.ident.model import PulseTransferFunction
from feeddrive.ident.regressor import OUTPUT, Layout

__all__ = ["ARMA", "DDSSequence", "dds_sequence"]


def _series(y: np.ndarray | IOData, dt: float | None) -> tuple[np.ndarray, float]:
    """The samples and dt [s] of an output-only signal (an array with ``dt``, or a record)."""
    if isinstance(y, IOData):
        check_one_experiment(y, "ARMA")
        return y.y, y.dt
    arr = np.asarray(y, dtype=float)
    if arr.ndim != 1 or not np.isfinite(arr).all():
        raise DataError(f"the series must be 1-D and finite, got shape {arr.shape}")
    if dt is None or not (np.isfinite(dt) and dt > 0):
        raise DataError(f"dt == {dt!r}, must be a positive sampling interval [s]")
    if not arr.any():
        raise DataError("the series is zero throughout: there is nothing to fit")
    return arr, float(dt)


def _ar_layout(na: int) -> Layout:
    return Layout(np.full(na, OUTPUT, dtype=np.int64), np.arange(1, na + 1, dtype=np.int64))


class ARMA(Estimator):
    """ARMA(na, nc) model A y = C e of an output-only signal.

    Parameters
    ----------
    order : int
        Degree na >= 1 of A.
    noise_order : int
        Degree nc >= 1 of C.
    refine : bool
        Refine the extended-LS estimate by prediction-error least squares.
    max_iter, tol, max_nfev
        As for :class:`ARMAX`.

    Attributes
    ----------
    model_ : PulseTransferFunction
        C/A, from the white noise to the signal (delay 0, padded to the larger degree).
    a_, c_ : ndarray
        [1, a_1, ..., a_na] and [1, c_1, ..., c_nc] (C's roots inside the unit circle).
    resid_ : ndarray
        One-step prediction error over the rows of the fit [signal unit].
    rss_ : float
        Its sum of squares [signal unit^2].
    noise_variance_ : float
        Its mean square [signal unit^2].
    n_params_, n_rows_, n_iter_ : int
    converged_ : bool
    reason_ : str
    """

    def __init__(
        self,
        order: int = 2,
        noise_order: int = 1,
        refine: bool = True,
        max_iter: int = 50,
        tol: float = 1e-8,
        max_nfev: int = 100,
    ) -> None:
        self.order = order
        self.noise_order = noise_order
        self.refine = refine
        self.max_iter = max_iter
        self.tol = tol
        self.max_nfev = max_nfev

    def fit(self, y: np.ndarray | IOData, *, dt: float | None = None, first_row: int = 0) -> ARMA:
        """Fit the series ``y`` (samples every ``dt`` [s], or a record's output); return ``self``.

        ``first_row`` is the first instant of the sum (0: samples before the
        record zero); it must be at least the largest lag to use measured samples only.

        Raises
        ------
        DataError
            If the series is too short for the number of parameters.
        """
        series, step = _series(y, dt)
        na = check_degree("order", self.order)
        nc = check_degree("noise_order", self.noise_order)
        max_iter, tol = check_iterations(self.max_iter, self.tol)
        max_nfev, _ = check_iterations(self.max_nfev, self.tol)
        p = na + nc
        rows = series.size - first_row
        if first_row < 0 or rows <= p:
            raise DataError(
                f"the series has {series.size} samples, {rows} rows from {first_row}: an "
                f"ARMA({na}, {nc}) model with {p} parameters needs at least {p + 1}"
            )
        fit = fit_noise_model(
            _ar_layout(na),
            nc,
            None,
            series,
            first_row,
            refine=bool(self.refine),
            max_iter=max_iter,
            tol=tol,
            max_nfev=max_nfev,
        )
        if not fit.converged:
            warnings.warn(f"ARMA: {fit.reason}", ConvergenceWarning, stacklevel=2)
        self.a_ = np.concatenate(([1.0], fit.theta[:na]))
        self.c_ = fit.c
        self.model_ = noise_transfer(self.a_, self.c_, step)
        self.resid_ = fit.resid
        self.rss_ = float(fit.resid @ fit.resid)
        self.noise_variance_ = self.rss_ / fit.resid.size
        self.n_params_ = p
        self.n_rows_ = rows
        self.n_iter_ = fit.n_iter
        self.converged_ = fit.converged
        self.reason_ = fit.reason
        return self


@dataclass(frozen=True, eq=False)
class DDSSequence:
    """The ARMA(2n, 2n-1) sequence and its F-tests (:func:`dds_sequence`).

    Attributes
    ----------
    table : pandas.DataFrame
        Index ``n``; columns ``na``, ``nc``, ``n_params``, ``rss``
        [signal unit^2], ``aic``, ``bic``, ``f_pvalue`` (of ARMA(2n, 2n-1)
        against ARMA(2n+2, 2n+1); nan for the last n), ``converged`` (whether
        the fit converged; see the model's ``reason_`` if not) and ``c_radius``
        (largest |root| of C: the models above the adequate one often cancel a
        pole against a zero near the unit circle, so their non-convergence and
        unit-root warnings are recorded here instead of raised).
    models : Mapping[int, ARMA]
        The fitted model of each n.
    adequate_n : int or None
        The first n whose next model is no significant improvement; None if
        every step of the sequence was significant.
    reason : str
        The verdict in one line.
    """

    table: pd.DataFrame
    models: Mapping[int, ARMA]
    adequate_n: int | None
    reason: str

    @property
    def adequate(self) -> PulseTransferFunction:
        """C/A of the adequate model (ParameterError if none was found)."""
        if self.adequate_n is None:
            raise ParameterError(f"no adequate ARMA(2n, 2n-1) model: {self.reason}")
        return self.models[self.adequate_n].model_


def dds_sequence(
    y: np.ndarray | IOData, *, dt: float | None = None, max_n: int = 5, alpha: float = 0.05
) -> DDSSequence:
    """Fit ARMA(2n, 2n-1) for n = 1 .. ``max_n`` on the same rows and F-test each step.

    Parameters
    ----------
    y : ndarray or IOData
        The output-only signal (with ``dt`` [s]), or a record whose output is used.
    dt : float, optional
        Sampling interval [s] of an array ``y``.
    max_n : int
        Largest n (the largest model is ARMA(2 max_n, 2 max_n - 1)).
    alpha : float
        Level of the F-test, 0 < alpha < 1.

    Returns
    -------
    DDSSequence
    """
    series, step = _series(y, dt)
    max_n = check_degree("max_n", max_n)
    if max_n < 2:
        raise ParameterError(f"max_n == {max_n}, must be >= 2: the F-test compares two models")
    if not 0.0 < alpha < 1.0:
        raise ParameterError(f"alpha == {alpha!r}, must be in (0, 1)")
    first = 2 * max_n
    models = {}
    for n in range(1, max_n + 1):
        with warnings.catch_warnings():  # recorded in the columns "converged" and "c_radius"
            warnings.simplefilter("ignore", ConvergenceWarning)
            warnings.simplefilter("ignore", RuntimeWarning)
            models[n] = ARMA(order=2 * n, noise_order=2 * n - 1).fit(
                series, dt=step, first_row=first
            )
    rows = series.size - first
    rss = np.array([models[n].rss_ for n in models])
    p = np.array([models[n].n_params_ for n in models])
    f_p = [
        criteria.f_pvalue(rss[i], rss[i + 1], int(p[i]), int(p[i + 1]), rows)
        for i in range(max_n - 1)
    ] + [np.nan]
    table = pd.DataFrame(
        {
            "na": 2 * np.arange(1, max_n + 1),
            "nc": 2 * np.arange(1, max_n + 1) - 1,
            "n_params": p,
            "rss": rss,
            "aic": [criteria.aic(r / rows, rows, int(k)) for r, k in zip(rss, p, strict=True)],
            "bic": [criteria.bic(r / rows, rows, int(k)) for r, k in zip(rss, p, strict=True)],
            "f_pvalue": f_p,
            "converged": [models[n].converged_ for n in models],
            "c_radius": [root_radius(models[n].c_) for n in models],
        },
        index=pd.Index(range(1, max_n + 1), name="n"),
    )
    insignificant = [n for n, pv in zip(table.index, f_p, strict=True) if pv >= alpha]
    if insignificant:
        n = int(insignificant[0])
        reason = (
            f"ARMA({2 * n}, {2 * n - 1}) is adequate: ARMA({2 * n + 2}, {2 * n + 1}) lowers the "
            f"RSS insignificantly (F-test p = {f_p[n - 1]:.3g} >= {alpha:g})"
        )
        return DDSSequence(table, MappingProxyType(models), n, reason)
    reason = f"every step up to ARMA({2 * max_n}, {2 * max_n - 1}) is significant at {alpha:g}"
    return DDSSequence(table, MappingProxyType(models), None, reason)
