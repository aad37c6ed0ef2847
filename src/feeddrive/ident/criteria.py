"""The statistics of the order tests, one function per statistic.

The paper's Appendix B tests (Unbehauen and Goehring; Isermann) and the
information criteria. Each takes plain numbers or polynomials, so it can be
applied to the paper's printed figures as well as to our fits.
"""

from __future__ import annotations

import math
from collections.abc import Iterable
from typing import NamedTuple

import numba
import numpy as np
from scipy import stats

from feeddrive.exceptions import ParameterError

__all__ = [
    "EXACT_FIT_TOL",
    "a_tilde",
    "pole_zero_distance",
    "aic",
    "bic",
    "fpe",
    "f_pvalue",
    "log_determinant",
    "condition_number",
    "ErrorSums",
    "error_sums",
    "step_changes",
]

#: An equation error whose rms is below this fraction of the output's rms is an
#: exact fit (the data are exactly of that order, up to rounding).
EXACT_FIT_TOL = 1e-10


def a_tilde(a: np.ndarray, b: np.ndarray) -> float:
    """Isermann's integral measure of the step response, in sampling intervals.

    A-tilde = sum_k (1 - h(k)/h(inf)) = sum(i b_i)/sum(b_i) - sum(i a_i)/sum(a_i),
    a_0 = 1, b_i indexed by its lag (so the delay counts). nan if the steady-state
    gain is zero or infinite. For an unstable model the closed form is reported
    although the sum diverges.
    """
    a = np.asarray(a, dtype=float)
    b = np.asarray(b, dtype=float)
    sa, sb = a.sum(), b.sum()
    if sa == 0.0 or sb == 0.0:
        return math.nan
    return float(np.arange(b.size) @ b / sb - np.arange(a.size) @ a / sa)


def pole_zero_distance(poles: np.ndarray, zeros: np.ndarray) -> float:
    """Smallest distance in the z-plane between a pole and a zero (nan without zeros)."""
    if len(poles) == 0 or len(zeros) == 0:
        return math.nan
    return float(np.abs(np.subtract.outer(np.asarray(poles), np.asarray(zeros))).min())


def _log_loss(loss: float) -> float:
    return math.log(loss) if loss > 0 else -math.inf


def aic(loss: float, n: int, p: int) -> float:
    """Akaike's AIC n ln(V) + 2 p: V mean squared equation error, n instants, p parameters."""
    return n * _log_loss(loss) + 2 * p


def bic(loss: float, n: int, p: int) -> float:
    """Schwarz's BIC (Rissanen's MDL): n ln(V) + p ln(n)."""
    return n * _log_loss(loss) + p * math.log(n)


def fpe(loss: float, n: int, p: int) -> float:
    """Akaike's final prediction error V (n + p)/(n - p) [output unit^2]."""
    return loss * (n + p) / (n - p)


def f_pvalue(rss_small: float, rss_big: float, p_small: int, p_big: int, n: int) -> float:
    """p-value of the F-test that the larger of two nested models is no better.

    F = ((RSS_small - RSS_big)/(p_big - p_small)) / (RSS_big/(n - p_big)).
    0 when the larger model fits exactly and the smaller does not, 1 when
    neither improves.
    """
    gain = max(rss_small - rss_big, 0.0)
    if rss_big <= 0.0:
        return 0.0 if gain > 0 else 1.0
    f = (gain / (p_big - p_small)) / (rss_big / (n - p_big))
    return float(stats.f.sf(f, p_big - p_small, n - p_big))


def log_determinant(singular_values: np.ndarray) -> float:
    """ln det(M) for M = A^T A from the singular values of A (-inf if singular)."""
    s = np.asarray(singular_values)
    return -math.inf if s.min() <= 0 else float(2.0 * np.log(s).sum())


def condition_number(singular_values: np.ndarray) -> float:
    """cond(M) = (s_max/s_min)^2 for M = A^T A (inf if singular)."""
    s = np.asarray(singular_values)
    return math.inf if s.min() <= 0 else float((s.max() / s.min()) ** 2)


# ------------------------------------------------------ models side by side
# Several models (the columns of a_t, b_t, padded with zeros to a common order L)
# are run over one record together, so that one pass serves a whole scan. The
# kernels walk the record in blocks of BLOCK instants: each model's terms are
# summed over a whole block at a time (loops the compiler vectorises, on data in
# cache), and the last values of a block are kept at the front of its buffer
# for the next one. Lags reach back to k - L, so a record from rest gets L
# leading zeros.
#
# The response error needs no simulation of its own: with yhat the model driven
# by u alone (the measured output before the first instant), r = y - yhat obeys
# A r = A y - B u = e, the equation error, with r = 0 before the first instant.
# So r is e filtered by 1/A, computed directly rather than as the small
# difference of two large signals.

_FAST = {"reassoc", "contract"}
#: Instants per block of the kernels (a block of every model's values stays in cache).
BLOCK = 512


