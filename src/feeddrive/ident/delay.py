"""Estimating the input delay d (b_0 .. b_{d-1} zero) from the data.

Two documented methods.

``method="ftest"`` (the default): fit ARX(order, d) for every candidate
d = 0 .. max_delay on the same
rows, all from one factorisation (the candidates are nested: delay d drops the
input terms of lags 0 .. d-1). The delay is the largest d such that, for every
d' <= d, dropping lags 0 .. d'-1 does not make the fit significantly worse than
the fit with d = 0: the F-test p-value exceeds ``alpha``. When the d = 0 fit is
exact (the data are noise-free and of at most that order), the delay is the
largest d whose fit is still exact. It finds the first input lag with any
significant effect, however small.

``method="impulse"``: fit ARX(order, 0) and take the first lag at which the
impulse response reaches ``threshold`` (default 10 %) of its largest
magnitude: the dead time as read off a response, which ignores a small
leading coefficient that is significant but negligible (the DaISy dryer:
3 samples, where the F-test finds a lag-2 coefficient of 4 % of the peak).
"""

from __future__ import annotations

from typing import Literal

import numpy as np

from feeddrive.data import IOData
from feeddrive.exceptions import ExcitationError, ParameterError
from feeddrive.ident.arx import ARX, Factorization
from feeddrive.ident.criteria import EXACT_FIT_TOL, f_pvalue
from feeddrive.ident.regressor import Initial, Layout, check_initial

__all__ = ["estimate_delay", "resolve_delay"]

#: Significance level of the F-test that a leading input coefficient is not zero.
DELAY_ALPHA = 0.01
#: Fraction of the peak impulse response that marks the delay (``method="impulse"``).
IMPULSE_THRESHOLD = 0.1


def estimate_delay(
    data: IOData,
    order: int,
    *,
    max_delay: int | None = None,
    initial: Initial = "skip",
    alpha: float = DELAY_ALPHA,
    method: Literal["ftest", "impulse"] = "ftest",
    threshold: float = IMPULSE_THRESHOLD,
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
        Significance level, 0 < alpha < 1 (``method="ftest"``).
    method : {"ftest", "impulse"}
        See the module docstring.
    threshold : float
        Fraction of the peak impulse response that marks the delay, 0 < threshold < 1
        (``method="impulse"``).

    Returns
    -------
    int
        The delay d in samples (b_0 .. b_{d-1} are zero).
    """
    initial = check_initial(initial)
    if not 0.0 < alpha < 1.0:
        raise ParameterError(f"alpha == {alpha!r}, must be in (0, 1)")
    top = order if max_delay is None else min(max_delay, order)
    if method == "impulse":
        return _impulse_delay(data, order, top, initial, threshold)
    if method != "ftest":
        raise ParameterError(f"method == {method!r}, must be 'ftest' or 'impulse'")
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


def _impulse_delay(data: IOData, order: int, top: int, initial: Initial, threshold: float) -> int:
    """First lag (at most ``top``) where the ARX(order, 0) impulse response reaches
    ``threshold`` of its peak magnitude."""
    if not 0.0 < threshold < 1.0:
        raise ParameterError(f"threshold == {threshold!r}, must be in (0, 1)")
    model = ARX(order=order, delay=0, initial=initial).fit(data).model_
    h = np.abs(model.impulse(max(4 * order, top + 1, 30)))
    if not h.max() > 0.0:
        raise ExcitationError("the fitted impulse response is zero: the input has no effect")
    return min(int(np.flatnonzero(h >= threshold * h.max())[0]), top)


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
