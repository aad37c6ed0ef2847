"""Identify many records in parallel on dask.distributed and write each result to the store.

The client process (the one that runs :func:`identify_records`) hashes every
file, skips the hashes the store holds already, and submits the rest as
tasks (:func:`identify_chunk`, up to :data:`CHUNK_RECORDS` records each, so
that the scheduler's cost per task is shared) to a
LocalCluster it starts (``workers`` processes, one thread each) or to the
scheduler of an existing cluster (``scheduler``; the workers must see the
files under the same paths). It keeps at most :data:`IN_FLIGHT_PER_WORKER`
tasks per worker in flight, so its memory does not grow with the number of
records, and writes the results as they complete, in small batches (every
:data:`BATCH_ROWS` rows or :data:`BATCH_SECONDS` seconds), each batch one
transaction. A record the analysis refuses (a damaged file, no resonance, no
traverse) is stored with ``status = "failed"`` and the reason, and the run goes
on. A worker that dies takes its tasks with it; the scheduler runs them again
elsewhere (up to its ``allowed-failures``), and a task that still cannot be
run is *not* stored, so the next run tries it again.

Killed at any point, a run loses at most the batch it had not written, and a
second run finds every stored hash and submits only the rest.
"""

from __future__ import annotations

import glob
import logging
import math
import os
import time
from collections import deque
from collections.abc import Callable, Iterator, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from feeddrive import __version__
from feeddrive.exceptions import DataError, FeedDriveError, ParameterError
from feeddrive.fleet.daily import METHOD, ORDER, analyse
from feeddrive.fleet.store import Store, file_hash

__all__ = [
    "BATCH_ROWS",
    "BATCH_SECONDS",
    "CHUNK_RECORDS",
    "IN_FLIGHT_PER_WORKER",
    "RunSummary",
    "find_records",
    "identify_chunk",
    "identify_record",
    "identify_records",
]

#: rows per store transaction
BATCH_ROWS = 64
#: longest time a finished result waits before it is written [s]
BATCH_SECONDS = 1.0
#: largest number of records per task (fewer when a run has few records per worker)
CHUNK_RECORDS = 16
#: tasks submitted per worker ahead of the results
IN_FLIGHT_PER_WORKER = 4


@dataclass
class RunSummary:
    """What a run did.

    Attributes
    ----------
    files : int
        Files matched.
    duplicates : int
        Files whose content another matched file has too (identified once).
    already_stored : int
        Records skipped because the store had their hash.
    submitted : int
        Records sent to be identified.
    stored : int
        Rows written by this run (``ok`` and ``failed``).
    failed : int
        Of those, records stored as failed.
    lost : list of str
        Records whose tasks could not be run (their workers died); not stored.
    seconds : float
        Wall time of the run [s].
    """

    files: int = 0
    duplicates: int = 0
    already_stored: int = 0
    submitted: int = 0
    stored: int = 0
    failed: int = 0
    lost: list[str] = field(default_factory=list)
    seconds: float = 0.0


def find_records(pattern: str) -> list[Path]:
    """The files matching a glob pattern (``**`` spans folders), sorted.

    Raises
    ------
    DataError
        If nothing matches.
    """
    paths = sorted(Path(p) for p in glob.glob(os.path.expanduser(pattern), recursive=True))
    paths = [p for p in paths if p.is_file()]
    if not paths:
        raise DataError(f"{pattern!r} matches no file")
    return paths


def _failed_row(path: str, data_hash: str, reason: str) -> dict[str, Any]:
    return {
        "data_hash": data_hash,
        "path": path,
        "package_version": __version__,
        "method": METHOD,
        "status": "failed",
        "reason": reason,
    }


def identify_record(path: str, data_hash: str, order: int = ORDER) -> dict[str, Any]:
    """The store row of one record: its identification, or why it failed (the task).

    Parameters
    ----------
    path : str
        The record (:func:`feeddrive.fleet.daily.write_record` layout).
    data_hash : str
        Its SHA-256 as the client computed it.
    order : int
        Model order of the step's pulse transfer function.

    Returns
    -------
    dict
        A row for :meth:`Store.add`: ``status`` ``"ok"``, or ``"failed"`` with
        ``reason`` when the record is unusable (:class:`feeddrive.FeedDriveError`)
        or unreadable (``OSError``).
    """
    try:
        result = analyse(path, order=order)
    except (FeedDriveError, OSError) as exc:
        return _failed_row(path, data_hash, f"{exc.__class__.__name__}: {exc}")
    return {**result, "data_hash": data_hash, "path": path, "status": "ok"}


def identify_chunk(items: Sequence[tuple[str, str]], order: int = ORDER) -> list[dict[str, Any]]:
    """The rows of several records, ``items`` as (path, hash) pairs (one task)."""
    return [identify_record(path, digest, order) for path, digest in items]


Chunk = list[tuple[str, str]]
Outcome = tuple[Chunk, list[dict[str, Any]] | BaseException]


def _run_here(tasks: Sequence[tuple[str, str]], order: int) -> Iterator[Outcome]:
    """Every record in this process, one after another."""
    for item in tasks:
        yield [item], identify_chunk([item], order)