def _from_rest(x: np.ndarray, lags: int) -> np.ndarray:
    """``x`` behind ``lags`` zeros: the samples before the record of a system at rest."""
    return np.concatenate((np.zeros(lags), x))


@numba.njit(cache=True, fastmath=_FAST)
def _input_terms(out, b, u, start):  # pragma: no cover - compiled
    """out[t] = B u(k) = sum_lag b[lag] u(k - lag) at the instants k = start + t.

    Needs start >= L. Loops over t on contiguous arrays: vectorised. Zero
    coefficients (the padding and the delay) are skipped.
    """
    out[:] = 0.0
    for lag in range(b.size):
        if b[lag] != 0.0:
            ul = u[start - lag :]
            for t in range(out.size):
                out[t] += b[lag] * ul[t]


@numba.njit(cache=True, fastmath=_FAST)
def _equation_errors(out, a, b, u, y, start):  # pragma: no cover - compiled
    """out[t] = A y(k) - B u(k) = y(k) - yhat(k|k-1) at the instants k = start + t.

    As :func:`_input_terms`, both polynomials in one pass over the block.
    """
    out[:] = 0.0
    for lag in range(a.size):
        if a[lag] != 0.0 or b[lag] != 0.0:
            yl = y[start - lag :]
            ul = u[start - lag :]
            for t in range(out.size):
                out[t] += a[lag] * yl[t] - b[lag] * ul[t]


@numba.njit(cache=True, fastmath=_FAST)
def _all_pole(a_rev, order, x, x0, out, hist, nb):  # pragma: no cover - compiled
    """out[i, hist + t] = x[i, x0 + t] - sum_l a_l out[i, hist + t - l], t < nb: x / A.

    ``out[i, :hist]`` holds model i's previous outputs; ``a_rev[i, :order[i]]``
    is its a_m .. a_1 (the oldest lag first). The models are interleaved, so
    that their recursions overlap. ``x`` may be ``out`` itself (x0 = hist).
    """
    for t in range(nb):
        for i in range(out.shape[0]):
            m = order[i]
            coef = a_rev[i, :m]
            past = out[i, hist + t - m : hist + t]
            s = x[i, x0 + t]
            for j in range(m):
                s -= coef[j] * past[j]
            out[i, hist + t] = s


@numba.njit(cache=True, fastmath=_FAST)
def _keep_last(buf, hist, nb):  # pragma: no cover - compiled
    """Move columns nb .. nb + hist - 1 of ``buf`` to its front (the next block's history)."""
    for i in range(buf.shape[0]):
        for t in range(hist):
            buf[i, t] = buf[i, nb + t]


