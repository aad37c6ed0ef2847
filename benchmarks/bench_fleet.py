"""Fleet re-identification at scale: 10,000 records identified and stored, with and without Dask.

Run: ``.venv/bin/python benchmarks/bench_fleet.py [--fleet DIR] [--machines 28 --days 120]``.
Without ``--fleet`` (or when DIR holds no records) a fleet of ``--machines`` x 3
axes x ``--days`` days is generated first (28 x 3 x 120 = 10,080 records, about
3-4 minutes on one core; not timed).

Measured, each on a fresh SQLite store (hashing, skipping, identifying, storing):

* the plain loop: ``identify_records(..., workers=0)`` in this process;
* a LocalCluster of 1 and of 2 single-threaded worker processes (started before
  the clock; BLAS pinned to one thread in every worker with threadpoolctl):
  records per second, the scaling efficiency (rate with 2 / (2 x rate with 1)),
  and the per-record overhead of Dask, (time with 1 worker - plain loop) / records;
* peak memory (maximum resident set) of this client process and of each worker.

The machine's load average is printed before and after: other processes sharing
the cores lower every figure.
"""

from __future__ import annotations

import argparse
import os
import resource
import tempfile
import time
from pathlib import Path

from distributed import Client
from threadpoolctl import threadpool_info, threadpool_limits

from feeddrive.fleet.generate import generate
from feeddrive.fleet.runner import find_records, identify_records, local_cluster
from feeddrive.fleet.store import Store


def _peak_mb() -> float:
    """Peak resident set of the calling process [MB] (Linux: ru_maxrss in kB)."""
    return resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024.0


def _pin_blas() -> int:
    """Limit BLAS/OpenMP to one thread in this process; return the largest thread count left."""
    threadpool_limits(limits=1)
    return max((pool["num_threads"] for pool in threadpool_info()), default=1)


def _timed_run(paths: list[Path], folder: Path, name: str, **how: object) -> float:
    """Wall time of one full run into a fresh store [s]."""
    store = Store(folder / f"{name}.sqlite")
    start = time.perf_counter()
    summary = identify_records(paths, store, **how)
    seconds = time.perf_counter() - start
    assert summary.stored == len(paths) and not summary.lost, summary
    store.close()
    return seconds


def _on_cluster(paths: list[Path], folder: Path, workers: int) -> tuple[float, list[float]]:
    """(seconds, peak MB of each worker) of a run on a LocalCluster of ``workers``."""
    with local_cluster(workers) as cluster, Client(cluster) as client:
        threads = client.run(_pin_blas)
        assert set(threads.values()) == {1}, threads
        seconds = _timed_run(paths, folder, f"dask{workers}", client=client)
        peaks = sorted(client.run(_peak_mb).values())
    return seconds, peaks


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--fleet", type=Path, help="folder of a generated fleet")
    parser.add_argument("--machines", type=int, default=28)
    parser.add_argument("--days", type=int, default=120)
    args = parser.parse_args()
    _pin_blas()
    with tempfile.TemporaryDirectory(prefix="bench-fleet-") as tmp:
        folder = Path(tmp)
        fleet = args.fleet or folder / "fleet"
        if not list(fleet.glob("*/*.parquet")):
            print(f"generating {args.machines} x 3 axes x {args.days} days into {fleet} ...")
            generate(args.machines, args.days, fleet, seed=3)
        paths = find_records(f"{fleet}/*/*.parquet")
        n = len(paths)
        size_mb = sum(p.stat().st_size for p in paths) / 1e6
        print(f"{n} records, {size_mb:.0f} MB; {os.cpu_count()} CPUs")
        print(f"load average before: {' '.join(f'{x:.2f}' for x in os.getloadavg())}")
        loop = _timed_run(paths, folder, "loop", workers=0)
        one, peaks_1 = _on_cluster(paths, folder, 1)
        two, peaks_2 = _on_cluster(paths, folder, 2)
        print(f"load average after:  {' '.join(f'{x:.2f}' for x in os.getloadavg())}")
        print(f"plain loop            {loop:7.1f} s  {n / loop:7.0f} records/s")
        print(f"Dask, 1 worker        {one:7.1f} s  {n / one:7.0f} records/s")
        print(f"Dask, 2 workers       {two:7.1f} s  {n / two:7.0f} records/s")
        print(
            f"scaling efficiency    {one / (2 * two):7.0%}  (rate with 2 / twice the rate with 1)"
        )
        print(
            f"Dask overhead         {1e3 * (one - loop) / n:7.2f} ms per record (1 worker - loop)"
        )
        print(f"plain loop per record {1e3 * loop / n:7.2f} ms")
        print(
            f"peak memory: client {_peak_mb():.0f} MB; worker(s) "
            f"{', '.join(f'{p:.0f}' for p in peaks_1)} MB (1), "
            f"{', '.join(f'{p:.0f}' for p in peaks_2)} MB (2)"
        )


if __name__ == "__main__":
    main()
