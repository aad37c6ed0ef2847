"""Measurement noise at a given SNR (feeddrive.noise) and ``feeddrive simulate --noise-snr``."""

import numpy as np
import pandas as pd
import pytest
from typer.testing import CliRunner

from feeddrive.cli import app
from feeddrive.exceptions import DataError, ParameterError
from feeddrive.noise import COLOR_POLE, add_noise, measurement_noise, noise_frame


def _signal(n: int = 4000) -> np.ndarray:
    return np.sin(0.05 * np.arange(n)) + 0.3


def _snr(y: np.ndarray, noisy: np.ndarray) -> float:
    return 10 * np.log10(np.var(y) / np.var(noisy - y))


@pytest.mark.parametrize("color", ["white", "colored"])
@pytest.mark.parametrize("snr", [40.0, 20.0, 0.0])
def test_snr_is_exact(color, snr):
    y = _signal()
    assert _snr(y, add_noise(y, snr, color, seed=3)) == pytest.approx(snr, abs=1e-9)


def test_colour_and_whiteness():
    y = _signal(20000)

    def lag1(n):
        return float(n[1:] @ n[:-1] / (n @ n))

    white = add_noise(y, 10, "white", seed=1) - y
    colored = add_noise(y, 10, "colored", seed=1) - y
    assert abs(lag1(white)) < 0.03
    assert lag1(colored) == pytest.approx(COLOR_POLE, abs=0.03)


def test_reproducible_from_seed():
    y = _signal()
    np.testing.assert_array_equal(add_noise(y, 30, seed=5), add_noise(y, 30, seed=5))
    assert not np.array_equal(add_noise(y, 30, seed=5), add_noise(y, 30, seed=6))


def test_noise_frame_columns_are_independent():
    y = _signal()
    out = noise_frame({"a": y, "b": y}, 20, seed=2)
    ea, eb = out["a"] - y, out["b"] - y
    assert abs(np.corrcoef(ea, eb)[0, 1]) < 0.1
    assert _snr(y, out["b"]) == pytest.approx(20, abs=1e-9)


def test_bad_input():
    with pytest.raises(DataError, match="constant"):
        measurement_noise(np.ones(10), 20)
    with pytest.raises(ParameterError, match="color"):
        add_noise(_signal(), 20, "pink")  # type: ignore[arg-type]
    with pytest.raises(ParameterError, match="snr_db"):
        add_noise(_signal(), float("inf"))


def _simulate(tmp_path, name, *extra):
    out = tmp_path / name
    args = "simulate --signal prbs --amplitude 1 --samples 400 --seed 7".split()
    res = CliRunner().invoke(app, [*args, "--out", str(out), *extra])
    assert res.exit_code == 0, res.output
    return pd.read_csv(out)


def test_cli_noise_keeps_the_clean_record(tmp_path):
    clean = _simulate(tmp_path, "clean.csv")
    noisy = _simulate(tmp_path, "noisy.csv", "--noise-snr", "30", "--noise-color", "colored")
    again = _simulate(tmp_path, "again.csv", "--noise-snr", "30", "--noise-color", "colored")
    pd.testing.assert_frame_equal(noisy, again)
    for col in ("t", "vrv", "fl"):
        np.testing.assert_array_equal(noisy[col], clean[col])
    for col in ("x_p", "v_p", "i_a"):
        assert _snr(clean[col].to_numpy(), noisy[col].to_numpy()) == pytest.approx(30, abs=0.01)
