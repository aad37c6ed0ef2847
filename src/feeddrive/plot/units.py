"""Display units: SI inside, the paper's centimetres at the edge.

The paper prints slide velocity in cm/s and slide position in cm. Figures and
report pages convert with :func:`display_unit`; nothing else does.
"""

from __future__ import annotations

__all__ = ["display_unit", "gain_unit"]

_TO_CM = {"m": "cm", "m/s": "cm/s", "m/s^2": "cm/s^2"}


def display_unit(unit: str) -> tuple[float, str]:
    """The factor that turns a value in ``unit`` into the displayed unit, and that unit.

    Lengths and their rates in metres are shown in centimetres, as in the
    paper; every other unit (V, N, A, rad/s, ...) is shown as it is.

    Parameters
    ----------
    unit : str
        SI unit of the value, e.g. ``"m/s"``.

    Returns
    -------
    factor : float
        Multiply a value by this to display it.
    shown : str
        The displayed unit.

    Examples
    --------
    >>> display_unit("m/s")
    (100.0, 'cm/s')
    >>> display_unit("V")
    (1.0, 'V')
    """
    if unit in _TO_CM:
        return 100.0, _TO_CM[unit]
    return 1.0, unit


def gain_unit(y_unit: str, u_unit: str) -> tuple[float, str]:
    """Factor and displayed unit of a gain from ``u_unit`` to ``y_unit`` (output per input).

    Examples
    --------
    >>> gain_unit("m/s", "V")
    (100.0, '(cm/s)/V')
    >>> gain_unit("m", "N")
    (100.0, 'cm/N')
    """
    fy, shown_y = display_unit(y_unit)
    fu, shown_u = display_unit(u_unit)
    if not shown_u:
        return fy / fu, shown_y
    top = f"({shown_y})" if "/" in shown_y else shown_y
    return fy / fu, f"{top or '1'}/{shown_u}"
