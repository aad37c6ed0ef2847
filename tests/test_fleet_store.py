"""The results store on SQLite and (when configured) PostgreSQL: idempotent, versioned, shared."""

from __future__ import annotations

import subprocess
import sys
from datetime import UTC, datetime
from pathlib import Path

import pytest
import sqlalchemy as sa
from hypothesis import given
from hypothesis import strategies as st

from feeddrive.exceptions import DataError
from feeddrive.fleet.store import SCHEMA_VERSION, Store, file_hash, store_url
from fleet_data import DETECT, fleet, records
from fleet_data import store_url as backend_url

BACKENDS = ["sqlite", "postgresql"]


def _row(i: int, **extra: object) -> dict[str, object]:
    return {
        "data_hash": f"{i:064x}",
        "path": f"/records/{i}.parquet",
        "package_version": "0.1.0",
        "status": "ok",
        "axis": f"m{i % 3:03d}-x",
        "time": datetime(2024, 1, 1 + i % 28, 6, tzinfo=UTC),
        **extra,
    }


@pytest.mark.parametrize("backend", BACKENDS)
def test_idempotent_insert_and_schema_version(backend: str, tmp_path: Path) -> None:
    store = Store(backend_url(backend, tmp_path))
    assert store.schema_version == SCHEMA_VERSION
    assert store.add([_row(i) for i in range(10)]) == 10
    assert store.add([_row(i) for i in range(5, 15)]) == 5  # 5..9 stored already
    assert store.add([]) == 0
    assert store.count() == 15
    assert store.stored([f"{i:064x}" for i in (3, 14, 99)]) == {f"{3:064x}", f"{14:064x}"}
    again = Store(store.url)  # reopening creates nothing and keeps every row
    assert again.count() == 15
    frame = again.frame(axis="m001-x")
    assert len(frame) == 5 and (frame["axis"] == "m001-x").all()
    assert str(frame["time"].dt.tz) == "UTC"
    again.close()
    with store.engine.begin() as conn:
        conn.execute(sa.text("UPDATE schema_version SET version = 99"))
    with pytest.raises(DataError, match="schema version 99; this feeddrive writes version 1"):
        Store(store.url)
    store.close()


@pytest.mark.parametrize("backend", BACKENDS)
def test_rows_round_trip_json_and_failures(backend: str, tmp_path: Path) -> None:
    store = Store(backend_url(backend, tmp_path))
    poles = [[0.39, 0.9], [0.39, -0.9], [0.72, 0.0]]
    store.add([_row(1, poles=poles, a=[1.0, -1.5, 0.7], resonance_hz=46.3, order=3)])
    store.add([_row(2, status="failed", reason="DataError: not a Parquet file")])
    ok = store.frame()
    assert ok["poles"].iloc[0] == poles and ok["order"].iloc[0] == 3
    assert ok["resonance_hz"].iloc[0] == 46.3
    failed = store.frame(status="failed")
    assert failed["reason"].tolist() == ["DataError: not a Parquet file"]
    assert store.count("failed") == 1 and store.count("ok") == 1
    with pytest.raises(DataError, match="unknown column"):
        store.add([_row(3, colour="red")])
    with pytest.raises(DataError, match="missing \\['status'\\]"):
        store.add([{**_row(4), "status": None}])
    store.close()


@given(
    content=st.binary(min_size=0, max_size=4096),
    value=st.floats(allow_nan=False, allow_infinity=False, width=64),
)
def test_hash_and_stored_values_round_trip(tmp_path_factory, content: bytes, value: float) -> None:
    folder = tmp_path_factory.mktemp("hash")
    path = folder / "record.bin"
    path.write_bytes(content)
    digest = file_hash(path)
    assert len(digest) == 64 and digest == file_hash(path)
    store = Store(folder / "store.sqlite")
    row = {**_row(0), "data_hash": digest, "friction_n": value, "a": [value, 1.0]}
    assert store.add([row]) == 1 and store.add([row]) == 0
    back = store.frame().iloc[0]
    assert back["data_hash"] == digest and back["friction_n"] == value and back["a"] == [value, 1.0]
    store.close()


def test_url_or_path(tmp_path: Path) -> None:
    assert store_url(tmp_path / "a.sqlite") == f"sqlite:///{tmp_path / 'a.sqlite'}"
    assert store_url("postgresql+psycopg://u@h/db") == "postgresql+psycopg://u@h/db"
    store = Store(tmp_path / "sub" / "new.sqlite")  # the folder is created
    with store.engine.connect() as conn:
        assert conn.exec_driver_sql("PRAGMA journal_mode").scalar() == "wal"
        assert conn.exec_driver_sql("PRAGMA busy_timeout").scalar() == 60000
    with pytest.raises(DataError, match="--store"):
        Store("nosuchdialect://x/y")


@pytest.mark.slow
@pytest.mark.parametrize("backend", BACKENDS)
def test_two_runs_write_one_store_at_once(backend: str, tmp_path: Path) -> None:
    """Two ``fleet identify`` processes over overlapping records: every record once."""
    url = backend_url(backend, tmp_path)
    folder = fleet(**DETECT)
    patterns = (f"{folder}/m00[0-2]-*/*.parquet", f"{folder}/m00[1-3]-*/*.parquet")
    command = [sys.executable, "-m", "feeddrive", "fleet", "identify"]
    runs = [
        subprocess.Popen(
            [*command, pattern, "--store", url, "--workers", "0"],
            stdout=subprocess.PIPE,
            stderr=subprocess.PIPE,
            text=True,
        )
        for pattern in patterns
    ]
    outputs = [run.communicate(timeout=120) for run in runs]
    assert [run.returncode for run in runs] == [0, 0], outputs
    store = Store(url)
    assert store.count() == len(records(folder)) == 480  # 360 each, 240 of them in both
    assert set(store.frame(status=None)["data_hash"]) == {file_hash(p) for p in records(folder)}
    store.close()
