"""Random stable pulse transfer functions and their noise-free responses, for property tests."""

from __future__ import annotations

import numpy as np
from hypothesis import assume
from hypothesis import strategies as st
from scipy.signal import lfilter

#: Smallest distance between a zero and a pole of a generated system (no near cancellation).
MIN_POLE_ZERO_DISTANCE = 0.25
#: Smallest distance between two poles (clustered poles make any order ill-posed).
MIN_POLE_SEPARATION = 0.1


@st.composite
def stable_systems(draw, min_order: int = 1, max_order: int = 8, max_delay: int = 2):
    """(a, b, delay): a stable system, distinct poles of radius 0.3-0.95, zeros away from them."""
    m = draw(st.integers(min_order, max_order))
    d = draw(st.integers(0, min(max_delay, m)))
    pairs = draw(st.integers(0, m // 2))
    radius = st.floats(0.3, 0.95)
    poles = []
    for _ in range(pairs):
        r, ang = draw(radius), draw(st.floats(0.3, 2.8))
        poles += [r * np.exp(1j * ang), r * np.exp(-1j * ang)]
    poles += [draw(radius) * draw(st.sampled_from([-1.0, 1.0])) for _ in range(m - 2 * pairs)]
    assume(
        all(abs(p - q) >= MIN_POLE_SEPARATION for i, p in enumerate(poles) for q in poles[i + 1 :])
    )
    zeros = [draw(st.floats(-1.5, 1.5)) for _ in range(m - d)]
    assume(all(abs(z - p) >= MIN_POLE_ZERO_DISTANCE for z in zeros for p in poles))
    gain = draw(st.floats(0.2, 2.0)) * draw(st.sampled_from([-1.0, 1.0]))
    a = np.real(np.poly(poles)) if poles else np.ones(1)
    b = np.concatenate((np.zeros(d), gain * np.atleast_1d(np.real(np.poly(zeros)))))
    return a, b, d


def response(a: np.ndarray, b: np.ndarray, n: int, seed: int) -> tuple[np.ndarray, np.ndarray]:
    """White-noise input (seeded) and the noise-free response from rest."""
    u = np.random.default_rng(seed).standard_normal(n)
    return u, lfilter(b, a, u)


def regressor(
    u: np.ndarray, y: np.ndarray, order: int, delay: int
) -> tuple[np.ndarray, np.ndarray]:
    """Plain regressor [-y(k-1)..-y(k-m), u(k-d)..u(k-m)], rows k = m..n-1, and the target."""
    n = y.size
    cols = [-y[order - i : n - i] for i in range(1, order + 1)]
    cols += [u[order - i : n - i] for i in range(delay, order + 1)]
    return np.column_stack(cols), y[order:]
