"""Tests of feeddrive.validate.compare on small synthetic models."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st
from scipy import signal

from feeddrive.data import IOData
from feeddrive.exceptions import DataError, ParameterError
from feeddrive.ident.model import PulseTransferFunction
from feeddrive.validate import compare, turning_points

DT = 0.004
# A lightly damped pair at 46 Hz and a real pole, two samples of delay: the
# shape of the paper's third-order model of slide velocity against Vrv.
POLES = [0.65, 0.3973 + 0.9088j, 0.3973 - 0.9088j]
A = np.real(np.poly(POLES))
B = np.array([0.0, 0.0, 1.0, 0.4]) * np.sum(A) / 1.4


def model(b: np.ndarray = B, a: np.ndarray = A) -> PulseTransferFunction:
    return PulseTransferFunction(b=b, a=a, delay=2, dt=DT)


def record_of(u: np.ndarray, b: np.ndarray = B, a: np.ndarray = A) -> IOData:
    return IOData(u, signal.lfilter(b, a, u), dt=DT)


def rect(n: int = 100, width: int = 4) -> np.ndarray:
    return (np.arange(n) < width).astype(float)


def test_a_perfect_model_has_no_error_and_full_fit() -> None:
    c = compare(model(), record_of(rect()))
    assert c.response_error == pytest.approx(0.0, abs=1e-24)
    assert c.fit_percent == pytest.approx(100.0)
    assert c.peak_error == pytest.approx(0.0, abs=1e-12)
    assert c.lag == 0
    assert c.polarity_ok and c.turning_points.size > 3
    np.testing.assert_allclose(c.t, np.arange(100) * DT)


def test_statistics_follow_their_definitions() -> None:
    rec = record_of(rect())
    wrong = model(b=B * 0.8)
    c = compare(wrong, rec)
    e = rec.y - signal.lfilter(B * 0.8, A, rec.u)
    assert c.response_error == pytest.approx(np.mean(e**2))
    assert c.relative_error == pytest.approx(np.sqrt(np.mean(e**2) / np.mean(rec.y**2)))
    # A 20 % gain error leaves 20 % of the signal's own norm, not of its spread.
    norm_ratio = np.linalg.norm(e) / np.linalg.norm(rec.y - rec.y.mean())
    assert c.fit_percent == pytest.approx(100 * (1 - norm_ratio))
    assert c.peak_error == pytest.approx(np.max(np.abs(e)))
    assert c.to_dict()["response_error"] == c.response_error


@given(st.integers(min_value=-2, max_value=8))
def test_lag_is_the_shift_of_the_model_behind_the_record(shift: int) -> None:
    rec = record_of(rect(200, 6))
    delay = 2 + shift
    b = np.concatenate([np.zeros(delay), B[2:]])
    n = max(b.size, A.size)
    a = np.pad(A, (0, n - A.size))
    c = compare(PulseTransferFunction(b=np.pad(b, (0, n - b.size)), a=a, delay=delay, dt=DT), rec)
    assert c.lag == shift
    assert c.lag_s == pytest.approx(shift * DT)


def test_a_model_of_opposite_sign_fails_the_polarity_test() -> None:
    rec = record_of(rect())
    c = compare(model(b=-B), rec)
    assert not c.polarity_ok
    assert np.count_nonzero(~c.polarity_agrees) == c.to_dict()["polarity_disagreements"]
    assert c.fit_percent < 0


def test_values_inside_the_dead_band_are_not_judged() -> None:
    y = np.array([0.0, 1.0, 0.0, -0.005, 0.0, 0.5, 0.0])
    rec = IOData(np.ones_like(y), y, dt=DT)

    class Fixed:
        dt = DT

        def __init__(self, response: np.ndarray) -> None:
            self.response = response

        def simulate(self, u: np.ndarray) -> np.ndarray:
            return self.response

    flipped_small = np.array([0.0, 1.0, 0.0, 0.005, 0.0, 0.5, 0.0])
    assert compare(Fixed(flipped_small), rec).polarity_ok
    assert not compare(Fixed(flipped_small), rec, polarity_tol=0.001).polarity_ok
    flipped_large = np.array([0.0, 1.0, 0.0, -0.005, 0.0, -0.5, 0.0])
    assert not compare(Fixed(flipped_large), rec).polarity_ok


def test_turning_points_skip_plateaus_and_ends() -> None:
    np.testing.assert_array_equal(turning_points(np.array([0, 1, 1, 0, -1, 2, 2])), [1, 4])
    np.testing.assert_array_equal(turning_points(np.array([3.0, 3.0, 3.0])), [])
    np.testing.assert_array_equal(turning_points(np.arange(5.0)), [])


def test_the_result_is_immutable() -> None:
    c = compare(model(), record_of(rect()))
    with pytest.raises(AttributeError):
        c.max_lag = 3  # type: ignore[misc]
    with pytest.raises(ValueError):
        c.y_model[0] = 1.0


@pytest.mark.parametrize(
    ("kwargs", "rec", "error", "message"),
    [
        ({}, IOData(rect(), rect(), dt=0.001), DataError, "dt"),
        ({}, IOData(rect(), np.ones(100), dt=DT), DataError, "constant"),
        ({"max_lag": -1}, record_of(rect()), ParameterError, "max_lag == -1"),
        ({"polarity_tol": 1.5}, record_of(rect()), ParameterError, "polarity_tol == 1.5"),
    ],
)
def test_bad_arguments_are_named(kwargs: dict, rec: IOData, error: type, message: str) -> None:
    with pytest.raises(error, match=message):
        compare(model(), rec, **kwargs)
