"""Test signals: exact values, jumps, and errors."""

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st

from feeddrive import signals
from feeddrive.exceptions import ParameterError


def test_step_is_right_continuous():
    s = signals.step(2.5, start=0.1)
    assert s(np.array([0.0, 0.0999, 0.1, 0.5])).tolist() == [0.0, 0.0, 2.5, 2.5]


def test_rect_and_tri_pulses():
    r = signals.rect(1.0, 0.016)
    assert r(np.array([0.0, 0.008, 0.016, 0.02])).tolist() == [1.0, 1.0, 0.0, 0.0]
    t = signals.tri(0.5, 0.1)
    np.testing.assert_allclose(
        t(np.array([0.0, 0.025, 0.05, 0.075, 0.1, 0.2])), [0.0, 0.25, 0.5, 0.25, 0.0, 0.0]
    )


def test_ramp_unbounded_and_held():
    np.testing.assert_allclose(signals.ramp(2.0, start=1.0)(np.array([0.5, 1.0, 3.0])), [0, 0, 4.0])
    np.testing.assert_allclose(signals.ramp(2.0, duration=1.0)(np.array([0.5, 2.0])), [1.0, 2.0])


def test_prbs_levels_and_support():
    s = signals.prbs(0.3, bit_time=0.004, duration=0.4, seed=3)
    t = np.arange(0, 0.4, 0.004) + 0.002
    v = s(t)
    assert set(np.round(v, 12)) == {-0.3, 0.3}
    assert s(0.5) == 0.0
    assert abs(np.mean(v)) < 0.05  # balanced, as a maximum-length sequence is


def test_chirp_bounded_and_zero_outside():
    s = signals.chirp(1.0, 1.0, 50.0, duration=1.0)
    t = np.linspace(0, 1, 2001)
    assert np.max(np.abs(s(t))) <= 1.0 + 1e-12
    assert s(1.5) == 0.0


def test_from_samples_zoh_and_linear():
    s = signals.from_samples(np.array([1.0, 2.0, 3.0]), 0.1)
    np.testing.assert_allclose(s(np.array([0.0, 0.05, 0.1, 0.25, 0.35])), [1, 1, 2, 3, 3])
    lin = signals.from_samples(np.array([1.0, 2.0]), 0.1, hold="linear")
    assert lin(0.05) == pytest.approx(1.5)


@pytest.mark.parametrize(
    "call, word",
    [
        (lambda: signals.step(np.nan), "amplitude"),
        (lambda: signals.rect(1.0, -0.1), "width"),
        (lambda: signals.from_samples(np.array([1.0, np.nan]), 0.1), "values[1]"),
        (lambda: signals.from_samples(np.array([1.0]), 0.1, hold="cubic"), "hold"),
        (lambda: signals.prbs(1.0, 0.0, 1.0), "bit_time"),
    ],
)
def test_bad_signal_parameters_are_named(call, word):
    with pytest.raises(ParameterError, match=word.replace("[", r"\[").replace("]", r"\]")):
        call()


@given(st.lists(st.floats(-1e3, 1e3), min_size=1, max_size=50), st.floats(1e-4, 1.0))
def test_zoh_reproduces_every_sample(values, dt):
    s = signals.from_samples(np.array(values), dt)
    t = dt * np.arange(len(values))
    np.testing.assert_array_equal(s(t), values)
