"""Tests of the page of a saved identification result (``feeddrive report``)."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pandas as pd
import pytest
from scipy import signal
from typer.testing import CliRunner

from feeddrive.cli._app import app
from feeddrive.data import IOData
from feeddrive.exceptions import DataError
from feeddrive.ident.arx import arx
from feeddrive.report import inspect_page, render_page
from feeddrive.report.result import load_result, result_report
from feeddrive.report.sections import ORDER_ROWS

DT = 0.004
A = np.real(np.poly([0.65, 0.3973 + 0.9088j, 0.3973 - 0.9088j]))
B = np.array([0.0, 0.0, 0.0126, 0.0012])


def write_result(tmp_path: Path, *, with_data: bool = True) -> Path:
    """A result JSON in the layout of ``feeddrive identify --json``, and its data file."""
    rng = np.random.default_rng(7)
    u = np.sign(rng.standard_normal(200))
    y = signal.lfilter(B, A, u) + 1e-5 * rng.standard_normal(200)
    pd.DataFrame({"t": DT * np.arange(200), "vrv": u, "v_p": y}).to_csv(
        tmp_path / "run.csv", index=False
    )
    data = IOData(u, y, dt=DT)
    orders = []
    for m in (2, 3, 4):
        model = arx(data, order=m, delay=2)
        stats = {column: float(rng.uniform(1e-6, 1e3)) for column, _, _ in ORDER_ROWS}
        stats["equation_error"] = float(np.mean((y - model.predict(data))[m:] ** 2))
        stats["determinant_ratio"] = None if m == 4 else stats["determinant_ratio"]
        roots = [[z.real, z.imag] for z in model.poles]
        orders.append(
            {
                "order": m,
                "a": model.a[1:].tolist(),
                "b": model.b.tolist(),
                "poles": roots,
                "zeros": [],
                **stats,
            }
        )
    result = {
        "dt": DT,
        "delay": 2,
        "initial": "skip",
        "recommended_order": 3,
        "orders": orders,
        "verdicts": {"equation error": {"order": 3, "reason": "largest fall from 2 to 3"}},
    }
    if with_data:
        result["data"] = {
            "path": "run.csv",
            "input": "vrv",
            "output": "v_p",
            "input_unit": "V",
            "output_unit": "m/s",
        }
    path = tmp_path / "result.json"
    path.write_text(json.dumps(result), encoding="utf-8")
    return path


def recorded(tmp_path: Path) -> IOData:
    frame = pd.read_csv(tmp_path / "run.csv")
    return IOData.from_frame(frame, input="vrv", output="v_p", units={"vrv": "V", "v_p": "m/s"})


def test_the_page_shows_the_numbers_of_the_json(tmp_path: Path) -> None:
    result = load_result(write_result(tmp_path))
    sections, plots = result_report(result, recorded(tmp_path))
    found = inspect_page(render_page("r", sections))
    assert found.ok, found.problems
    assert found.images == len(plots) == 5
    # the order table comes first: each row of ORDER_ROWS, one value per order, in cm
    expected = []
    for column, _, squared in ORDER_ROWS:
        for entry in result.raw["orders"]:
            value = entry[column]
            if value is not None:
                expected.append(value * (1e4 if squared else 1.0))
    np.testing.assert_allclose(found.values[: len(expected)], expected, rtol=1e-12)
    assert plots["response"].curves["order-3 model"].y.size == 200


def test_models_are_rebuilt_from_the_coefficients(tmp_path: Path) -> None:
    result = load_result(write_result(tmp_path))
    model = result.models[3]
    entry = result.raw["orders"][1]
    assert model.a.tolist() == [1.0, *entry["a"]] and model.b.tolist() == entry["b"]
    assert model.delay == 2 and model.dt == DT
    assert result.units == ("V", "m/s")


def test_without_data_the_page_says_so(tmp_path: Path) -> None:
    sections, plots = result_report(load_result(write_result(tmp_path, with_data=False)))
    assert "response" not in plots
    assert "names no data file" in sections[-1].verdict
    with pytest.raises(DataError, match="names no data columns"):
        load_result(write_result(tmp_path, with_data=False)).data_columns()


def test_the_command_writes_a_self_contained_page(tmp_path: Path) -> None:
    path = write_result(tmp_path)
    out = tmp_path / "out"
    run = CliRunner().invoke(app, ["report", str(path), "--out", str(out)])
    assert run.exit_code == 0, run.output
    found = inspect_page((out / "report.html").read_text(encoding="utf-8"))
    assert found.ok and found.images == 5
    (tmp_path / "run.csv").unlink()
    run = CliRunner().invoke(app, ["report", str(path), "--out", str(out)])
    assert run.exit_code == 0 and "run.csv, which does not exist" in run.output


def test_the_page_of_a_real_identify_result(tmp_path: Path) -> None:
    csv, result, out = tmp_path / "step.csv", tmp_path / "ident.json", tmp_path / "out"
    runner = CliRunner()
    run = runner.invoke(app, ["simulate", "--out", str(csv), "--samples", "100"])
    assert run.exit_code == 0, run.output
    args = ["identify", str(csv), "--input", "vrv", "--output", "v_p", "--orders", "2-4"]
    run = runner.invoke(app, [*args, "--delay", "2", "--initial", "zero", "--json", str(result)])
    assert run.exit_code == 0, run.output
    raw = json.loads(result.read_text())
    source = raw["data"]  # where identify's record came from (the CSV has no units in its header)
    assert (source["path"], source["input"], source["output"]) == (str(csv.resolve()), "vrv", "v_p")
    assert source["input_unit"] == source["output_unit"] == ""
    run = runner.invoke(app, ["report", str(result), "--out", str(out)])
    assert run.exit_code == 0, run.output
    found = inspect_page((out / "report.html").read_text(encoding="utf-8"))
    assert found.ok and found.images == 5
    first_row = [o["equation_error"] for o in raw["orders"]]  # no unit given: shown as it is
    np.testing.assert_allclose(found.values[:3], first_row, rtol=1e-12)


@pytest.mark.parametrize("command", ["report", "reproduce"])
def test_an_output_folder_that_is_a_file_is_refused(tmp_path: Path, command: str) -> None:
    path = write_result(tmp_path)
    args = [command, str(path)] if command == "report" else [command]
    run = CliRunner().invoke(app, [*args, "--out", str(path)])
    assert run.exit_code == 1 and "is a file, must be a folder" in str(run.exception)


@pytest.mark.parametrize(
    ("content", "message"),
    [
        ("not json", "is not JSON"),
        ("[]", "not an object"),
        ('{"dt": 0.004}', "lacks key"),
    ],
)
def test_a_bad_result_is_a_data_error(tmp_path: Path, content: str, message: str) -> None:
    path = tmp_path / "bad.json"
    path.write_text(content, encoding="utf-8")
    with pytest.raises(DataError, match=message):
        load_result(path)
    with pytest.raises(DataError, match="does not exist"):
        load_result(tmp_path / "missing.json")
