"""The results store: one row per identified record, in any SQL database SQLAlchemy reaches.

Two tables (SQLAlchemy Core):

``identifications``
    one row per record, unique on ``data_hash`` (SHA-256 of the file's
    bytes): where it came from (``path``, ``axis``, ``machine``, ``time`` UTC,
    ``day``), how it was identified (``package_version``, ``method``,
    ``order``, ``delay``, ``dt``), the model (``a``, ``b``, ``poles`` as JSON),
    what it says (``resonance_hz``, ``damping``, ``dc_gain``, ``friction_n``,
    ``speed_mps``), how well (``equation_error``, ``fit_percent``,
    ``n_samples``), and ``status`` (``"ok"`` or ``"failed"``, then ``reason``
    says why), ``identified_at``.
``schema_version``
    one row: the layout of the tables (:data:`SCHEMA_VERSION`). A store of
    another version is refused with the two versions named.

A URL with ``://`` is any SQLAlchemy URL (``postgresql+psycopg://user@host/db``);
anything else is the path of a SQLite file, opened in WAL mode with a busy
timeout, so that several runs read and write it at once. Inserting is
idempotent: a row whose hash is stored already is skipped (``ON CONFLICT DO
NOTHING`` on SQLite and PostgreSQL, a per-row fallback elsewhere), so a run
killed at any point and started again neither loses nor duplicates a row.
"""

from __future__ import annotations

import hashlib
from collections.abc import Iterable, Mapping, Sequence
from datetime import UTC, datetime
from pathlib import Path
from typing import Any

import pandas as pd
import sqlalchemy as sa
from sqlalchemy.dialects import postgresql, sqlite
from sqlalchemy.engine import Engine
from sqlalchemy.exc import IntegrityError, OperationalError, ProgrammingError, SQLAlchemyError

from feeddrive.exceptions import DataError

__all__ = ["SCHEMA_VERSION", "Store", "file_hash", "store_url"]

#: layout of the tables; raised whenever a column is added, renamed or changes meaning
SCHEMA_VERSION = 1
#: how long a SQLite writer waits for another one's lock [ms]
SQLITE_BUSY_TIMEOUT_MS = 60_000
#: hashes per ``IN (...)`` query
_CHUNK = 500

_metadata = sa.MetaData()

identifications = sa.Table(
    "identifications",
    _metadata,
    sa.Column("id", sa.Integer, primary_key=True, autoincrement=True),
    sa.Column("data_hash", sa.String(64), nullable=False, unique=True),
    sa.Column("path", sa.Text, nullable=False),
    sa.Column("axis", sa.String(64), index=True),
    sa.Column("machine", sa.String(64)),
    sa.Column("time", sa.DateTime(timezone=True)),
    sa.Column("day", sa.Integer),
    sa.Column("package_version", sa.String(32), nullable=False),
    sa.Column("method", sa.String(16)),
    sa.Column("order", sa.Integer),
    sa.Column("delay", sa.Integer),
    sa.Column("dt", sa.Float),
    sa.Column("a", sa.JSON),
    sa.Column("b", sa.JSON),
    sa.Column("poles", sa.JSON),
    sa.Column("resonance_hz", sa.Float),
    sa.Column("damping", sa.Float),
    sa.Column("dc_gain", sa.Float),
    sa.Column("friction_n", sa.Float),
    sa.Column("speed_mps", sa.Float),
    sa.Column("equation_error", sa.Float),
    sa.Column("fit_percent", sa.Float),
    sa.Column("n_samples", sa.Integer),
    sa.Column("status", sa.String(8), nullable=False),
    sa.Column("reason", sa.Text),
    sa.Column("identified_at", sa.DateTime(timezone=True), nullable=False),
)

schema_version = sa.Table(
    "schema_version",
    _metadata,
    sa.Column("id", sa.Integer, primary_key=True, autoincrement=False),
    sa.Column("version", sa.Integer, nullable=False),
)

#: the columns a row may give (all but the surrogate key)
COLUMNS: tuple[str, ...] = tuple(c.name for c in identifications.columns if c.name != "id")
_REQUIRED = ("data_hash", "path", "package_version", "status")


def file_hash(path: str | Path) -> str:
    """SHA-256 of a file's bytes, as 64 hex digits (the record's key in the store)."""
    digest = hashlib.sha256()
    with open(path, "rb") as f:
        for block in iter(lambda: f.read(1 << 20), b""):
            digest.update(block)
    return digest.hexdigest()


def store_url(store: str | Path) -> str:
    """The SQLAlchemy URL of ``store``: itself if it has ``://``, else a SQLite file path."""
    text = str(store)
    if "://" in text:
        return text
    return f"sqlite:///{Path(text).expanduser().resolve()}"


def _sqlite_pragmas(dbapi_connection: Any, _record: Any) -> None:
    cursor = dbapi_connection.cursor()
    cursor.execute(f"PRAGMA busy_timeout = {SQLITE_BUSY_TIMEOUT_MS}")
    cursor.execute("PRAGMA journal_mode = WAL")
    cursor.execute("PRAGMA synchronous = NORMAL")
    cursor.close()


