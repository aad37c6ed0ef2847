"""Peak memory and time to load a 1e7-row Parquet trace and identify it.

Run: ``python benchmarks/large_parquet.py [--rows 10000000]``. The file is
written in row groups (the writer never holds it whole) into a temporary
folder; a child process then reads two of its four columns with
:func:`feeddrive.io.read` and runs :func:`feeddrive.order_scan` (orders 1-4),
and reports its peak resident memory (``resource.getrusage``, Linux: KiB) and
the wall time of each step. The claim checked: below 2 GiB.
"""

from __future__ import annotations

import argparse
import json
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np
import pyarrow as pa
import pyarrow.parquet as pq
from scipy.signal import lfilter, lfilter_zi

A = [1.0, -1.5, 0.7]
B = [0.0, 0.5, 0.3]
DT = 1e-4
CHUNK = 1_000_000
LIMIT_BYTES = 2 * 1024**3


def write(path: Path, rows: int) -> None:
    """A 4-column trace (t [s], an unused column, u [V], x [mm]) in row groups of CHUNK rows."""
    rng = np.random.default_rng(0)
    schema = pa.schema(
        [
            ("t", pa.float64()),
            ("spare", pa.float64()),
            ("u [V]", pa.float64()),
            ("x [mm]", pa.float64()),
        ]
    )
    zi = lfilter_zi(B, A) * 0.0
    with pq.ParquetWriter(path, schema) as writer:
        for start in range(0, rows, CHUNK):
            n = min(CHUNK, rows - start)
            u = rng.standard_normal(n)
            y, zi = lfilter(B, A, u, zi=zi)
            t = DT * np.arange(start, start + n)
            cols = [t, rng.standard_normal(n), u, 1e3 * (y + 1e-3 * rng.standard_normal(n))]
            writer.write_table(pa.table(dict(zip(schema.names, cols, strict=True)), schema=schema))


def measure(path: str) -> None:
    """In the child: read, identify, print JSON with the peak RSS and times."""
    import resource

    from feeddrive import order_scan
    from feeddrive.io import read

    t0 = time.perf_counter()
    data = read(path, input="u", output="x")
    t1 = time.perf_counter()
    scan = order_scan(data, orders=range(1, 5), delay=1)
    t2 = time.perf_counter()
    peak = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss * 1024
    print(
        json.dumps(
            {
                "rows": len(data),
                "read_s": t1 - t0,
                "identify_s": t2 - t1,
                "peak_bytes": peak,
                "recommended_order": scan.recommended_order,
                "a": scan.models[2].a.tolist(),
            }
        )
    )


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--rows", type=int, default=10_000_000)
    parser.add_argument("--child", help=argparse.SUPPRESS)
    args = parser.parse_args()
    if args.child:
        measure(args.child)
        return
    with tempfile.TemporaryDirectory() as tmp:
        path = Path(tmp) / "trace.parquet"
        t0 = time.perf_counter()
        write(path, args.rows)
        print(
            f"wrote {args.rows} rows, {path.stat().st_size / 1e6:.0f} MB, "
            f"in {time.perf_counter() - t0:.1f} s",
            file=sys.stderr,
        )
        out = subprocess.run(
            [sys.executable, __file__, "--child", str(path)],
            check=True,
            capture_output=True,
            text=True,
        )
    result = json.loads(out.stdout)
    peak_mib = result["peak_bytes"] / 1024**2
    print(
        f"rows {result['rows']}: read {result['read_s']:.1f} s, order scan 1-4 "
        f"{result['identify_s']:.1f} s, peak RSS {peak_mib:.0f} MiB "
        f"({'within' if result['peak_bytes'] < LIMIT_BYTES else 'OVER'} 2 GiB); "
        f"order-2 A = {np.round(result['a'], 4).tolist()} (true {A})"
    )


if __name__ == "__main__":
    main()
