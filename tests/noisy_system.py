"""A known second-order system under a binary random input, with optional output noise."""

from __future__ import annotations

import numpy as np
from scipy.signal import lfilter

from feeddrive import IOData
from feeddrive.noise import add_noise

#: Lightly damped pair at radius 0.9, one sample of delay.
A = np.real(np.poly([0.9 * np.exp(0.6j), 0.9 * np.exp(-0.6j)]))
B = np.array([0.0, 0.5, 0.3])


def record(snr: float | None, color: str = "white", seed: int = 0, n: int = 3000) -> IOData:
    """u = +-1 (seeded), y = B/A u plus noise at ``snr`` dB (None: noise-free), dt = 0.01 s."""
    u = np.sign(np.random.default_rng(seed).standard_normal(n))
    y = lfilter(B, A, u)
    if snr is not None:
        y = add_noise(y, snr, color, seed=seed + 100)  # type: ignore[arg-type]
    return IOData(u, y, dt=0.01)
