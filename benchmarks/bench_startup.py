"""Start-up time of ``import feeddrive`` and of the CLI, and what the import loads.

    python benchmarks/bench_startup.py [--repeat 7]

Each figure is the median wall time of fresh interpreter processes (the
start-up a user pays on every command), beside the baseline of the same
interpreter doing nothing (``python -c pass``), measured in the same run. The
heavy modules that ``import feeddrive`` loads (or, as it should, does not) are
listed from ``sys.modules`` of a child process.
"""

from __future__ import annotations

import argparse
import json
import statistics
import subprocess
import sys
import time

#: modules that must load only when used
HEAVY = (
    "matplotlib",
    "matplotlib.pyplot",
    "control",
    "numba",
    "scipy.stats",
    "scipy.signal",
    "pandas",
    "pyarrow",
    "dask",
    "distributed",
    "sqlalchemy",
)

CASES = {
    "python -c pass (baseline)": [sys.executable, "-c", "pass"],
    "import feeddrive": [sys.executable, "-c", "import feeddrive"],
    "feeddrive --help": [sys.executable, "-m", "feeddrive", "--help"],
    "feeddrive simulate --help": [sys.executable, "-m", "feeddrive", "simulate", "--help"],
}


def wall(cmd: list[str], repeat: int) -> float:
    """Median wall time of ``repeat`` runs of ``cmd`` [s]."""
    times = []
    for _ in range(repeat):
        t0 = time.perf_counter()
        subprocess.run(cmd, check=True, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
        times.append(time.perf_counter() - t0)
    return statistics.median(times)


def loaded_by_import() -> list[str]:
    """The :data:`HEAVY` modules in ``sys.modules`` after ``import feeddrive``."""
    code = (
        "import json, sys, feeddrive; "
        f"print(json.dumps([m for m in {list(HEAVY)!r} if m in sys.modules]))"
    )
    out = subprocess.run([sys.executable, "-c", code], check=True, capture_output=True, text=True)
    return json.loads(out.stdout)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("--repeat", type=int, default=7)
    args = ap.parse_args()
    base = None
    print(f"{'case':28s} {'median s':>9s} {'- baseline s':>12s}")
    for name, cmd in CASES.items():
        t = wall(cmd, args.repeat)
        base = t if base is None else base
        print(f"{name:28s} {t:9.3f} {t - base:12.3f}")
    print("heavy modules loaded by 'import feeddrive':", ", ".join(loaded_by_import()) or "none")


if __name__ == "__main__":
    main()
