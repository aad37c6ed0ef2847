"""The results store on SQLite and (when configured) PostgreSQL: idempotent, versioned, shared."""

from __future__ import annotations

import subprocess
import sys
from datetime import UTC, datetime, timedelta, timezone
from pathlib import Path

import pandas as pd
import pytest
import sqlalchemy as sa
from hypothesis import given
from hypothesis import strategies as st

from feeddrive.cli import main
from feeddrive.exceptions import DataError
from feeddrive.fleet.store import SCHEMA_VERSION, Store, StoredRow, file_hash, store_url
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
    assert store.add([_row(i) for i in range(10)]) == {f"{i:064x}" for i in range(10)}
    added = store.add([_row(i) for i in range(5, 15)])  # 5..9 stored already
    assert added == {f"{i:064x}" for i in range(10, 15)}
    assert store.add([]) == set()
    assert store.count() == 15
    found = store.stored([f"{i:064x}" for i in (3, 14, 99)])
    assert found == {f"{i:064x}": StoredRow("ok", None, None) for i in (3, 14)}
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
    assert store.add([row]) == {digest} and store.add([row]) == set()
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


@pytest.mark.parametrize("backend", BACKENDS)
def test_times_are_stored_in_utc(backend: str, tmp_path: Path) -> None:
    """A -03:00 time comes back as the same instant (SQLite keeps no offset: converted first)."""
    store = Store(backend_url(backend, tmp_path))
    local = datetime(2024, 1, 5, 22, 30, tzinfo=timezone(timedelta(hours=-3)))
    store.add([_row(1, time=local, day=4)])
    back = store.frame().iloc[0]
    assert back["time"] == pd.Timestamp("2024-01-06T01:30:00Z") == local
    assert back["time"].date().isoformat() == "2024-01-06" and back["day"] == 4
    assert str(back["identified_at"].tz) == "UTC"
    with pytest.raises(DataError, match="time: 2024-01-05T22:30:00 has no UTC offset"):
        store.add([_row(2, time=local.replace(tzinfo=None))])
    assert store.count() == 1
    store.close()


@pytest.mark.parametrize("backend", BACKENDS)
@pytest.mark.parametrize(
    ("value", "message"),
    [
        (
            {"axis": "m" * 65},
            "axis: 'mmmmmmmmmmmmmmmmmmmm'... is 65 characters, the store holds 64",
        ),
        ({"order": "three"}, "order: 'three' is a str, must be an integer"),
        ({"day": True}, "day: True is a bool, must be an integer"),
        ({"resonance_hz": "46 Hz"}, "resonance_hz: '46 Hz' is a str, must be a number"),
        ({"a": [1.0, float("nan")]}, "a: .* is not JSON without NaN"),
        ({"poles": {1, 2}}, "poles: .* is not JSON"),
        ({"time": "2024-01-01"}, "time: '2024-01-01' is a str, must be a datetime"),
        ({"status": "lost"}, r"status == 'lost', must be one of \['ok', 'failed'\]"),
    ],
)
def test_rows_are_checked_before_they_are_sent(backend, tmp_path, value, message) -> None:
    """A value the column cannot hold is a DataError naming it; nothing of the batch is written."""
    store = Store(backend_url(backend, tmp_path))
    with pytest.raises(DataError, match=f"identification row of /records/2.parquet: {message}"):
        store.add([_row(1), _row(2, **value)])
    assert store.count() == 0
    store.close()


def test_replace_failed_rows(tmp_path: Path) -> None:
    store = Store(tmp_path / "s.sqlite")
    store.add([_row(1, status="failed", reason="OSError: disk gone"), _row(2)])
    assert store.add([_row(1, resonance_hz=46.0)]) == set()  # skipped: stored already
    again = store.add([_row(1, resonance_hz=46.0), _row(2, order=4)], replace_failed=True)
    assert again == {f"{1:064x}"}  # the failed row replaced; the ok row kept
    rows = store.frame(status=None).set_index("data_hash")
    assert len(rows) == 2 and (rows["status"] == "ok").all()
    assert rows.loc[f"{1:064x}", "resonance_hz"] == 46.0 and pd.isna(rows.loc[f"{2:064x}", "order"])
    store.close()


def test_database_errors_are_one_line_data_errors(tmp_path: Path, monkeypatch, capsys) -> None:
    """A store whose table went away, and a store path that is a folder: one line, no traceback."""
    store = Store(tmp_path / "s.sqlite")
    with store.engine.begin() as conn:
        conn.execute(sa.text("DROP TABLE identifications"))
    name = f"store Store('sqlite:///{tmp_path / 's.sqlite'}')"
    for operation in (
        lambda: store.add([_row(1)]),
        lambda: store.count(),
        lambda: store.frame(),
        lambda: store.stored(["0" * 64]),
    ):
        with pytest.raises(DataError) as error:
            operation()
        text = str(error.value)
        assert text.startswith(f"{name}: cannot ") and "no such table" in text, text
        assert "\n" not in text
    store.close()
    folder = tmp_path / "a-folder"
    folder.mkdir()
    monkeypatch.setattr(sys, "argv", ["feeddrive", "fleet", "trends", "--store", str(folder)])
    with pytest.raises(SystemExit) as exit_:
        main()
    assert exit_.value.code == 1
    assert capsys.readouterr().err.splitlines() == [
        f"feeddrive: error: store Store('sqlite:///{folder}'): cannot open: "
        "OperationalError: (sqlite3.OperationalError) unable to open database file"
    ]


@pytest.mark.parametrize(
    "url",
    [
        "postgresql+psycopg://fleet:s3cret@127.0.0.1:1/db",  # nothing listens on port 1
        "nosuchdialect://fleet:s3cret@host/db",
        "sqlite://fleet:s3cret@//tmp/fleet.sqlite",  # SQLite takes no password
        "postgresql+psycopg://fleet:s3cret@host:port/db",  # not a URL
    ],
)
def test_messages_hide_the_password(url: str) -> None:
    with pytest.raises(DataError) as error:
        Store(url)
    text = str(error.value)
    assert "s3cret" not in text and "fleet:***@" in text, text
    assert "\n" not in text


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
