"""Residual correlations with their confidence bands."""

from __future__ import annotations

from matplotlib.figure import Figure

from feeddrive.plot._figure import Curve, Plot
from feeddrive.validate.residuals import ResidualAnalysis

__all__ = ["plot_residuals"]


def plot_residuals(analysis: ResidualAnalysis, *, title: str = "residual analysis") -> Plot:
    """Autocorrelation of the equation error and its cross-correlation with the input.

    Parameters
    ----------
    analysis : ResidualAnalysis
        From :func:`feeddrive.validate.residual_analysis`.
    title : str
        Figure title; the verdicts are appended.

    Returns
    -------
    Plot
        Curves ``"autocorrelation"`` (panel ``"auto"``) and
        ``"cross-correlation"`` (panel ``"cross"``), x the lag [samples];
        ``marks["bound"]``, the per-lag confidence band.
    """
    fig = Figure(figsize=(6.4, 5.0), layout="constrained")
    ax_auto, ax_cross = fig.subplots(2, 1)
    curves = {
        "autocorrelation": Curve(
            analysis.auto_lags.astype(float), analysis.autocorrelation, "auto"
        ),
        "cross-correlation": Curve(
            analysis.cross_lags.astype(float), analysis.cross_correlation, "cross"
        ),
    }
    level = f"{100 * analysis.confidence:g} %"
    verdicts = (("white", analysis.white), ("independent of u", analysis.independent))
    for ax, (name, curve), (what, ok) in zip(
        (ax_auto, ax_cross), curves.items(), verdicts, strict=True
    ):
        ax.stem(curve.x, curve.y, basefmt=" ")
        ax.axhspan(-analysis.bound, analysis.bound, color="tab:blue", alpha=0.12, label=level)
        ax.set_ylabel(name)
        ax.set_title(f"{what}: {'pass' if ok else 'fail'}", fontsize="small", loc="right")
        ax.grid(True, alpha=0.3)
        ax.legend(fontsize="x-small", loc="upper right")
    ax_cross.set_xlabel("lag [samples]")
    fig.suptitle(title)
    return Plot(fig, curves, {"bound": analysis.bound})
