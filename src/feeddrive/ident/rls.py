"""Recursive least squares, the paper's Appendix A, in Bierman's UD form.

Per instant k, with regressor phi(k) and forgetting factor lambda:

    e(k)     = y(k) - phi(k)^T x(k-1)
    L(k)     = P(k-1) phi(k) / (lambda + phi(k)^T P(k-1) phi(k))
    x(k)     = x(k-1) + L(k) e(k)
    P(k)     = (P(k-1) - L(k) phi(k)^T P(k-1)) / lambda,      P(start) = alpha I

P is carried as U diag(D) U^T (U unit upper triangular, D > 0) and updated by
Bierman's algorithm, which keeps P symmetric positive definite in long runs
where the plain update loses it to rounding. With a large alpha and lambda = 1
the estimate converges to the batch least-squares one (:class:`ARX`) on the
same rows: x = (A^T A + I/alpha)^-1 A^T y.
"""

from __future__ import annotations

from typing import Literal

import numba
import numpy as np

from feeddrive.data import IOData
from feeddrive.exceptions import ParameterError
from feeddrive.ident.base import Estimator
from feeddrive.ident.covariance import rls_covariance
from feeddrive.ident.delay import resolve_delay
from feeddrive.ident.model import PulseTransferFunction
from feeddrive.ident.regressor import INPUT, Initial, Layout, check_data, check_initial

__all__ = ["RecursiveLeastSquares"]


@numba.njit(cache=True)
def _bierman(u, y, kinds, lags, k0, theta, U, D, lam, history):  # pragma: no cover - compiled
    p = theta.size
    phi = np.empty(p)
    f = np.empty(p)
    g = np.empty(p)
    gain = np.empty(p)
    for k in range(k0, y.size):
        for j in range(p):
            idx = k - lags[j]
            if idx < 0:
                phi[j] = 0.0
            elif kinds[j] == INPUT:
                phi[j] = u[idx]
            else:
                phi[j] = -y[idx]
        for j in range(p):  # f = U^T phi, g = D f
            s = phi[j]
            for i in range(j):
                s += U[i, j] * phi[i]
            f[j] = s
            g[j] = D[j] * s
        beta = lam
        for j in range(p):
            beta_prev = beta
            beta = beta_prev + f[j] * g[j]
            D[j] *= beta_prev / (beta * lam)
            mu = -f[j] / beta_prev
            for i in range(j):
                uij = U[i, j]
                U[i, j] = uij + gain[i] * mu
                gain[i] += uij * g[j]
            gain[j] = g[j]
        e = y[k]
        for j in range(p):
            e -= phi[j] * theta[j]
        e /= beta
        for j in range(p):
            theta[j] += gain[j] * e
        if history.shape[0]:
            history[k - k0, :] = theta


def check_recursion(alpha: float, forgetting: float) -> None:
    """Refuse an initial covariance scale ``alpha`` <= 0 and a forgetting factor outside (0, 1]."""
    if not (np.isfinite(alpha) and alpha > 0):
        raise ParameterError(f"alpha == {alpha!r}, must be a positive finite number")
    if not 0 < forgetting <= 1:
        raise ParameterError(f"forgetting == {forgetting!r}, must be in (0, 1]")


class RecursiveLeastSquares(Estimator):
    """Recursive equation-error least squares for the pulse transfer function of eq. (2).

    Parameters
    ----------
    order : int
        Model order m >= 1.
    delay : int or "auto"
        Input delay d in samples (b_0 .. b_{d-1} zero), 0 <= d <= m.
    initial : {"skip", "zero"}
        First instant, as for :class:`ARX`: ``"zero"`` runs from k = 0 with
        earlier samples zero; ``"skip"`` from k = m.
    alpha : float
        Initial covariance P = alpha I (> 0); large means little confidence in
        the initial estimate x = 0.
    forgetting : float
        Forgetting factor lambda, 0 < lambda <= 1 (1: none; the memory is about
        1/(1 - lambda) samples).
    keep_history : bool
        Keep the estimate after every instant in ``history_``.

    Attributes
    ----------
    coef_ : ndarray
        Final parameters, in the regressor order of :class:`ARX`.
    model_ : PulseTransferFunction
        The final model; its ``covariance`` is P scaled by the residual
        variance (:func:`feeddrive.ident.covariance.recursive_covariance`).
    covariance_ : ndarray
        Final P = U diag(D) U^T.
    delay_ : int
        The delay used.
    n_rows_ : int
        Instants processed.
    history_ : ndarray, shape (n_rows_, n_params)
        The estimate after each instant (only with ``keep_history=True``).
    """

    def __init__(
        self,
        order: int = 1,
        delay: int | Literal["auto"] = 1,
        initial: Initial = "skip",
        alpha: float = 1e6,
        forgetting: float = 1.0,
        keep_history: bool = False,
    ) -> None:
        self.order = order
        self.delay = delay
        self.initial = initial
        self.alpha = alpha
        self.forgetting = forgetting
        self.keep_history = keep_history

    def fit(self, data: IOData) -> RecursiveLeastSquares:
        """Run the recursion over ``data`` from x = 0, P = alpha I; return ``self``."""
        initial = check_initial(self.initial)
        check_recursion(self.alpha, self.forgetting)
        delay = resolve_delay(data, self.delay, self.order, initial)
        layout = Layout.arx(self.order, delay)
        k0 = check_data(data, initial, layout.max_lag, layout.width)
        p = layout.width
        theta = np.zeros(p)
        U = np.eye(p)
        D = np.full(p, float(self.alpha))
        history = np.empty((len(data) - k0 if self.keep_history else 0, p))
        _bierman(
            data.u,
            data.y,
            layout.kinds,
            layout.lags,
            k0,
            theta,
            U,
            D,
            float(self.forgetting),
            history,
        )
        self.coef_ = theta
        self.covariance_ = (U * D) @ U.T
        self.model_ = PulseTransferFunction(
            *layout.polynomials(theta, self.order),
            delay,
            dt=data.dt,
            covariance=rls_covariance(
                data, layout, k0, theta, self.covariance_, float(self.forgetting)
            ),
            covariance_method="classical",
        )
        self.delay_ = delay
        self.n_rows_ = len(data) - k0
        if self.keep_history:
            self.history_ = history
        return self
