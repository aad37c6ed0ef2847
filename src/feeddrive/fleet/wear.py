"""Wear laws: how an axis's stiffness, friction and gain change over the days of its life.

Each law drives one *severity* s(d) >= 0, linear in the days since its onset
d0 and capped,

    s(d) = min(s_max, rate (d - d0))  for d > d0,  0 before,

because the wear processes behind it grow with the distance the axis travels
(Archard's law: worn volume proportional to load times sliding distance), and a
production axis travels about the same distance every day. The severity maps
onto the drive parameter it damages:

``"stiffness"`` - ball-screw preload loss
    s is the fraction of the nut's preload lost, P = P0 (1 - s). A preloaded
    ball nut's axial stiffness grows as the cube root of its preload (Hertzian
    ball-raceway contact, deflection proportional to F^(2/3)), and the nut is
    one of the springs in series that make the axial stiffness K (screw, nut,
    support bearings), taking :data:`NUT_COMPLIANCE_SHARE` of the compliance
    when new:

        K / K0 = 1 / ((1 - c) + c (1 - s)^(-1/3)),   c = NUT_COMPLIANCE_SHARE.

``"friction"`` - guideway friction rise (wiper wear, contamination, lubricant
    ageing; a failed lubrication pump in the fast case): Fc = Fc0 (1 + s), the
    static friction Fs with it.
``"gain"`` - tachometer gain loss (magnet ageing, brush and commutator wear of
    the DC tachogenerator): Ktac = Ktac0 (1 - s). The velocity loop then runs
    the motor faster for the same reference: the drive's steady-state gain
    rises by 1 / (1 - s). (A drifting SCR amplifier gain is not modelled as a
    wear law: the velocity loop suppresses it - 30 % less amplifier gain moves
    the identified steady-state gain by about 1 %, within the day-to-day
    scatter of the test - so no test of the speed loop could detect it.)

A fast failure is the same law with a rate some ten times higher. The drift
of a law is measured on the parameter it damages (:meth:`WearLaw.change`), and
:data:`SERVICE_SIZE` states the drift at which the axis needs service; the
detection delay is counted from the day the drift crosses it.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any, Literal

from feeddrive.exceptions import ParameterError
from feeddrive.sim.params import DriveParams

__all__ = [
    "KINDS",
    "Kind",
    "NUT_COMPLIANCE_SHARE",
    "SERVICE_SIZE",
    "SEVERITY_CAP",
    "WearLaw",
]

Kind = Literal["stiffness", "friction", "gain"]
#: the kinds of wear, each named for the observable it changes
KINDS: tuple[Kind, ...] = ("stiffness", "friction", "gain")
#: share of the new axis's axial compliance 1/K0 that sits in the ball nut
NUT_COMPLIANCE_SHARE = 0.5
#: largest severity of each law: 95 % of the preload lost, friction tripled, 30 % tach gain lost
SEVERITY_CAP: dict[Kind, float] = {"stiffness": 0.95, "friction": 2.0, "gain": 0.3}
#: drift of the damaged parameter at which an axis needs service (relative): K down 10 %,
#: Fc up 30 %, Ktac down 5 % (steady-state gain up 5.3 %)
SERVICE_SIZE: dict[Kind, float] = {"stiffness": 0.10, "friction": 0.30, "gain": 0.05}


def _stiffness_ratio(severity: float) -> float:
    """K / K0 after losing the fraction ``severity`` of the nut preload."""
    c = NUT_COMPLIANCE_SHARE
    return 1.0 / ((1.0 - c) + c * (1.0 - severity) ** (-1.0 / 3.0))


def _severity_at_change(kind: Kind, change: float) -> float:
    """The severity at which the damaged parameter has drifted by ``change`` (relative)."""
    if kind == "stiffness":
        c = NUT_COMPLIANCE_SHARE
        return 1.0 - ((1.0 / (1.0 - change) - (1.0 - c)) / c) ** -3.0
    return change


@dataclass(frozen=True)
class WearLaw:
    """One wear process of one axis.

    Parameters
    ----------
    kind : {"stiffness", "friction", "gain"}
        What wears (see the module).
    onset_day : int
        Last day without wear, d0 [day].
    rate : float
        Growth of the severity [1/day].
    fast : bool
        Whether this is a fast failure (for the record; the rate says how fast).
    """

    kind: Kind
    onset_day: int
    rate: float
    fast: bool = False

    def __post_init__(self) -> None:
        if self.kind not in KINDS:
            raise ParameterError(f"kind == {self.kind!r}, must be one of {list(KINDS)}")
        if not (isinstance(self.rate, int | float) and math.isfinite(self.rate) and self.rate > 0):
            raise ParameterError(f"rate == {self.rate!r}, must be > 0 per day")
        if isinstance(self.onset_day, bool) or not isinstance(self.onset_day, int):
            raise ParameterError(f"onset_day == {self.onset_day!r}, must be a whole day")

    @classmethod
    def crossing_after(
        cls, kind: Kind, onset_day: int, days: float, *, fast: bool = False
    ) -> WearLaw:
        """The law whose drift reaches :data:`SERVICE_SIZE` ``days`` days after its onset."""
        if not days > 0:
            raise ParameterError(f"days == {days!r}, must be > 0")
        return cls(kind, onset_day, _severity_at_change(kind, SERVICE_SIZE[kind]) / days, fast)

    def severity(self, day: float) -> float:
        """s(d) on ``day`` [day] (0 up to the onset)."""
        return min(SEVERITY_CAP[self.kind], max(0.0, self.rate * (day - self.onset_day)))

    def change(self, day: float) -> float:
        """Relative drift of the damaged parameter on ``day``: K loss, Fc rise or Ktac loss."""
        s = self.severity(day)
        return 1.0 - _stiffness_ratio(s) if self.kind == "stiffness" else s

    def crossing_day(self) -> int | None:
        """First whole day on which :meth:`change` reaches :data:`SERVICE_SIZE`, None if never."""
        s = _severity_at_change(self.kind, SERVICE_SIZE[self.kind])
        if s > SEVERITY_CAP[self.kind]:
            return None
        return self.onset_day + math.ceil(s / self.rate - 1e-9)

    def apply(self, params: DriveParams, day: float) -> DriveParams:
        """The axis on ``day``: ``params`` with this wear applied."""
        s = self.severity(day)
        if s == 0.0:
            return params
        if self.kind == "stiffness":
            return params.replace(K=params.K * _stiffness_ratio(s))
        if self.kind == "friction":
            return params.replace(Fc=params.Fc * (1.0 + s), Fs=params.Fs * (1.0 + s))
        return params.replace(Ktac=params.Ktac * (1.0 - s))

    def to_dict(self) -> dict[str, Any]:
        """JSON-ready dict (the fleet manifest's ``wear`` entries)."""
        return {
            "kind": self.kind,
            "onset_day": self.onset_day,
            "rate": self.rate,
            "fast": self.fast,
        }

    @classmethod
    def from_dict(cls, d: dict[str, Any]) -> WearLaw:
        """Inverse of :meth:`to_dict`."""
        try:
            return cls(d["kind"], int(d["onset_day"]), float(d["rate"]), bool(d.get("fast", False)))
        except KeyError as exc:
            raise ParameterError(f"wear law lacks key {exc.args[0]!r}") from None