def _run_on(client: Any, tasks: Sequence[tuple[str, str]], order: int) -> Iterator[Outcome]:
    """The records on a dask.distributed client in chunks, a bounded number in flight."""
    from distributed import as_completed

    workers = max(1, len(client.scheduler_info(n_workers=-1)["workers"]))
    size = max(1, min(CHUNK_RECORDS, math.ceil(len(tasks) / (4 * workers))))
    queue = deque(list(tasks[i : i + size]) for i in range(0, len(tasks), size))
    chunks: dict[str, Chunk] = {}

    def submit() -> Any:
        chunk = queue.popleft()
        key = f"feeddrive-identify-{chunk[0][1]}-{len(chunk)}"
        future = client.submit(identify_chunk, chunk, order, key=key, retries=0)
        chunks[future.key] = chunk
        return future

    running = as_completed(
        [submit() for _ in range(min(len(queue), IN_FLIGHT_PER_WORKER * workers))]
    )
    for future in running:
        chunk = chunks.pop(future.key)
        if queue:
            running.add(submit())
        try:
            outcome: list[dict[str, Any]] | BaseException = future.result()
        except Exception as exc:  # the task's own error or its workers' deaths: judged below
            outcome = exc
        future.release()
        yield chunk, outcome


def _start_client(scheduler: str | None, workers: int) -> tuple[Any, Any]:
    """(client, cluster) for a scheduler address, or a new LocalCluster (cluster None otherwise)."""
    from distributed import Client, LocalCluster

    if scheduler is not None:
        try:
            return Client(scheduler, timeout="20s"), None
        except (OSError, TimeoutError) as exc:
            raise DataError(f"--scheduler {scheduler}: cannot connect: {exc}") from None
    cluster = LocalCluster(
        n_workers=workers,
        threads_per_worker=1,
        processes=True,
        dashboard_address=None,
        silence_logs=logging.ERROR,
    )
    return Client(cluster), cluster


def identify_records(
    paths: Sequence[str | Path],
    store: Store,
    *,
    client: Any = None,
    scheduler: str | None = None,
    workers: int | None = None,
    order: int = ORDER,
    progress: Callable[[int, int], None] | None = None,
) -> RunSummary:
    """Identify every record not yet in ``store`` and store one row per record.

    Parameters
    ----------
    paths : sequence of path
        The records.
    store : Store
        Where the rows go (and which hashes to skip).
    client : distributed.Client, optional
        Run on this client (its cluster is left running).
    scheduler : str, optional
        Address of a dask scheduler to connect to (``tcp://host:8786``).
    workers : int, optional
        Worker processes of the LocalCluster started otherwise (default: the
        CPU count); 0 runs every record in this process, without Dask.
    order : int
        Model order of the step's pulse transfer function.
    progress : callable, optional
        ``progress(done, total)`` after each result, ``total`` the records submitted.

    Returns
    -------
    RunSummary
    """
    if sum(x is not None for x in (client, scheduler, workers)) > 1:
        raise ParameterError("give at most one of client, scheduler and workers")
    if workers is not None and (isinstance(workers, bool) or workers < 0):
        raise ParameterError(f"workers == {workers!r}, must be >= 0")
    start = time.perf_counter()
    summary = RunSummary(files=len(paths))
    hashes: dict[str, str] = {}
    for p in paths:
        hashes.setdefault(file_hash(p), str(Path(p).resolve()))
    summary.duplicates = len(paths) - len(hashes)
    stored = store.stored(hashes)
    summary.already_stored = len(stored)
    tasks = [(path, digest) for digest, path in hashes.items() if digest not in stored]
    summary.submitted = len(tasks)
    if not tasks:
        summary.seconds = time.perf_counter() - start
        return summary
    cluster = None
    if workers == 0:
        outcomes = _run_here(tasks, order)
    else:
        if client is None:
            client, cluster = _start_client(scheduler, workers or os.cpu_count() or 1)
        outcomes = _run_on(client, tasks, order)
    try:
        _consume(outcomes, store, summary, progress)
    finally:
        if cluster is not None:
            client.close()
            cluster.close()
        summary.seconds = time.perf_counter() - start
    return summary


def _consume(
    outcomes: Iterator[Outcome],
    store: Store,
    summary: RunSummary,
    progress: Callable[[int, int], None] | None,
) -> None:
    """Write the outcomes to the store in batches as they arrive."""
    from distributed import KilledWorker

    batch: list[dict[str, Any]] = []
    last = time.monotonic()

    def flush() -> None:
        nonlocal last
        summary.stored += store.add(batch)
        summary.failed += sum(row["status"] == "failed" for row in batch)
        batch.clear()
        last = time.monotonic()

    done = 0
    try:
        for chunk, outcome in outcomes:
            if isinstance(outcome, KilledWorker):
                summary.lost.extend(path for path, _ in chunk)
            elif isinstance(outcome, BaseException):
                reason = f"{outcome.__class__.__name__}: {outcome}"
                batch.extend(_failed_row(path, digest, reason) for path, digest in chunk)
            else:
                batch.extend(outcome)
            done += len(chunk)
            if progress is not None:
                progress(done, summary.submitted)
            if len(batch) >= BATCH_ROWS or time.monotonic() - last >= BATCH_SECONDS:
                flush()
    finally:
        flush()
