"""The ``feeddrive simulate`` contract."""

import numpy as np
import pandas as pd
import pytest
from typer.testing import CliRunner

from feeddrive.cli import app
from feeddrive.sim.record import CONTRACT_COLUMNS

runner = CliRunner()


@pytest.mark.parametrize("suffix", ["csv", "parquet"])
def test_simulate_writes_contract_columns(tmp_path, suffix):
    out = tmp_path / f"rec.{suffix}"
    res = runner.invoke(
        app,
        [
            "simulate",
            "--preset",
            "paper",
            "--input",
            "vrv",
            "--signal",
            "rect",
            "--amplitude",
            "1.0",
            "--width",
            "0.016",
            "--start",
            "0.008",
            "--dt",
            "0.004",
            "--samples",
            "100",
            "--out",
            str(out),
            "--plot",
            str(tmp_path / "rec.png"),
        ],
    )
    assert res.exit_code == 0, res.output
    frame = pd.read_csv(out) if suffix == "csv" else pd.read_parquet(out)
    assert tuple(frame.columns) == CONTRACT_COLUMNS
    assert len(frame) == 100
    np.testing.assert_allclose(frame["t"], 0.004 * np.arange(100), atol=1e-12)
    assert frame["vrv"][:2].tolist() == [0.0, 0.0] and frame["vrv"][2] == 1.0
    assert frame["x_p"][:3].abs().max() == 0.0  # at rest before the signal
    assert frame["v_p"].max() > 0.0
    assert (tmp_path / "rec.png").stat().st_size > 1000


def test_simulate_load_step(tmp_path):
    out = tmp_path / "fl.csv"
    res = runner.invoke(
        app,
        [
            "simulate",
            "--input",
            "fl",
            "--signal",
            "step",
            "--amplitude",
            "10230",
            "--dt",
            "0.004",
            "--samples",
            "50",
            "--out",
            str(out),
            "--seed",
            "1",
            "--line-phase",
            "0.5",
        ],
    )
    assert res.exit_code == 0, res.output
    frame = pd.read_csv(out)
    assert (frame["fl"] == 10230.0).all() and frame["x_p"].iloc[-1] > 0


@pytest.mark.parametrize("signal", ["ramp", "prbs", "chirp", "tri"])
def test_simulate_every_signal(tmp_path, signal):
    out = tmp_path / "s.csv"
    args = [
        "simulate",
        "--signal",
        signal,
        "--amplitude",
        "0.5",
        "--samples",
        "60",
        "--out",
        str(out),
    ]
    if signal == "tri":
        args += ["--width", "0.1"]
    res = runner.invoke(app, args)
    assert res.exit_code == 0, res.output
    assert len(pd.read_csv(out)) == 60


@pytest.mark.parametrize(
    "args, word",
    [
        (["--signal", "rect"], "--width"),
        (["--dt", "-1"], "dt"),
        (["--samples", "0"], "samples"),
    ],
)
def test_simulate_errors_are_one_line(tmp_path, args, word):
    import subprocess
    import sys

    cmd = [sys.executable, "-m", "feeddrive", "simulate", "--out", str(tmp_path / "x.csv"), *args]
    proc = subprocess.run(cmd, capture_output=True, text=True)
    assert proc.returncode == 1
    assert "Traceback" not in proc.stderr
    lines = [ln for ln in proc.stderr.splitlines() if ln.strip()]
    assert len(lines) == 1 and word in lines[0]
