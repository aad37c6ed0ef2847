"""``feeddrive identify``: files in, table and JSON out, one-line errors."""

from __future__ import annotations

import json
import sys
from pathlib import Path

import numpy as np
import pandas as pd
import pytest
from scipy.signal import lfilter
from typer.testing import CliRunner

from feeddrive.cli import main
from feeddrive.cli._app import app

DT = 0.004


def _frame(n: int = 400) -> pd.DataFrame:
    rng = np.random.default_rng(12)
    u = rng.standard_normal(n)
    y = lfilter([0.0, 0.0, 0.5, -0.2], np.real(np.poly([0.8, 0.4 + 0.8j, 0.4 - 0.8j])), u)
    y = y + 1e-4 * rng.standard_normal(n)
    return pd.DataFrame({"t": DT * np.arange(n), "vrv": u, "v_p": y})


@pytest.fixture
def csv_file(tmp_path: Path) -> Path:
    path = tmp_path / "step.csv"
    _frame().to_csv(path, index=False)
    return path


def test_table_to_stdout_and_json_contract(csv_file: Path, tmp_path: Path) -> None:
    out = tmp_path / "scan.json"
    args = [
        "identify",
        str(csv_file),
        "--input",
        "vrv",
        "--output",
        "v_p",
        "--orders",
        "2-5",
        "--delay",
        "2",
    ]
    result = CliRunner().invoke(app, [*args, "--json", str(out)])
    assert result.exit_code == 0, result.output
    assert "Model order, m" in result.stdout and "Recommended order: 3" in result.stdout
    d = json.loads(out.read_text())
    assert (d["dt"], d["delay"], d["initial"], d["recommended_order"]) == (
        pytest.approx(DT),
        2,
        "skip",
        3,
    )
    assert [o["order"] for o in d["orders"]] == [2, 3, 4, 5]
    keys = {
        "order",
        "a",
        "b",
        "poles",
        "zeros",
        "equation_error",
        "response_error",
        "condition_number",
        "determinant",
        "determinant_ratio",
        "a_tilde",
        "aic",
        "fpe",
        "bic",
    }
    assert all(keys <= set(o) for o in d["orders"])
    assert d["verdicts"]["equation_error"]["order"] == 3


def test_parquet_with_dt_auto_delay_and_json_on_stdout(tmp_path: Path) -> None:
    path = tmp_path / "step.parquet"
    _frame().drop(columns="t").to_parquet(path)
    args = [
        "identify",
        str(path),
        "--input",
        "vrv",
        "--output",
        "v_p",
        "--dt",
        "0.004",
        "--orders",
        "2-5",
        "--delay",
        "auto",
        "--initial",
        "zero",
        "--json",
        "-",
    ]
    result = CliRunner().invoke(app, args)
    assert result.exit_code == 0, result.output
    d = json.loads(result.stdout)
    assert (d["delay"], d["initial"], d["recommended_order"]) == (2, "zero", 3)


@pytest.mark.parametrize(
    ("extra", "message"),
    [
        (["--orders", "5-2"], "need 1 <= lo <= hi"),
        (["--orders", "two"], "give an order m or a range"),
        (["--delay", "-1"], "give the delay in samples"),
        (["--initial", "rest"], "rest"),
    ],
)
def test_usage_errors_exit_2(csv_file: Path, extra: list[str], message: str) -> None:
    result = CliRunner().invoke(
        app, ["identify", str(csv_file), "--input", "vrv", "--output", "v_p", *extra]
    )
    assert result.exit_code == 2
    assert message in result.output


def _run_main(
    monkeypatch: pytest.MonkeyPatch, capsys: pytest.CaptureFixture, *args: str
) -> tuple[int, str]:
    monkeypatch.setattr(sys, "argv", ["feeddrive", *args])
    with pytest.raises(SystemExit) as exc:
        main()
    return int(exc.value.code or 0), capsys.readouterr().err


def test_data_errors_are_one_line_and_exit_1(
    csv_file: Path, tmp_path: Path, monkeypatch: pytest.MonkeyPatch, capsys: pytest.CaptureFixture
) -> None:
    code, err = _run_main(
        monkeypatch, capsys, "identify", str(csv_file), "--input", "vrv", "--output", "x_p"
    )
    assert code == 1
    assert err.strip().splitlines() == [
        f"feeddrive: error: {csv_file}: no column 'x_p'; columns are 't', 'vrv', 'v_p'"
    ]
    jitter = _frame()
    jitter.loc[7, "t"] += 1e-4
    bad = tmp_path / "jitter.csv"
    jitter.to_csv(bad, index=False)
    code, err = _run_main(
        monkeypatch, capsys, "identify", str(bad), "--input", "vrv", "--output", "v_p"
    )
    assert code == 1 and "is not uniform at row 7" in err
    (tmp_path / "x.mat").write_text("not a MAT file")
    code, err = _run_main(
        monkeypatch, capsys, "identify", str(tmp_path / "x.mat"), "--input", "u", "--output", "y"
    )
    assert code == 1 and "not a readable MAT file" in err
    code, err = _run_main(
        monkeypatch, capsys, "identify", str(tmp_path / "none.csv"), "--input", "u", "--output", "y"
    )
    assert code == 1 and "no such file" in err
    code, err = _run_main(  # an output that cannot be written: one line too, no traceback
        monkeypatch, capsys, "identify", str(csv_file), "--input", "vrv", "--output", "v_p",
        "--json", str(tmp_path / "missing" / "r.json"),
    )
    assert code == 1 and "Traceback" not in err
    assert err.strip().splitlines()[-1].startswith("feeddrive: error: ")
