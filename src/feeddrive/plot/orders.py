"""The evidence for the chosen order: each order test's quantity against the model order."""

from __future__ import annotations

import numpy as np
import pandas as pd
from matplotlib.figure import Figure

from feeddrive.exceptions import DataError
from feeddrive.plot._figure import Curve, Plot
from feeddrive.plot.units import display_unit

__all__ = ["plot_order_tests", "ORDER_PANELS"]

# panel name -> (columns drawn, y label, log scale, mean squares in the output unit)
ORDER_PANELS: dict[str, tuple[tuple[str, ...], str, bool, bool]] = {
    "errors": (("equation_error", "response_error"), "mean squared error", True, True),
    "condition_number": (("condition_number",), "condition number of M", True, False),
    "determinant": (("determinant",), "determinant DE of M", True, False),
    "determinant_ratio": (("determinant_ratio",), "DV(m) = DE(m+1) / DE(m)", True, False),
    "a_tilde": (("a_tilde",), "A-tilde [samples]", False, False),
    "fpe": (("fpe",), "final prediction error", True, True),
}


def plot_order_tests(
    table: pd.DataFrame,
    *,
    output_unit: str = "",
    reference: pd.DataFrame | None = None,
    recommended: int | None = None,
    title: str = "order tests",
) -> Plot:
    """Order-test quantities against the model order, one panel per test.

    Parameters
    ----------
    table : DataFrame
        One row per order, indexed by the order, with the columns named in
        :data:`ORDER_PANELS` (:attr:`feeddrive.ident.scan.OrderScan.table`),
        mean squares in the output's SI unit squared.
    output_unit : str
        SI unit of the output; mean squares are shown in its display unit
        squared (cm^2/s^2 for m/s).
    reference : DataFrame, optional
        Values to draw beside ours (the paper's), indexed by order, with any of
        the same columns, in the same units as ``table``.
    recommended : int, optional
        Order to mark with a vertical line.
    title : str
        Figure title.

    Returns
    -------
    Plot
        Curves named after the column (underscores as spaces), and with
        ``" (paper)"`` appended for the reference; x is the order.

    Raises
    ------
    DataError
        If ``table`` lacks a column the panels need.
    """
    needed = {c for cols, *_ in ORDER_PANELS.values() for c in cols}
    missing = sorted(needed - set(table.columns))
    if missing:
        raise DataError(f"order table lacks columns {missing}")
    factor, shown = display_unit(output_unit)
    fig = Figure(figsize=(10.0, 5.6), layout="constrained")
    axes = fig.subplots(2, 3, sharex=True).ravel()
    curves: dict[str, Curve] = {}
    orders = table.index.to_numpy(dtype=float)
    for ax, (panel, (columns, label, log, squared)) in zip(axes, ORDER_PANELS.items(), strict=True):
        scale = factor**2 if squared else 1.0
        for column in columns:
            name = column.replace("_", " ")
            curves[name] = Curve(orders, table[column].to_numpy(dtype=float) * scale, panel)
            ax.plot(orders, curves[name].y, "-o", label=name)
            if reference is not None and column in reference:
                ref = reference[column].dropna()
                key = f"{name} (paper)"
                curves[key] = Curve(
                    ref.index.to_numpy(dtype=float), ref.to_numpy(dtype=float) * scale, panel
                )
                ax.plot(curves[key].x, curves[key].y, "s", mfc="none", label=key)
        if log:
            ax.set_yscale("log")
        unit = f" [{shown}^2]" if squared and shown else ""
        ax.set_ylabel(label + unit, fontsize="small")
        if recommended is not None:
            ax.axvline(recommended, color="grey", ls=":", lw=1.2)
        ax.grid(True, which="both", alpha=0.3)
        ax.legend(fontsize="x-small")
    for ax in axes[3:]:
        ax.set_xlabel("model order m")
    axes[0].set_xticks(np.unique(orders))
    fig.suptitle(title + (f" (chosen order {recommended})" if recommended is not None else ""))
    marks = {"recommended_order": float(recommended)} if recommended is not None else {}
    return Plot(fig, curves, marks)