class Store:
    """A results store at a SQLAlchemy URL or a SQLite file path.

    Parameters
    ----------
    store : str or path
        ``dialect+driver://...`` or the path of a SQLite file (created with
        its folder if missing).

    Raises
    ------
    DataError
        If the database cannot be reached or holds tables of another schema version.
    """

    def __init__(self, store: str | Path) -> None:
        self.url = store_url(store)
        try:
            url = sa.make_url(self.url)
        except sa.exc.ArgumentError as exc:
            raise DataError(f"--store {store}: not a database URL or file path: {exc}") from None
        if url.get_backend_name() == "sqlite" and url.database not in (None, "", ":memory:"):
            Path(url.database).parent.mkdir(parents=True, exist_ok=True)
        try:
            self.engine: Engine = sa.create_engine(url)
        except (SQLAlchemyError, ImportError) as exc:
            raise DataError(f"--store {store}: {exc}") from None
        if self.engine.dialect.name == "sqlite":
            sa.event.listen(self.engine, "connect", _sqlite_pragmas)
        try:
            self._create()
        except DataError:
            self.engine.dispose()
            raise

    def __repr__(self) -> str:
        return f"Store({self.engine.url.render_as_string(hide_password=True)!r})"

    def _create(self) -> None:
        """Create the tables and the version row if missing; check the version."""
        try:
            try:
                _metadata.create_all(self.engine)
            except (OperationalError, ProgrammingError, IntegrityError):
                # another process created them between the check and the CREATE
                _metadata.create_all(self.engine)
            with self.engine.begin() as conn:
                self._insert_ignore(conn, schema_version, [{"id": 1, "version": SCHEMA_VERSION}])
                found = conn.execute(sa.select(schema_version.c.version)).scalar_one()
        except SQLAlchemyError as exc:
            raise DataError(f"store {self!r}: {exc.__class__.__name__}: {exc}") from None
        if found != SCHEMA_VERSION:
            raise DataError(
                f"store {self!r} has schema version {found}; this feeddrive writes version "
                f"{SCHEMA_VERSION}: use a new store"
            )

    @property
    def schema_version(self) -> int:
        """The schema version the store holds."""
        with self.engine.connect() as conn:
            return int(conn.execute(sa.select(schema_version.c.version)).scalar_one())

    def _insert_ignore(
        self, conn: sa.Connection, table: sa.Table, rows: Sequence[Mapping[str, Any]]
    ) -> int:
        """Insert ``rows``, skipping those whose unique key is stored; return how many went in."""
        if not rows:
            return 0
        key = "data_hash" if table is identifications else "id"
        name = conn.dialect.name
        if name in ("sqlite", "postgresql"):
            insert = (sqlite.insert if name == "sqlite" else postgresql.insert)(table)
            insert = insert.on_conflict_do_nothing(index_elements=[key]).returning(table.c[key])
            return len(conn.execute(insert, list(rows)).all())
        added = 0
        for row in rows:  # any other database: one savepoint per row
            try:
                with conn.begin_nested():
                    conn.execute(table.insert(), dict(row))
                added += 1
            except IntegrityError:
                pass
        return added

    def add(self, rows: Iterable[Mapping[str, Any]]) -> int:
        """Store identification rows (one transaction); return how many were new.

        Each row gives ``data_hash``, ``path``, ``package_version``, ``status``
        and any of the other columns (:data:`COLUMNS`); ``identified_at``
        defaults to now. A row whose ``data_hash`` is stored already is skipped.

        Raises
        ------
        DataError
            If a row lacks a required column or names an unknown one.
        """
        now = datetime.now(UTC)
        clean = []
        for row in rows:
            unknown = set(row) - set(COLUMNS)
            missing = [c for c in _REQUIRED if row.get(c) is None]
            if unknown or missing:
                raise DataError(
                    f"identification row: unknown column(s) {sorted(unknown)}, "
                    f"missing {missing}; columns are {list(COLUMNS)}"
                )
            full = dict.fromkeys(COLUMNS)
            full.update(row)
            full["identified_at"] = full["identified_at"] or now
            clean.append(full)
        with self.engine.begin() as conn:
            return self._insert_ignore(conn, identifications, clean)

    def stored(self, hashes: Iterable[str]) -> set[str]:
        """The subset of ``hashes`` that the store holds."""
        wanted = list(dict.fromkeys(hashes))
        found: set[str] = set()
        col = identifications.c.data_hash
        with self.engine.connect() as conn:
            for i in range(0, len(wanted), _CHUNK):
                chunk = wanted[i : i + _CHUNK]
                found.update(conn.execute(sa.select(col).where(col.in_(chunk))).scalars())
        return found

    def count(self, status: str | None = None) -> int:
        """Rows in ``identifications`` (of one ``status`` if given)."""
        query = sa.select(sa.func.count()).select_from(identifications)
        if status is not None:
            query = query.where(identifications.c.status == status)
        with self.engine.connect() as conn:
            return int(conn.execute(query).scalar_one())

    def frame(self, *, axis: str | None = None, status: str | None = "ok") -> pd.DataFrame:
        """The stored rows as a DataFrame, by axis and time (``status=None``: every row)."""
        query = sa.select(identifications).order_by(
            identifications.c.axis, identifications.c.time, identifications.c.id
        )
        if axis is not None:
            query = query.where(identifications.c.axis == axis)
        if status is not None:
            query = query.where(identifications.c.status == status)
        with self.engine.connect() as conn:
            rows = conn.execute(query).mappings().all()
        frame = pd.DataFrame([dict(r) for r in rows], columns=["id", *COLUMNS])
        frame["time"] = pd.to_datetime(frame["time"], utc=True)
        return frame

    def close(self) -> None:
        """Release the connection pool."""
        self.engine.dispose()
