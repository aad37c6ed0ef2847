"""Estimating the input delay d (b_0 .. b_{d-1} zero) from the data.

Method: fit ARX(order, d) for every candidate d = 0 .. max_delay on the same
rows, all from one factorisation (the candidates are nested: delay d drops the
input terms of lags 0 .. d-1). The delay is the largest d such that, for every
d' <= d, dropping lags 0 .. d'-1 does not make the fit significantly worse than
the fit with d = 0: the F-test p-value exceeds ``alpha``. When the d = 0 fit is
exact (the data are noise-free and of at most that order), the delay is the
largest d whose fit is still exact.
"""

from __future__ import annotations

from typing import Literal

from feeddrive.data import IOData
from feeddrive.exceptions import ParameterError
from feeddrive.ident.arx import Factorization
from feeddrive.ident.criteria import EXACT_FIT_TOL, f_pvalue
from feeddrive.ident.regressor import Initial, Layout, check_initial

__all__ = ["estimate_delay", "resolve_delay"]

#: Significance level of the F-test that a leading input coefficient is not zero.
DELAY_ALPHA = 0.01


def estimate_delay(
    data: IOData,
    order: int,
    *,
    max_delay: int | None = None,
    initial: Initial = "skip",
    alpha: float = DELAY_ALPHA,
) -> int:
    """Estimate the input delay of ``data`` for models of ``order``.

    Parameters
    ----------
    data : IOData
        The record.
    order : int
        Model order m used for the candidate fits.
    max_delay : int, optional
        Largest candidate delay [samples]; default (and at most) ``order``.
    initial : {"skip", "zero"}
        Start of the sum, as for :class:`feeddrive.ident.ARX`.
    alpha : float
        Significance level, 0 < alpha < 1.

    Returns
    -------
    int
        The delay d in samples (b_0 .. b_{d-1} are zero).
    """
    initial = check_initial(initial)
    if not 0.0 < alpha < 1.0:
        raise ParameterError(f"alpha == {alpha!r}, must be in (0, 1)")
    top = order if max_delay is None else min(max_delay, order)
    layout = Layout.delay_search(order, top)
    fac = Factorization.of(data, layout, initial)
    width0 = layout.width
    rss0 = fac.rss(width0)
    floor = EXACT_FIT_TOL**2 * float(fac.r[:, -1] @ fac.r[:, -1]) * float(fac.scale[-1]) ** 2
    chosen = 0
    for d in range(1, top + 1):
        rss = fac.rss(width0 - d)
        if rss0 <= floor:
            accept = rss <= floor
        else:
            accept = f_pvalue(rss, rss0, width0 - d, width0, fac.n_rows) > alpha
        if not accept:
            break
        chosen = d
    return chosen


def resolve_delay(
    data: IOData,
    delay: int | Literal["auto"],
    order: int,
    initial: Initial,
    max_delay: int | None = None,
) -> int:
    """``delay``, or for ``"auto"`` its estimate (models of ``order``, at most ``max_delay``)."""
    if isinstance(delay, str):
        if delay != "auto":
            raise ParameterError(f"delay == {delay!r}, must be an integer >= 0 or 'auto'")
        return estimate_delay(data, order, max_delay=max_delay, initial=initial)
    return delay
