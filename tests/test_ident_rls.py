"""Recursive least squares (Appendix A, Bierman UD form)."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st
from scipy.signal import lfilter

from feeddrive import ARX, IOData, ParameterError, RecursiveLeastSquares
from ident_systems import regressor, response, stable_systems


def _noisy(system: tuple, seed: int, n: int = 800) -> IOData:
    a, b, _ = system
    u, y = response(a, b, n, seed)
    y = y + 0.01 * np.std(y) * np.random.default_rng(seed + 1).standard_normal(n)
    return IOData(u=u, y=y, dt=0.004)


@given(stable_systems(max_order=6), st.integers(0, 2**32 - 1), st.sampled_from(["skip", "zero"]))
def test_converges_to_the_batch_estimate_with_a_large_alpha(
    system: tuple, seed: int, initial: str
) -> None:
    a, _, d = system
    data = _noisy(system, seed)
    m = a.size - 1
    batch = ARX(order=m, delay=d, initial=initial).fit(data).coef_
    rec = RecursiveLeastSquares(order=m, delay=d, initial=initial, alpha=1e10).fit(data).coef_
    assert np.linalg.norm(rec - batch) / np.linalg.norm(batch) < 1e-6


def test_ud_update_equals_the_plain_recursion_of_appendix_a() -> None:
    system = (np.real(np.poly([0.7, 0.5 + 0.5j, 0.5 - 0.5j])), np.array([0.0, 0.2, 0.1, -0.05]), 1)
    data = _noisy(system, seed=4, n=200)
    lam, alpha = 0.97, 100.0
    est = RecursiveLeastSquares(
        order=3, delay=1, alpha=alpha, forgetting=lam, keep_history=True
    ).fit(data)
    A, target = regressor(data.u, data.y, 3, 1)  # rows k = 3.., columns [-y lags, u lags]
    order = [
        0,
        3,
        1,
        4,
        2,
        5,
    ]  # regressor order of feeddrive: -y(k-1), u(k-1), -y(k-2), u(k-2), ...
    x, P = np.zeros(6), alpha * np.eye(6)
    for phi, yk in zip(A[:, order], target, strict=True):
        gain = P @ phi / (lam + phi @ P @ phi)
        x = x + gain * (yk - phi @ x)
        P = (P - np.outer(gain, phi @ P)) / lam
    np.testing.assert_allclose(est.coef_, x, rtol=1e-9)
    np.testing.assert_allclose(est.covariance_, P, rtol=1e-7, atol=1e-12 * np.abs(P).max())
    assert est.history_.shape == (197, 6)
    np.testing.assert_array_equal(est.history_[-1], est.coef_)


def test_covariance_stays_symmetric_positive_definite_in_a_long_run() -> None:
    rng = np.random.default_rng(2)
    u = rng.standard_normal(200_000)
    y = lfilter([0.0, 0.4, 0.3], [1.0, -1.5, 0.7], u) + 1e-3 * rng.standard_normal(u.size)
    est = RecursiveLeastSquares(order=2, delay=1, alpha=1e12).fit(IOData(u=u, y=y, dt=1e-3))
    P = est.covariance_
    np.testing.assert_allclose(P, P.T, rtol=0, atol=1e-15 * np.abs(P).max())
    assert np.linalg.eigvalsh(P).min() > 0
    np.testing.assert_allclose(est.model_.a, [1.0, -1.5, 0.7], atol=1e-4)


def test_forgetting_tracks_a_change_of_the_system() -> None:
    rng = np.random.default_rng(3)
    u = rng.standard_normal(4000)
    first = lfilter([0.0, 1.0], [1.0, -0.5], u[:2000])
    second = lfilter([0.0, 2.0], [1.0, -0.5], u[2000:])
    data = IOData(u=u, y=np.concatenate((first, second)), dt=1e-3)
    tracking = RecursiveLeastSquares(order=1, delay=1, forgetting=0.98).fit(data)
    memory = RecursiveLeastSquares(order=1, delay=1).fit(data)
    assert tracking.model_.b[1] == pytest.approx(2.0, rel=1e-3)
    assert 1.2 < memory.model_.b[1] < 1.9


@pytest.mark.parametrize(
    ("kwargs", "message"),
    [
        ({"alpha": 0.0}, "alpha == 0.0, must be a positive finite number"),
        ({"alpha": np.inf}, "alpha == inf"),
        ({"forgetting": 1.5}, r"forgetting == 1.5, must be in \(0, 1\]"),
        ({"forgetting": 0.0}, "forgetting == 0.0"),
    ],
)
def test_bad_options_name_the_parameter(kwargs: dict, message: str) -> None:
    data = IOData(u=np.arange(20.0), y=np.sin(np.arange(20.0)), dt=1.0)
    with pytest.raises(ParameterError, match=message):
        RecursiveLeastSquares(order=1, **kwargs).fit(data)
