"""Test signals for identification experiments: step, pulses, ramp, PRBS, chirp.

A :class:`Signal` is piecewise linear in time: a sorted list of breakpoints
``(t_i, v_i)`` joined by straight lines, constant before the first breakpoint
and continued with ``tail_slope`` after the last. Two breakpoints at the same
time make a jump; the signal takes the later value at the jump instant (it is
right-continuous). Steps, pulses, ramps and PRBS are therefore represented
exactly, and the simulator stops its integrator at every breakpoint.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

import numpy as np
from scipy import signal as sps

from feeddrive.exceptions import ParameterError

__all__ = [
    "Signal",
    "as_signal",
    "step",
    "rect",
    "tri",
    "ramp",
    "prbs",
    "chirp",
    "from_samples",
    "from_callable",
]


def _finite(name: str, value: float) -> float:
    value = float(value)
    if not np.isfinite(value):
        raise ParameterError(f"{name} == {value}, must be finite")
    return value


def _positive(name: str, value: float) -> float:
    value = _finite(name, value)
    if value <= 0:
        raise ParameterError(f"{name} == {value}, must be > 0")
    return value


@dataclass(frozen=True)
class Signal:
    """A piecewise-linear signal of time.

    Parameters
    ----------
    t : ndarray
        Breakpoint times [s], non-decreasing (a repeated time is a jump).
    v : ndarray
        Values at the breakpoints, in the unit of the input it drives.
    tail_slope : float
        Slope after the last breakpoint [unit/s] (0: hold the last value).
    """

    t: np.ndarray
    v: np.ndarray
    tail_slope: float = 0.0

    def __post_init__(self) -> None:
        t = np.asarray(self.t, dtype=float).ravel()
        v = np.asarray(self.v, dtype=float).ravel()
        if t.size == 0 or t.size != v.size:
            raise ParameterError(
                f"a signal needs as many breakpoint times as values, got {t.size} and {v.size}"
            )
        if not (np.all(np.isfinite(t)) and np.all(np.isfinite(v))):
            bad = int(np.flatnonzero(~(np.isfinite(t) & np.isfinite(v)))[0])
            raise ParameterError(f"signal breakpoint {bad} is not finite (NaN or inf)")
        if np.any(np.diff(t) < 0):
            bad = int(np.flatnonzero(np.diff(t) < 0)[0]) + 1
            raise ParameterError(f"signal breakpoint times decrease at breakpoint {bad}")
        _finite("tail_slope", self.tail_slope)
        object.__setattr__(self, "t", t)
        object.__setattr__(self, "v", v)

    def __call__(self, t: np.ndarray | float) -> np.ndarray:
        """Evaluate at times ``t`` [s] (right-continuous at jumps)."""
        tq = np.asarray(t, dtype=float)
        # searchsorted 'right' picks the last breakpoint at a repeated time.
        k = np.clip(np.searchsorted(self.t, tq, side="right") - 1, 0, self.t.size - 1)
        k1 = np.minimum(k + 1, self.t.size - 1)
        dt = self.t[k1] - self.t[k]
        with np.errstate(invalid="ignore", divide="ignore"):
            frac = np.where(dt > 0, (tq - self.t[k]) / np.where(dt > 0, dt, 1.0), 0.0)
        out = self.v[k] + frac * (self.v[k1] - self.v[k])
        out = np.where(tq < self.t[0], self.v[0], out)
        tail = tq > self.t[-1]
        out = np.where(tail, self.v[-1] + self.tail_slope * (tq - self.t[-1]), out)
        return out if out.ndim else out[()]

    def __mul__(self, gain: float) -> Signal:
        g = _finite("gain", gain)
        return Signal(self.t, self.v * g, self.tail_slope * g)

    __rmul__ = __mul__


def step(amplitude: float, start: float = 0.0) -> Signal:
    """Step of ``amplitude`` at ``start`` [s]."""
    a, s = _finite("amplitude", amplitude), _finite("start", start)
    return Signal(np.array([s, s]), np.array([0.0, a]))


def rect(amplitude: float, width: float, start: float = 0.0) -> Signal:
    """Rectangular pulse of ``amplitude`` from ``start`` for ``width`` [s]."""
    a, w, s = _finite("amplitude", amplitude), _positive("width", width), _finite("start", start)
    return Signal(np.array([s, s, s + w, s + w]), np.array([0.0, a, a, 0.0]))


def tri(amplitude: float, width: float, start: float = 0.0) -> Signal:
    """Triangular pulse: 0 at ``start``, ``amplitude`` at ``start + width/2``, 0 at the end."""
    a, w, s = _finite("amplitude", amplitude), _positive("width", width), _finite("start", start)
    return Signal(np.array([s, s + w / 2, s + w]), np.array([0.0, a, 0.0]))


def ramp(rate: float, start: float = 0.0, duration: float = np.inf) -> Signal:
    """Ramp of slope ``rate`` [unit/s] from ``start``; held after ``duration`` [s] if finite."""
    r, s = _finite("rate", rate), _finite("start", start)
    if np.isinf(duration):
        return Signal(np.array([s]), np.array([0.0]), tail_slope=r)
    d = _positive("duration", duration)
    return Signal(np.array([s, s + d]), np.array([0.0, r * d]))


def prbs(
    amplitude: float,
    bit_time: float,
    duration: float,
    start: float = 0.0,
    seed: int | None = None,
) -> Signal:
    """Pseudo-random binary sequence of levels +/-``amplitude``, zero outside the test.

    A maximum-length sequence (``scipy.signal.max_len_seq``) just long enough
    for ``duration``; ``seed`` rotates its start.
    """
    a = _finite("amplitude", amplitude)
    tb, d, s = (
        _positive("bit_time", bit_time),
        _positive("duration", duration),
        _finite("start", start),
    )
    nbits = int(np.ceil(d / tb - 1e-9))
    nreg = max(2, int(np.ceil(np.log2(nbits + 1))))
    seq = sps.max_len_seq(nreg)[0]
    if seed is not None:
        seq = np.roll(seq, int(np.random.default_rng(seed).integers(0, seq.size)))
    seq = seq[:nbits]
    levels = a * (2.0 * seq - 1.0)
    edges = s + tb * np.arange(nbits + 1)
    edges[-1] = min(edges[-1], s + d)
    t = np.repeat(edges, 2)
    v = np.concatenate([[0.0], np.repeat(levels, 2), [0.0]])
    return Signal(t, v)


def chirp(
    amplitude: float,
    f0: float,
    f1: float,
    duration: float,
    start: float = 0.0,
    points_per_period: int = 40,
) -> Signal:
    """Linear sine sweep from ``f0`` to ``f1`` [Hz] over ``duration`` [s], zero outside.

    The sweep is sampled with ``points_per_period`` points in the period of
    the highest frequency and joined linearly.
    """
    a = _finite("amplitude", amplitude)
    f0, f1 = _positive("f0", f0), _positive("f1", f1)
    d, s = _positive("duration", duration), _finite("start", start)
    n = max(2, int(np.ceil(d * max(f0, f1) * points_per_period)) + 1)
    tt = np.linspace(0.0, d, n)
    vv = a * sps.chirp(tt, f0=f0, t1=d, f1=f1, method="linear", phi=-90.0)
    return Signal(np.concatenate([s + tt, [s + d]]), np.concatenate([vv, [0.0]]))


def from_samples(values: np.ndarray, dt: float, start: float = 0.0, hold: str = "zoh") -> Signal:
    """A signal from samples ``values`` every ``dt`` [s] from ``start``.

    ``hold="zoh"`` holds each sample for one interval (as a DAC does);
    ``hold="linear"`` joins the samples by straight lines.
    """
    vals = np.asarray(values, dtype=float).ravel()
    d, s = _positive("dt", dt), _finite("start", start)
    if vals.size == 0:
        raise ParameterError("values is empty, a sampled signal needs at least one sample")
    if not np.all(np.isfinite(vals)):
        bad = int(np.flatnonzero(~np.isfinite(vals))[0])
        raise ParameterError(f"values[{bad}] == {vals[bad]}, input samples must be finite")
    times = s + d * np.arange(vals.size)
    if hold == "linear":
        return Signal(times, vals)
    if hold != "zoh":
        raise ParameterError(f"hold == {hold!r}, must be 'zoh' or 'linear'")
    t = np.repeat(np.append(times, times[-1] + d), 2)[1:-1]
    return Signal(t, np.repeat(vals, 2))


def from_callable(
    func: Callable[[np.ndarray], np.ndarray], t_end: float, resolution: float
) -> Signal:
    """A signal sampled from ``func(t)`` on ``[0, t_end]`` every ``resolution`` [s], linearly."""
    te, r = _positive("t_end", t_end), _positive("resolution", resolution)
    t = np.linspace(0.0, te, int(np.ceil(te / r)) + 1)
    v = np.asarray(func(t), dtype=float)
    if v.shape != t.shape:
        raise ParameterError(f"the input callable returned shape {v.shape} for {t.shape} times")
    if not np.all(np.isfinite(v)):
        bad = int(np.flatnonzero(~np.isfinite(v))[0])
        raise ParameterError(f"the input callable is not finite at t = {t[bad]} s")
    return Signal(t, v)


def as_signal(
    value: Signal | np.ndarray | Callable[[np.ndarray], np.ndarray] | float | None,
    *,
    name: str,
    dt: float,
    t_end: float,
) -> Signal:
    """Turn what a user passes as an input into a :class:`Signal`.

    A :class:`Signal` is used as it is; ``None`` is zero; a number is a constant;
    an array is samples every ``dt`` [s] held (zero-order hold); a callable is
    sampled every ``dt / 20`` over ``[0, t_end]``.
    """
    if value is None:
        return Signal(np.array([0.0]), np.array([0.0]))
    if isinstance(value, Signal):
        return value
    if callable(value):
        return from_callable(value, t_end, dt / 20.0)
    arr = np.asarray(value, dtype=float)
    if arr.ndim == 0:
        return Signal(np.array([0.0]), np.array([_finite(name, float(arr))]))
    try:
        return from_samples(arr, dt)
    except ParameterError as exc:
        raise ParameterError(f"{name}: {exc}") from None
