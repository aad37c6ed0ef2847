"""ARMAX (extended LS, recursive, prediction error), ARMA and the DDS sequence on known systems."""

import json

import numpy as np
import pytest
from scipy.signal import lfilter
from typer.testing import CliRunner

from feeddrive import ARMA, ARMAX, IOData, RecursiveARMAX, arx, dds_sequence, order_scan
from feeddrive.cli import app
from feeddrive.exceptions import DataError, ParameterError
from noisy_system import A, B, record

C = np.array([1.0, -0.5, 0.2])
SIGMA = 0.3


def armax_record(n: int = 3000, seed: int = 0) -> IOData:
    rng = np.random.default_rng(seed)
    u = np.sign(rng.standard_normal(n))
    y = lfilter(B, A, u) + lfilter(C, A, SIGMA * rng.standard_normal(n))
    return IOData(u, y, dt=0.01)


def test_prediction_error_recovers_the_system():
    fit = ARMAX(order=2, delay=1, noise_order=2).fit(armax_record())
    np.testing.assert_allclose(fit.model_.a, A, atol=0.02)
    np.testing.assert_allclose(fit.model_.b, B, atol=0.02)
    np.testing.assert_allclose(fit.c_, C, atol=0.05)
    assert fit.noise_variance_ == pytest.approx(SIGMA**2, rel=0.06)
    assert fit.converged_ and fit.n_params_ == 6
    np.testing.assert_allclose(fit.noise_model_.b, fit.c_)
    np.testing.assert_allclose(fit.noise_model_.a, fit.model_.a)


def test_refinement_does_not_increase_the_prediction_error():
    data = armax_record(seed=1)
    els = ARMAX(order=2, delay=1, refine=False, max_iter=100).fit(data)
    pem = ARMAX(order=2, delay=1).fit(data)
    assert pem.noise_variance_ <= els.noise_variance_ * (1 + 1e-12)
    np.testing.assert_allclose(els.model_.a, A, atol=0.05)


def test_recursive_els_tracks_the_batch_estimate():
    data = armax_record(n=6000, seed=2)
    rec = RecursiveARMAX(order=2, delay=1, keep_history=True).fit(data)
    np.testing.assert_allclose(rec.model_.a, A, atol=0.03)
    np.testing.assert_allclose(rec.c_, C, atol=0.1)
    assert rec.history_.shape == (data.y.size - 2, 6)
    early = np.abs(rec.history_[100, :4] - rec.coef_[:4]).max()
    late = np.abs(rec.history_[-100, :4] - rec.coef_[:4]).max()
    assert late < early


def test_white_measurement_noise_gives_c_near_a():
    data = record(10.0, seed=3, n=4000)
    fit = ARMAX(order=2, delay=1).fit(data)
    np.testing.assert_allclose(fit.c_, A, atol=0.1)
    assert np.abs(fit.model_.a - A).max() < np.abs(arx(data, 2, 1).a - A).max() / 4


def test_too_short_a_record_for_the_noise_order():
    data = armax_record(n=12)
    with pytest.raises(DataError, match="parameters needs at least"):
        ARMAX(order=2, delay=1, noise_order=8).fit(data)
    with pytest.raises(ParameterError, match="noise_order"):
        ARMAX(order=2, noise_order=0).fit(data)


def test_noise_on_the_unit_circle_is_reported():
    rng = np.random.default_rng(5)
    u = np.sign(rng.standard_normal(3000))
    e = 0.2 * rng.standard_normal(3000)
    y = lfilter(B, A, u) + lfilter([1.0, -1.0], A, e)  # differenced noise: C(1) == 0
    with pytest.warns(RuntimeWarning, match="unit circle"):
        ARMAX(order=2, delay=1, noise_order=1).fit(IOData(u, y, dt=0.01))


def test_arma_recovers_a_time_series():
    rng = np.random.default_rng(6)
    y = lfilter([1.0, 0.4], A, rng.standard_normal(4000))
    fit = ARMA(order=2, noise_order=1).fit(y, dt=0.01)
    np.testing.assert_allclose(fit.a_, A, atol=0.02)
    np.testing.assert_allclose(fit.c_, [1.0, 0.4], atol=0.05)
    assert fit.model_.order == 2 and fit.model_.delay == 0
    with pytest.raises(DataError, match="needs at least"):
        ARMA(order=2, noise_order=1).fit(y[:3], dt=0.01)


@pytest.mark.parametrize(
    ("poles", "expected"),
    [
        ([0.95 * np.exp(0.5j), 0.95 * np.exp(-0.5j)], 1),
        ([0.95 * np.exp(0.5j), 0.95 * np.exp(-0.5j), 0.9 * np.exp(2j), 0.9 * np.exp(-2j)], 2),
    ],
)
def test_dds_sequence_stops_at_the_adequate_order(poles, expected):
    a = np.real(np.poly(poles))
    y = lfilter([1.0, 0.3], a, np.random.default_rng(8).standard_normal(4000))
    seq = dds_sequence(y, dt=0.01, max_n=3)
    assert seq.adequate_n == expected, seq.table
    assert seq.table.loc[expected, "f_pvalue"] >= 0.05
    assert seq.table.loc[1 : expected - 1, "f_pvalue"].lt(0.05).all()
    assert seq.adequate.order == 2 * expected


def test_scan_and_cli_report_the_noise_polynomial(tmp_path):
    data = armax_record(n=1500)
    scan = order_scan(data, orders=range(2, 4), method="armax")
    d = scan.to_dict()
    np.testing.assert_allclose(d["orders"][0]["c"], scan.noise[2][1:])
    assert scan.table.at[2, "n_params"] == 6 and bool(scan.table.at[2, "white"])
    path = tmp_path / "rec.csv"
    data.to_frame().to_csv(path, index=False)
    out = tmp_path / "scan.json"
    args = "--input u --output y --dt 0.01 --orders 2-3 --method armax".split()
    res = CliRunner().invoke(app, ["identify", str(path), *args, "--json", str(out)])
    assert res.exit_code == 0, res.output
    payload = json.loads(out.read_text())
    assert payload["method"] == "armax"
    assert all(len(o["c"]) == o["order"] for o in payload["orders"])
