"""The unit table: every unit the readers accept, and its conversion to SI.

Samples are converted once, at input, by a factor: ``si = factor * value``.
A unit not in the table is an error, never a guess. Units are written as in
a drive's trace header: ``mm``, ``m/min``, ``rpm``, ``deg``, ``N``, ``lbf``,
``A``, ``V``; ``u`` stands for micro (``um`` = ``µm``). An empty unit means
"no unit given": the samples are used as they are.
"""

from __future__ import annotations

import math
import re
from types import MappingProxyType

from feeddrive.exceptions import DataError

__all__ = ["UNITS", "to_si", "split_header"]

_IN = 0.0254  # [m]
_FT = 0.3048  # [m]
_LBF = 4.4482216152605  # [N]
_REV = 2.0 * math.pi  # [rad]

#: unit -> (factor to SI, SI unit). Keys are lower case, without spaces.
UNITS: MappingProxyType[str, tuple[float, str]] = MappingProxyType(
    {
        # no unit
        "": (1.0, ""),
        "-": (1.0, ""),
        "1": (1.0, ""),
        # length
        "m": (1.0, "m"),
        "cm": (1e-2, "m"),
        "mm": (1e-3, "m"),
        "um": (1e-6, "m"),
        "nm": (1e-9, "m"),
        "in": (_IN, "m"),
        "ft": (_FT, "m"),
        # linear speed
        "m/s": (1.0, "m/s"),
        "mm/s": (1e-3, "m/s"),
        "um/s": (1e-6, "m/s"),
        "m/min": (1.0 / 60.0, "m/s"),
        "mm/min": (1e-3 / 60.0, "m/s"),
        "in/s": (_IN, "m/s"),
        "in/min": (_IN / 60.0, "m/s"),
        "ft/s": (_FT, "m/s"),
        "ft/min": (_FT / 60.0, "m/s"),
        # linear acceleration
        "m/s^2": (1.0, "m/s^2"),
        "m/s2": (1.0, "m/s^2"),
        "mm/s^2": (1e-3, "m/s^2"),
        "mm/s2": (1e-3, "m/s^2"),
        "in/s^2": (_IN, "m/s^2"),
        "ft/s^2": (_FT, "m/s^2"),
        # angle
        "rad": (1.0, "rad"),
        "mrad": (1e-3, "rad"),
        "deg": (math.pi / 180.0, "rad"),
        "°": (math.pi / 180.0, "rad"),
        "rev": (_REV, "rad"),
        # angular speed
        "rad/s": (1.0, "rad/s"),
        "deg/s": (math.pi / 180.0, "rad/s"),
        "rpm": (_REV / 60.0, "rad/s"),
        "1/min": (_REV / 60.0, "rad/s"),
        "rev/min": (_REV / 60.0, "rad/s"),
        "rev/s": (_REV, "rad/s"),
        # force and torque
        "n": (1.0, "N"),
        "kn": (1e3, "N"),
        "lbf": (_LBF, "N"),
        "nm_torque": (1.0, "N m"),
        "n*m": (1.0, "N m"),
        "n.m": (1.0, "N m"),
        "n·m": (1.0, "N m"),
        "knm": (1e3, "N m"),
        "lbf*ft": (_LBF * _FT, "N m"),
        "lbf*in": (_LBF * _IN, "N m"),
        # electrical
        "a": (1.0, "A"),
        "ma": (1e-3, "A"),
        "v": (1.0, "V"),
        "mv": (1e-3, "V"),
        "kv": (1e3, "V"),
        # time
        "s": (1.0, "s"),
        "ms": (1e-3, "s"),
        "us": (1e-6, "s"),
        "ns": (1e-9, "s"),
        "min": (60.0, "s"),
        # mass
        "kg": (1.0, "kg"),
        "lb": (0.45359237, "kg"),
    }
)

_HEADER = re.compile(r"^\s*(?P<name>.*?)\s*[\[(]\s*(?P<unit>[^\[\]()]*?)\s*[\])]\s*$")


def _key(unit: str) -> str:
    key = unit.strip().replace(" ", "").replace("µ", "u").replace("μ", "u").replace("²", "^2")
    # "Nm" is a torque in a trace header, not nanometres; "nm" stays a length.
    return "nm_torque" if key == "Nm" else key.lower()


def to_si(unit: str, *, column: str = "") -> tuple[float, str]:
    """Return (factor, SI unit) of ``unit`` from :data:`UNITS`.

    ``Nm`` (capital N) is a torque [N m]; ``nm`` is a length [m].

    Raises
    ------
    DataError
        If the unit is not in the table (the message lists the known units).
    """
    try:
        return UNITS[_key(unit)]
    except KeyError:
        where = f"column {column!r}: " if column else ""
        known = ", ".join(sorted(k for k in UNITS if k and k != "nm_torque"))
        raise DataError(f"{where}unknown unit {unit!r}; known units are {known}") from None


def split_header(header: str) -> tuple[str, str]:
    """Split ``"x [mm]"`` or ``"v (m/min)"`` into (name, unit); no bracket: (header, "")."""
    m = _HEADER.match(header)
    if m is None or not m["name"]:
        return header.strip(), ""
    return m["name"], m["unit"]
