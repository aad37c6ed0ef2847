"""Measurement noise at a given signal-to-noise ratio, white or coloured, reproducible.

The signal-to-noise ratio is that of the variances (means removed):

    SNR [dB] = 10 log10(var(y) / var(n))

Each realisation is rescaled so that its sample variance gives the requested
SNR exactly, so a Monte Carlo compares runs at the same noise level and not at
the same noise level on average. Coloured noise is white noise passed through
the first-order low-pass 1/(1 - COLOR_POLE q^-1): drift-like, correlated over
about 1/(1 - COLOR_POLE) samples, the kind that biases equation-error least
squares most and that an ARMAX model of the plant's order does not describe.

A seed gives the noise through :func:`noise_rng`, a stream of its own
(``SeedSequence(seed, spawn_key=(NOISE_STREAM,))``), so one seed can serve a
PRBS (seeded with it directly) and the noise without correlating them, and
the clean record stays the same whether noise is added or not.
"""

from __future__ import annotations

from collections.abc import Mapping
from typing import Literal

import numpy as np
from scipy.signal import lfilter

from feeddrive.exceptions import DataError, ParameterError

__all__ = [
    "COLOR_POLE",
    "NOISE_STREAM",
    "NoiseColor",
    "noise_rng",
    "measurement_noise",
    "add_noise",
    "noise_frame",
]

#: Pole of the first-order filter that colours the noise.
COLOR_POLE = 0.8
#: Spawn key of the noise stream of a seed.
NOISE_STREAM = 1

NoiseColor = Literal["white", "colored"]


def _check(snr_db: float, color: str) -> None:
    if not np.isfinite(snr_db):
        raise ParameterError(f"snr_db == {snr_db!r}, must be a finite number of dB")
    if color not in ("white", "colored"):
        raise ParameterError(f"color == {color!r}, must be 'white' or 'colored'")


def noise_rng(seed: int | None) -> np.random.Generator:
    """The noise generator of ``seed`` (its own stream; unseeded for None)."""
    if seed is None:
        return np.random.default_rng()
    return np.random.default_rng(np.random.SeedSequence(seed, spawn_key=(NOISE_STREAM,)))


def measurement_noise(
    y: np.ndarray,
    snr_db: float,
    color: NoiseColor = "white",
    rng: np.random.Generator | None = None,
) -> np.ndarray:
    """A noise sequence for the signal ``y`` at ``snr_db`` [dB].

    Parameters
    ----------
    y : ndarray, shape (n,)
        The clean signal [any unit]; the noise has its unit.
    snr_db : float
        Signal-to-noise ratio of the variances [dB].
    color : {"white", "colored"}
        White, or low-pass coloured by 1/(1 - COLOR_POLE q^-1).
    rng : numpy.random.Generator, optional
        Source of the noise (a fresh unseeded one if omitted).

    Returns
    -------
    ndarray, shape (n,)

    Raises
    ------
    ParameterError
        If ``snr_db`` is not finite or ``color`` is unknown.
    DataError
        If ``y`` is constant (its variance, and so the noise level, is zero)
        or has fewer than two samples.
    """
    _check(snr_db, color)
    y = np.asarray(y, dtype=float)
    if y.ndim != 1 or y.size < 2:
        raise DataError(f"the signal must be 1-D with at least 2 samples, got shape {y.shape}")
    power = float(np.var(y))
    if power == 0.0:
        raise DataError("the signal is constant: a signal-to-noise ratio has no meaning for it")
    rng = rng if rng is not None else np.random.default_rng()
    w = rng.standard_normal(y.size)
    if color == "colored":
        w = lfilter([1.0], [1.0, -COLOR_POLE], w)
    w -= w.mean()
    return w * np.sqrt(power / 10.0 ** (snr_db / 10.0) / np.var(w))


def add_noise(
    y: np.ndarray, snr_db: float, color: NoiseColor = "white", seed: int | None = None
) -> np.ndarray:
    """``y`` plus :func:`measurement_noise` drawn from :func:`noise_rng` of ``seed``."""
    y = np.asarray(y, dtype=float)
    return y + measurement_noise(y, snr_db, color, noise_rng(seed))


def noise_frame(
    columns: Mapping[str, np.ndarray],
    snr_db: float,
    color: NoiseColor = "white",
    seed: int | None = None,
) -> dict[str, np.ndarray]:
    """Noisy copies of several signals, each at ``snr_db`` [dB], independent of each other.

    One generator, :func:`noise_rng` of ``seed``, serves the columns in the order given,
    so the same seed and columns give the same noise. Constant columns (a
    signal at rest) raise :class:`DataError`, as in :func:`measurement_noise`.
    """
    _check(snr_db, color)
    rng = noise_rng(seed)
    return {
        name: np.asarray(y, dtype=float) + measurement_noise(y, snr_db, color, rng)
        for name, y in columns.items()
    }
