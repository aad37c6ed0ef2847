"""The fleet's trends page: the alarm table, the scoring, and each axis's trends with its alarms.

Figures are :class:`feeddrive.plot.Plot` objects (matplotlib without pyplot,
the data of every curve kept), embedded in a self-contained page by
:func:`feeddrive.report.write_page`. The page shows a fleet overview (every
axis's resonance relative to its baseline), then one figure per axis with an
alarm - every axis when the fleet has at most :data:`ALL_AXES_UP_TO` - with
resonance, friction and gain against the day, the baseline, and the alarm days.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from pathlib import Path

import numpy as np
from matplotlib.figure import Figure

from feeddrive.fleet.trends import Alarm, AxisTrend, Detector, Scoring
from feeddrive.plot import Curve, Plot
from feeddrive.report import Image, Section, Table, write_page

__all__ = ["ALL_AXES_UP_TO", "plot_axis", "plot_fleet", "write_trends_page"]

#: fleets with at most this many axes get a figure for every axis
ALL_AXES_UP_TO = 12
_COLOURS = {"stiffness": "#c0392b", "friction": "#d68910", "gain": "#2e86c1"}


def plot_axis(trend: AxisTrend, alarms: Sequence[Alarm]) -> Plot:
    """Resonance [Hz], friction [N] and gain [(m/min)/V] of one axis against the day.

    Alarm days are vertical lines in the colour of their kind; the baseline
    medians are dashed. ``marks`` holds each alarm's day by ``"<kind> alarm"``.
    """
    fig = Figure(figsize=(8.0, 6.0), layout="constrained")
    panels = fig.subplots(3, 1, sharex=True)
    day = trend.day.astype(float)
    series = {
        "resonance": (trend.resonance_hz, "resonance [Hz]", "resonance_hz", 1.0),
        "friction": (trend.friction_n, "friction [N]", "friction_n", 1.0),
        "gain": (trend.dc_gain * 60.0, "gain [(m/min)/V]", "dc_gain", 60.0),
    }
    curves = {}
    for ax, (name, (y, label, key, scale)) in zip(panels, series.items(), strict=True):
        ax.plot(day, y, ".-", lw=0.8, ms=3, color="#333", label=name)
        curves[name] = Curve(day, np.asarray(y, dtype=float), name)
        if trend.baseline:
            ax.axhline(trend.baseline[key] * scale, ls="--", lw=0.8, color="#888")
        ax.set_ylabel(label)
        ax.grid(True, alpha=0.3)
    marks = {}
    for alarm in alarms:
        for ax in panels:
            ax.axvline(alarm.day, color=_COLOURS[alarm.kind], lw=1.2)
        marks[f"{alarm.kind} alarm"] = float(alarm.day)
    panels[-1].set_xlabel("day")
    kinds = ", ".join(f"{a.kind} alarm day {a.day}" for a in alarms) or "no alarm"
    panels[0].set_title(f"{trend.axis}: {kinds}")
    return Plot(fig, curves, marks)


def plot_fleet(trends: Mapping[str, AxisTrend], alarmed: set[str]) -> Plot:
    """Every axis's resonance relative to its own baseline [%] against the day."""
    fig = Figure(figsize=(8.0, 4.0), layout="constrained")
    ax = fig.subplots()
    curves = {}
    for axis, trend in trends.items():
        if not trend.baseline:
            continue
        y = 100.0 * (trend.resonance_hz / trend.baseline["resonance_hz"] - 1.0)
        hot = axis in alarmed
        ax.plot(
            trend.day,
            y,
            lw=1.2 if hot else 0.6,
            color=None if hot else "#bbb",
            label=axis if hot else None,
            zorder=3 if hot else 1,
        )
        curves[axis] = Curve(trend.day.astype(float), y, "fleet")
    ax.set_xlabel("day")
    ax.set_ylabel("resonance vs baseline [%]")
    ax.grid(True, alpha=0.3)
    if alarmed:
        ax.legend(fontsize=7, ncol=4)
    ax.set_title(f"resonance of {len(curves)} axes (alarmed axes in colour)")
    return Plot(fig, curves)


def _alarm_table(alarms: Sequence[Alarm]) -> Table:
    rows = [[rank, a.axis, a.day, a.kind, a.score, a.detail] for rank, a in enumerate(alarms, 1)]
    return Table(
        "Alarms, most urgent first (score: latest drift / service drift)",
        ["rank", "axis", "day", "kind", "score", "drift"],
        rows,
    )


def _scoring_section(result: Scoring) -> Section:
    rows = [
        [d.axis, d.kind, d.onset_day, d.crossing_day, d.alarm_day, d.delay_days]
        for d in result.detections
    ]
    false = [[a.axis, a.kind, a.day, a.score] for a in result.false_alarms]
    return Section(
        "Detection against the truth",
        verdict=result.summary(),
        passed=result.detected == len(result.detections) and not result.false_alarms,
        tables=[
            Table(
                "Worn axes (delay: alarm day - day the drift crossed the service size)",
                ["axis", "kind", "onset day", "crossing day", "alarm day", "delay [days]"],
                rows,
            ),
            Table("False alarms", ["axis", "kind", "day", "score"], false),
        ],
    )


def write_trends_page(
    path: str | Path,
    trends: Mapping[str, AxisTrend],
    alarms: Sequence[Alarm],
    detector: Detector,
    result: Scoring | None = None,
    *,
    store: str = "",
) -> Path:
    """Write the self-contained trends page to ``path``; return the path.

    ``store`` is shown in the subtitle as given: pass :attr:`Store.safe_url
    <feeddrive.fleet.store.Store.safe_url>`, which hides the password.
    """
    by_axis: dict[str, list[Alarm]] = {}
    for alarm in alarms:
        by_axis.setdefault(alarm.axis, []).append(alarm)
    shown = list(trends) if len(trends) <= ALL_AXES_UP_TO else sorted(by_axis)
    d = detector
    sections = [
        Section(
            "Alarms",
            verdict=f"{len(alarms)} alarms on {len(by_axis)} of {len(trends)} axes",
            passed=None,
            paragraphs=[
                f"Baseline: the first {d.baseline_days} days of each axis. Stiffness: CUSUM "
                f"of the resonance drop, allowance {d.cusum_k:g} sigma, threshold "
                f"{d.cusum_h:g} sigma, step clipped at {d.cusum_clip:g} sigma; or the median "
                f"of {d.window} records down by more than {100 * d.resonance_drop:g} %. "
                f"Friction: median of {d.window} records up by more than "
                f"{100 * d.friction_rise:g} %. Gain: the same median off by more than "
                f"{100 * d.gain_change:g} %. Each median rule also needs more than "
                f"{d.sigmas:g} baseline sigmas of the axis."
            ],
            tables=[_alarm_table(alarms)],
            images=[Image(plot_fleet(trends, set(by_axis)).png, "resonance of every axis")],
        )
    ]
    if result is not None:
        sections.append(_scoring_section(result))
    images = [
        Image(plot_axis(trends[a], by_axis.get(a, [])).png, f"{a}: trends and alarms")
        for a in shown
    ]
    sections.append(Section("Axes", images=images))
    return write_page(path, "feeddrive fleet trends", sections, subtitle=f"store {store}")
