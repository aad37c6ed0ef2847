"""Closed-loop responses of position controllers on the drive, side by side."""

from __future__ import annotations

from collections.abc import Mapping

from matplotlib.figure import Figure

from feeddrive.plot._figure import Curve, Plot
from feeddrive.sim.record import SimRecord

__all__ = ["plot_closed_loop", "EXPERIMENT_TITLES"]

#: what each verification experiment shows, and its quantity
EXPERIMENT_TITLES = {
    "step": ("position step", "slide position x_p"),
    "ramp": ("ramp at 2.65 m/min", "following error x_r - x_p"),
    "load": ("10230 N cutting-load step", "slide deflection x_p"),
}
_STYLES = ("-", "--", "-.", ":")
_COLORS = ("black", "tab:red", "tab:blue", "tab:green")
UM_PER_M = 1e6


def plot_closed_loop(records: Mapping[str, SimRecord], experiment: str) -> Plot:
    """Slide position (step, load) or following error (ramp) of each controller, in um,
    with the velocity reference V_rv each applied below.

    Parameters
    ----------
    records : mapping of str to SimRecord
        One closed-loop record per controller label, all of the same experiment.
    experiment : {"step", "ramp", "load"}

    Returns
    -------
    Plot
        Curves by controller label (panel ``"output"`` [um]) and
        ``"<label> V_rv"`` (panel ``"input"`` [V]); for the step, also ``"x_r"``.
    """
    title, quantity = EXPERIMENT_TITLES[experiment]
    fig = Figure(figsize=(8.0, 4.8), layout="constrained")
    ax = fig.subplot_mosaic([["output"], ["input"]], height_ratios=[3.0, 1.4], sharex=True)
    curves: dict[str, Curve] = {}
    for i, (label, rec) in enumerate(records.items()):
        t = rec.t
        y = rec["x_r"] - rec["x_p"] if experiment == "ramp" else rec["x_p"]
        curves[label] = Curve(t, y * UM_PER_M, "output")
        curves[f"{label} V_rv"] = Curve(t, rec["vrv"], "input")
        style, color = _STYLES[i % 4], _COLORS[i % 4]
        ax["output"].plot(t, curves[label].y, style, color=color, lw=1.3, label=label)
        ax["input"].step(t, rec["vrv"], style, where="post", color=color, lw=1.0)
        if experiment == "step" and i == 0:
            curves["x_r"] = Curve(t, rec["x_r"] * UM_PER_M, "output")
            ax["output"].plot(t, curves["x_r"].y, color="0.6", lw=0.8, label="reference x_r")
    ax["output"].set_ylabel(f"{quantity} [um]")
    ax["output"].legend(loc="best", fontsize="small")
    ax["output"].grid(True, alpha=0.3)
    ax["input"].set_ylabel("V_rv [V]")
    ax["input"].set_xlabel("time [s]")
    ax["input"].grid(True, alpha=0.3)
    fig.suptitle(title)
    return Plot(fig, curves)
