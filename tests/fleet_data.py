"""Generated fleets and stores shared by the fleet tests (each made once per test run)."""

from __future__ import annotations

import atexit
import json
import os
import shutil
import tempfile
from functools import cache
from pathlib import Path

import pyarrow.parquet as pq
import pytest
import sqlalchemy as sa

from feeddrive.fleet.generate import generate

_ROOT = Path(tempfile.mkdtemp(prefix="feeddrive-fleet-tests-"))
atexit.register(shutil.rmtree, _ROOT, ignore_errors=True)

#: a tiny fleet: 2 machines x 3 axes x 4 days = 24 records
TINY = {"machines": 2, "days": 4, "seed": 5}
#: the detection fleet: 4 machines x 3 axes x 40 days = 480 records, 3 of the axes wear
DETECT = {"machines": 4, "days": 40, "seed": 1}
POSTGRES_ENV = "FEEDDRIVE_TEST_POSTGRES_URL"


@cache
def fleet(machines: int, days: int, seed: int) -> Path:
    """The folder of a generated fleet (generated on first use)."""
    out = _ROOT / f"fleet-{machines}-{days}-{seed}"
    generate(machines, days, out, seed=seed)
    return out


def records(folder: Path) -> list[Path]:
    """The record files of a generated fleet, sorted."""
    return sorted(folder.glob("*/*.parquet"))


def copy_fleet(folder: Path, target: Path) -> Path:
    """A private copy of a fleet's folder (for tests that damage files)."""
    shutil.copytree(folder, target)
    return target


def with_info(source: Path, target: Path, *, drop: tuple[str, ...] = (), **fields: object) -> Path:
    """A copy of a record whose identity (``feeddrive.record`` metadata) has ``fields`` changed."""
    table = pq.read_table(source)
    meta = dict(table.schema.metadata)
    info = json.loads(meta[b"feeddrive.record"])
    info.update(fields)
    for name in drop:
        del info[name]
    meta[b"feeddrive.record"] = json.dumps(info).encode()
    pq.write_table(table.replace_schema_metadata(meta), target)
    return target


def store_urls(tmp_path: Path) -> dict[str, str]:
    """A fresh SQLite store path, and the PostgreSQL URL (tables dropped) when one is given."""
    urls = {"sqlite": str(tmp_path / "store.sqlite")}
    url = os.environ.get(POSTGRES_ENV)
    if url:
        engine = sa.create_engine(url)
        with engine.begin() as conn:
            conn.execute(sa.text("DROP TABLE IF EXISTS identifications, schema_version"))
        engine.dispose()
        urls["postgresql"] = url
    return urls


def store_url(backend: str, tmp_path: Path) -> str:
    """The store URL of ``backend`` for one test; skips PostgreSQL when none is configured."""
    urls = store_urls(tmp_path)
    if backend not in urls:
        pytest.skip(
            f"no PostgreSQL server: set {POSTGRES_ENV} (e.g. postgresql+psycopg://user@host/db) "
            "to run the store tests against one (.ci/run starts one when it can)"
        )
    return urls[backend]
