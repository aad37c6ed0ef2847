"""Bad input: every failure of a reader is our DataError naming the file (and column, row).

Random bytes, truncated files, wrong delimiters, text in numeric columns, NaN
gaps, empty files and rows of the wrong length. Bounded examples keep the file
well under 30 s.
"""

from __future__ import annotations

import io
from pathlib import Path

import h5py
import numpy as np
import pandas as pd
import pytest
import scipy.io
from hypothesis import given, settings
from hypothesis import strategies as st

from feeddrive import DataError, IOData
from feeddrive.io import read

SUFFIXES = (".csv", ".tsv", ".dat", ".txt", ".parquet", ".mat", ".h5", "")
FUZZ = settings(max_examples=100, deadline=None)


@pytest.fixture(scope="module")
def folder(tmp_path_factory: pytest.TempPathFactory) -> Path:
    return tmp_path_factory.mktemp("fuzz")


def _read_or_data_error(path: Path, **kwargs: object) -> IOData | list[IOData] | None:
    """read(), which must succeed with finite samples or fail with a DataError naming ``path``."""
    try:
        out = read(path, **kwargs)  # type: ignore[arg-type]
    except DataError as exc:
        assert str(path) in str(exc), str(exc)
        assert "\n" not in str(exc).strip()
        return None
    for rec in out if isinstance(out, list) else [out]:
        assert np.isfinite(rec.u).all() and np.isfinite(rec.y).all()
    return out


@FUZZ
@given(raw=st.binary(max_size=600), suffix=st.sampled_from(SUFFIXES))
def test_random_bytes(folder: Path, raw: bytes, suffix: str) -> None:
    path = folder / f"random{suffix}"
    path.write_bytes(raw)
    _read_or_data_error(path, input="1", output="2", dt=0.1)


def _valid_files(folder: Path) -> dict[str, bytes]:
    rng = np.random.default_rng(3)
    frame = pd.DataFrame(
        {"t": 0.01 * np.arange(50), "u": rng.normal(size=50), "y": rng.normal(size=50)}
    )
    out = {".csv": frame.to_csv(index=False).encode()}
    buf = io.BytesIO()
    frame.to_parquet(buf)
    out[".parquet"] = buf.getvalue()
    mat = folder / "valid.mat"
    scipy.io.savemat(mat, {c: frame[c].to_numpy() for c in frame})
    out[".mat"] = mat.read_bytes()
    h5 = folder / "valid.h5"
    with h5py.File(h5, "w") as f:
        for c in frame:
            f[c] = frame[c].to_numpy()
    out[".h5"] = h5.read_bytes()
    return out


@FUZZ
@given(suffix=st.sampled_from((".csv", ".parquet", ".mat", ".h5")), cut=st.floats(0.0, 0.999))
def test_truncated_files(folder: Path, suffix: str, cut: float) -> None:
    raw = _valid_files(folder)[suffix]
    path = folder / f"truncated{suffix}"
    path.write_bytes(raw[: int(cut * len(raw))])
    out = _read_or_data_error(path, input="u", output="y")
    if out is not None and suffix == ".csv":  # a cut CSV is a shorter valid table, or an error
        assert isinstance(out, IOData) and len(out) <= 50


_CELLS = st.lists(
    st.lists(st.floats(-1e6, 1e6, allow_nan=False, allow_infinity=False), min_size=2, max_size=2),
    min_size=3,
    max_size=30,
)


@FUZZ
@given(rows=_CELLS, sep=st.sampled_from([",", ";", "\t", " ", "|"]), comma=st.booleans())
def test_delimiters_and_decimal_marks_round_trip(
    folder: Path, rows: list, sep: str, comma: bool
) -> None:
    comma = comma and sep != ","

    def cell(v: float) -> str:
        text = repr(float(v))
        return text.replace(".", ",") if comma else text

    text = f"u{sep}y\n" + "".join(f"{cell(a)}{sep}{cell(b)}\n" for a, b in rows)
    path = folder / "delim.csv"
    path.write_text(text)
    data = read(path, input="u", output="y", dt=1.0)
    np.testing.assert_array_equal(data.u, [r[0] for r in rows])
    np.testing.assert_array_equal(data.y, [r[1] for r in rows])


@FUZZ
@given(
    rows=_CELLS,
    row=st.integers(0, 29),
    junk=st.sampled_from(["abc", "", "1.2.3", "--", "NaN", "0x1F", "1,5e"]),
    column=st.sampled_from(["u", "y"]),
)
def test_text_and_gaps_in_numeric_columns_name_column_and_row(
    folder: Path, rows: list, row: int, junk: str, column: str
) -> None:
    row = row % len(rows)
    frame = pd.DataFrame(rows, columns=["u", "y"]).astype(object)
    frame.loc[row, column] = junk
    path = folder / "junk.csv"
    frame.to_csv(path, index=False)
    with pytest.raises(DataError) as exc:
        read(path, input="u", output="y", dt=1.0)
    assert str(path) in str(exc.value)
    assert f"column {column!r}" in str(exc.value) and f"row {row}" in str(exc.value)


@pytest.mark.parametrize("text", ["", "\n\n  \n", "u,y\n", "u;y\n\n"])
def test_empty_files(folder: Path, text: str) -> None:
    path = folder / "empty.csv"
    path.write_text(text)
    with pytest.raises(DataError, match=r"empty\.csv: .*(empty|no data rows)"):
        read(path, input="u", output="y", dt=1.0)


@FUZZ
@given(rows=_CELLS, row=st.integers(0, 29), extra=st.booleans())
def test_rows_of_the_wrong_length(folder: Path, rows: list, row: int, extra: bool) -> None:
    row = row % len(rows)
    lines = [f"{a},{b}" for a, b in rows]
    lines[row] = lines[row] + ",7" if extra else lines[row].split(",")[0]
    path = folder / "ragged.csv"
    path.write_text("u,y\n" + "\n".join(lines) + "\n")
    with pytest.raises(DataError) as exc:
        read(path, input="u", output="y", dt=1.0)
    assert str(path) in str(exc.value)