def _recursions(a_t: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Each model's order (its last nonzero a_i) and its a_m .. a_1 as a row, zero-padded."""
    w, nm = a_t.shape
    nonzero = a_t[1:] != 0.0
    order = np.where(nonzero.any(axis=0), w - 1 - np.argmax(nonzero[::-1], axis=0), 0)
    a_rev = np.zeros((nm, w - 1))
    for i, m in enumerate(order):
        a_rev[i, :m] = a_t[m:0:-1, i]
    return a_rev, order


@numba.njit(cache=True, fastmath=_FAST)
def _lag_products(row, max_lag, nb, sums):  # pragma: no cover - compiled
    """sums[l] += sum_t e(t) e(t - l), l = 0..max_lag, over the ``nb`` new errors.

    ``row`` holds the previous ``max_lag`` errors, then the new ones.
    """
    cur = row[max_lag : max_lag + nb]
    for lag in range(max_lag + 1):
        past = row[max_lag - lag : max_lag - lag + nb]
        s = 0.0
        for t in range(nb):
            s += cur[t] * past[t]
        sums[lag] += s


@numba.njit(cache=True, fastmath=_FAST)
def _error_sums(a_t, b_t, a_rev, order, u, y, k0, e_buf, r_buf, lag_sums, sse):  # pragma: no cover
    """One record into the sums; ``e_buf``/``r_buf`` hold the previous errors (see error_sums)."""
    nm, width = e_buf.shape
    max_lag = lag_sums.shape[1] - 1
    hist = a_t.shape[0] - 1
    for start in range(k0, u.size, width - max_lag):
        nb = min(width - max_lag, u.size - start)
        for i in range(nm):
            _equation_errors(e_buf[i, max_lag : max_lag + nb], a_t[:, i], b_t[:, i], u, y, start)
            _lag_products(e_buf[i], max_lag, nb, lag_sums[i])
        _all_pole(a_rev, order, e_buf, max_lag, r_buf, hist, nb)
        for i in range(nm):
            r = r_buf[i, hist : hist + nb]
            s = 0.0
            for t in range(nb):
                s += r[t] * r[t]
            sse[i] += s
        _keep_last(e_buf, max_lag, nb)
        _keep_last(r_buf, hist, nb)


class ErrorSums(NamedTuple):
    """The sums over a record of every model's errors (see :func:`error_sums`).

    Attributes
    ----------
    lag_sums : ndarray, shape (n_models, max_lag + 1)
        sum_k e_i(k) e_i(k - l) of the equation error at lags l = 0..max_lag:
        the sum of squares, then (divided by it) the normalised autocorrelation.
    response_sse : ndarray, shape (n_models,)
        sum_k (y(k) - yhat_i(k))^2 with yhat_i model i driven by the input alone
        (inf where the response overflows).
    """

    lag_sums: np.ndarray
    response_sse: np.ndarray


def error_sums(
    a_t: np.ndarray,
    b_t: np.ndarray,
    records: Iterable[tuple[np.ndarray, np.ndarray]],
    k0: int,
    max_lag: int,
) -> ErrorSums:
    """Equation and response errors of several models over the instants k >= k0, in one pass.

    Model i's equation error is e_i(k) = y(k) - yhat_i(k|k-1) = A_i y(k) - B_i u(k).
    The response error restarts with each record; for the lag sums the
    records' equation errors are taken one after another, as one sequence.

    Parameters
    ----------
    a_t, b_t : ndarray, shape (L + 1, n_models)
        Model i's A and B (lag order, zero-padded) in column i.
    records : iterable of (u, y)
        Input and output of each record (experiment).
    k0 : int
        First instant of each record in the sums. Before it the free-run output
        is the measured one, which needs k0 >= L; k0 = 0 means the system at
        rest before each record (samples before it zero).
    max_lag : int
        Largest lag of the lag sums.

    Returns
    -------
    ErrorSums
    """
    hist = a_t.shape[0] - 1
    if 0 < k0 < hist:
        raise ParameterError(f"k0 == {k0}: the free runs need k0 = 0 or k0 >= {hist} (the order)")
    a_rev, order = _recursions(a_t)
    e_buf = np.zeros((a_t.shape[1], max_lag + BLOCK))
    r_buf = np.empty((a_t.shape[1], hist + BLOCK))
    lag_sums = np.zeros((a_t.shape[1], max_lag + 1))
    r_sse = np.zeros(a_t.shape[1])
    for u, y in records:
        start = k0
        if k0 == 0:
            u, y, start = _from_rest(u, hist), _from_rest(y, hist), hist
        u, y = np.ascontiguousarray(u), np.ascontiguousarray(y)
        r_buf[:, :hist] = 0.0  # r = y - yhat = 0 before k0: the free run starts from y
        _error_sums(a_t, b_t, a_rev, order, u, y, start, e_buf, r_buf, lag_sums, r_sse)
    return ErrorSums(lag_sums, np.where(np.isfinite(r_sse), r_sse, np.inf))


#: The step responses have settled when every increment stays below this
#: fraction of the largest peak for L + 1 samples in a row.
SETTLED_TOL = 1e-12


@numba.njit(cache=True, fastmath=_FAST)
def _step_changes(b_t, a_rev, order, u, buf):  # pragma: no cover - compiled
    hist = b_t.shape[0] - 1
    nm, width = buf.shape
    last = np.zeros(nm)
    change = np.zeros(nm)
    peak = np.zeros(nm)
    quiet = 0
    for start in range(hist, u.size, width - hist):
        nb = min(width - hist, u.size - start)
        for i in range(nm):
            _input_terms(buf[i, hist : hist + nb], b_t[:, i], u, start)
        _all_pole(a_rev, order, buf, hist, buf, hist, nb)
        for t in range(hist, hist + nb):
            top = 0.0
            moved = 0.0
            for i in range(nm):
                h = buf[i, t]
                if not abs(h) <= peak[i]:  # also catches nan
                    peak[i] = abs(h)
                top = max(top, peak[i])
                moved = max(moved, abs(h - last[i]))
                last[i] = h
            for i in range(1, nm):
                d = abs(buf[i, t] - buf[i - 1, t])
                if not d <= change[i]:
                    change[i] = d
            quiet = quiet + 1 if moved <= SETTLED_TOL * top else 0
            if quiet > hist + 1:
                return change, peak
        _keep_last(buf, hist, nb)
    return change, peak


def step_changes(a_t: np.ndarray, b_t: np.ndarray, n: int) -> np.ndarray:
    """Change of the unit-step response from model i-1 to model i over k = 0..n-1.

    max_k |h_i(k) - h_{i-1}(k)| / max_k |h_i(k)|; nan for the first model, inf
    where a response overflows. The run stops early once every response has
    settled (increments below SETTLED_TOL of the peak for L + 1 samples).
    """
    hist = a_t.shape[0] - 1
    a_rev, order = _recursions(a_t)
    buf = np.zeros((a_t.shape[1], hist + BLOCK))
    change, peak = _step_changes(b_t, a_rev, order, _from_rest(np.ones(n), hist), buf)
    with np.errstate(invalid="ignore", divide="ignore"):
        rel = change / peak
    rel[~np.isfinite(rel) | ~np.isfinite(peak)] = np.inf
    rel[0] = np.nan
    return rel
