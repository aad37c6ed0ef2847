"""The statistics of the order tests, one function per statistic.

The paper's Appendix B tests (Unbehauen and Goehring; Isermann) and the
information criteria. Each takes plain numbers or polynomials, so it can be
applied to the paper's printed figures as well as to our fits.
"""

from __future__ import annotations

import math

import numba
import numpy as np
from scipy import stats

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
    "free_run_sse",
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


# ---------------------------------------------------------------- free runs
# Several models (the columns of a_t, b_t, padded with zeros to a common order L)
# are run side by side over one input, so that one pass serves a whole scan.
# The input is indexed back to k - L, so a run from rest gets L leading zeros.

_FAST = {"reassoc", "contract"}


@numba.njit(cache=True, fastmath=_FAST, inline="always")
def _advance(acc, a_t, b_t, ring, mask, k, u):  # pragma: no cover - compiled
    """Output of every model at instant k into ``acc`` and the history ring."""
    w, nm = a_t.shape
    uk = u[k]
    for i in range(nm):
        acc[i] = b_t[0, i] * uk
    for lag in range(1, w):
        uj = u[k - lag]
        row = ring[(k - lag) & mask]
        for i in range(nm):
            acc[i] += b_t[lag, i] * uj - a_t[lag, i] * row[i]
    ring[k & mask, :] = acc


def _ring(a_t: np.ndarray) -> tuple[np.ndarray, int]:
    """History ring of the outputs (a power of two > L rows) and its index mask."""
    w, nm = a_t.shape
    size = 1 << max(w - 1, 1).bit_length()
    return np.zeros((size, nm)), size - 1


@numba.njit(cache=True, fastmath=_FAST)
def _free_run_sse(a_t, b_t, u, y, k0, ring, mask):  # pragma: no cover - compiled
    nm = a_t.shape[1]
    acc = np.empty(nm)
    sse = np.zeros(nm)
    for k in range(k0, u.size):
        _advance(acc, a_t, b_t, ring, mask, k, u)
        yk = y[k]
        for i in range(nm):
            e = yk - acc[i]
            sse[i] += e * e
    return sse


def free_run_sse(
    a_t: np.ndarray, b_t: np.ndarray, u: np.ndarray, y: np.ndarray, k0: int
) -> np.ndarray:
    """Sum over k >= k0 of (y(k) - yhat(k))^2 for each model driven by ``u`` alone.

    Model i is column i of ``a_t``/``b_t`` (shape (L + 1, n_models)). Before k0
    the simulated output is the measured one, which needs k0 >= L; k0 = 0 means
    the system at rest before the record. inf for a model whose response overflows.
    """
    w = a_t.shape[0]
    ring, mask = _ring(a_t)
    if k0 == 0:
        pad = np.zeros(w - 1)
        u, y, k0 = np.concatenate((pad, u)), np.concatenate((pad, y)), w - 1
    else:
        for lag in range(1, w):
            ring[(k0 - lag) & mask, :] = y[k0 - lag]
    sse = _free_run_sse(a_t, b_t, np.ascontiguousarray(u), np.ascontiguousarray(y), k0, ring, mask)
    return np.where(np.isfinite(sse), sse, np.inf)


#: The step responses have settled when every increment stays below this
#: fraction of the largest peak for L + 1 samples in a row.
SETTLED_TOL = 1e-12


@numba.njit(cache=True, fastmath=_FAST)
def _step_changes(a_t, b_t, u, ring, mask):  # pragma: no cover - compiled
    w, nm = a_t.shape
    acc = np.empty(nm)
    last = np.zeros(nm)
    change = np.zeros(nm)
    peak = np.zeros(nm)
    quiet = 0
    for k in range(w - 1, u.size):
        _advance(acc, a_t, b_t, ring, mask, k, u)
        top = 0.0
        moved = 0.0
        for i in range(nm):
            h = abs(acc[i])
            if not h <= peak[i]:  # also catches nan
                peak[i] = h
            top = max(top, peak[i])
            moved = max(moved, abs(acc[i] - last[i]))
            last[i] = acc[i]
        for i in range(1, nm):
            d = abs(acc[i] - acc[i - 1])
            if not d <= change[i]:
                change[i] = d
        quiet = quiet + 1 if moved <= SETTLED_TOL * top else 0
        if quiet > w:
            break
    return change, peak


def step_changes(a_t: np.ndarray, b_t: np.ndarray, n: int) -> np.ndarray:
    """Change of the unit-step response from model i-1 to model i over k = 0..n-1.

    max_k |h_i(k) - h_{i-1}(k)| / max_k |h_i(k)|; nan for the first model, inf
    where a response overflows. The run stops early once every response has
    settled (increments below SETTLED_TOL of the peak for L + 1 samples).
    """
    w = a_t.shape[0]
    ring, mask = _ring(a_t)
    step = np.concatenate((np.zeros(w - 1), np.ones(n)))
    change, peak = _step_changes(a_t, b_t, step, ring, mask)
    with np.errstate(invalid="ignore", divide="ignore"):
        rel = change / peak
    rel[~np.isfinite(rel) | ~np.isfinite(peak)] = np.inf
    rel[0] = np.nan
    return rel
