"""PulseTransferFunction: responses, roots, pole meaning, conversions."""

from __future__ import annotations

import json

import control
import numpy as np
import pytest
from scipy.signal import lfilter

from feeddrive import IOData, ParameterError, PulseTransferFunction

T = 0.004
# The paper's Table 1 third-order model, rebuilt from its printed poles and zero (d = 2).
POLES_T1_M3 = [0.6519, 0.3973 + 0.9088j, 0.3973 - 0.9088j]
ZERO_T1_M3 = -6.5969


def _paper_model() -> PulseTransferFunction:
    a = np.real(np.poly(POLES_T1_M3))
    return PulseTransferFunction(a, [0.0, 0.0, 1.0, -ZERO_T1_M3], 2, dt=T)


def test_roots_gain_and_responses() -> None:
    g = _paper_model()
    assert (g.order, g.delay) == (3, 2)
    np.testing.assert_allclose(np.sort_complex(g.poles), np.sort_complex(POLES_T1_M3), atol=1e-12)
    np.testing.assert_allclose(g.zeros, [ZERO_T1_M3], atol=1e-12)
    step = g.step(4000)
    assert step[0] == step[1] == 0.0  # two samples of delay
    assert step[-1] == pytest.approx(g.dcgain, rel=1e-9)
    np.testing.assert_allclose(np.cumsum(g.impulse(200)), g.step(200), atol=1e-12)
    u = np.random.default_rng(0).standard_normal(300)
    np.testing.assert_array_equal(g.simulate(u), lfilter(g.b, g.a, u))


def test_predict_is_the_one_step_predictor_of_eq_3() -> None:
    g = _paper_model()
    rng = np.random.default_rng(1)
    u, y = rng.standard_normal(50), rng.standard_normal(50)
    pad_u, pad_y = np.r_[np.zeros(3), u], np.r_[np.zeros(3), y]
    expected = [
        sum(g.b[i] * pad_u[k + 3 - i] for i in range(4))
        - sum(g.a[i] * pad_y[k + 3 - i] for i in range(1, 4))
        for k in range(50)
    ]
    np.testing.assert_allclose(g.predict(IOData(u=u, y=y, dt=T)), expected, atol=1e-12)


def test_pole_table_gives_the_paper_resonance_and_time_constant() -> None:
    table = _paper_model().pole_table().sort_values("freq_hz")
    real, pair = table.iloc[0], table.iloc[1]
    assert real["time_constant_s"] == pytest.approx(9.35e-3, rel=2e-3)
    assert real["damping"] == pytest.approx(1.0)
    assert pair["freq_hz"] == pytest.approx(46.1, abs=0.05)
    assert pair["damping"] == pytest.approx(0.0071, abs=2e-4)
    assert pair["magnitude"] == pytest.approx(abs(POLES_T1_M3[1]))


def test_pole_table_round_trips_a_continuous_pole_pair() -> None:
    wn, zeta = 2 * np.pi * 30.0, 0.2
    s = -zeta * wn + 1j * wn * np.sqrt(1 - zeta**2)
    z = np.exp(s * T)
    g = PulseTransferFunction(np.real(np.poly([z, np.conj(z)])), [0.0, 1.0, 0.0], 1, dt=T)
    row = g.pole_table().iloc[0]
    assert row["freq_hz"] == pytest.approx(30.0, rel=1e-12)
    assert row["damping"] == pytest.approx(0.2, rel=1e-12)
    assert row["time_constant_s"] == pytest.approx(1 / (zeta * wn), rel=1e-12)


def test_frequency_response_matches_python_control() -> None:
    g = _paper_model()
    f = np.array([0.0, 10.0, 46.1, 124.9])
    h = g.freqresp(f)
    assert h[0] == pytest.approx(g.dcgain, rel=1e-12)
    sys = g.to_control()
    assert sys.dt == T
    expected = np.array([complex(sys(np.exp(2j * np.pi * fk * T))) for fk in f])
    np.testing.assert_allclose(h, expected, rtol=1e-10)
    assert control.dcgain(sys) == pytest.approx(g.dcgain, rel=1e-10)


def test_control_round_trip_keeps_coefficients_and_delay() -> None:
    g = _paper_model()
    back = PulseTransferFunction.from_control(g.to_control())
    np.testing.assert_allclose(back.a, g.a, rtol=1e-14)
    np.testing.assert_allclose(back.b, g.b, rtol=1e-14)
    assert (back.delay, back.dt) == (2, T)
    scaled = PulseTransferFunction.from_control(control.tf([2.0, 1.0], [2.0, -1.0, 0.5], 0.01))
    np.testing.assert_allclose(scaled.a, [1.0, -0.5, 0.25])
    np.testing.assert_allclose(scaled.b, [0.0, 1.0, 0.5])
    assert scaled.delay == 1
    with pytest.raises(ParameterError, match="discrete-time"):
        PulseTransferFunction.from_control(control.tf([1.0], [1.0, 1.0]))
    with pytest.raises(ParameterError, match="numerator degree 2 > denominator degree 1"):
        PulseTransferFunction.from_control(control.tf([1.0, 0.0, 0.0], [1.0, 0.5], 0.01))


def test_json_round_trip_is_exact() -> None:
    g = _paper_model()
    back = PulseTransferFunction.from_dict(json.loads(json.dumps(g.to_dict())))
    np.testing.assert_array_equal(back.a, g.a)
    np.testing.assert_array_equal(back.b, g.b)
    assert (back.delay, back.dt) == (g.delay, g.dt)
    with pytest.raises(ParameterError, match="lacks key 'dt'"):
        PulseTransferFunction.from_dict({"a": [1.0], "b": [1.0], "delay": 0})


@pytest.mark.parametrize(
    ("a", "b", "delay", "dt", "message"),
    [
        ([2.0, 0.5], [0.0, 1.0], 1, T, r"a\[0\] == 2.0, must be 1"),
        ([1.0, 0.5], [0.0, 1.0, 2.0], 1, T, "len.b. == 3, must equal len.a. == 2"),
        ([1.0, 0.5], [0.1, 1.0], 1, T, r"b\[:1\] == \[0.1\], must be zero for delay 1"),
        ([1.0, 0.5], [0.0, 1.0], 2, T, "delay == 2, must be in 0..order == 1"),
        ([1.0, 0.5], [0.0, 1.0], 1, 0.0, "dt == 0.0"),
        ([1.0, np.nan], [0.0, 1.0], 1, T, "finite numbers"),
    ],
)
def test_invalid_models_are_refused(a: list, b: list, delay: int, dt: float, message: str) -> None:
    with pytest.raises(ParameterError, match=message):
        PulseTransferFunction(a, b, delay, dt=dt)
