"""Does the daily test see stiffness, friction and gain? The figures of docs/fleet.md.

Run: ``.venv/bin/python scripts/fleet_resonance_tracking.py [--phases 12]``.

For the paper's axis with its axial stiffness K scaled by 1.0 .. 0.5 (and, apart,
its Coulomb friction and its tachometer gain changed), the daily test is run at
``--phases`` line phases spread over half a line period (the supply repeats every
pi) with the generator's measurement noise, and analysed as the runner does. Printed
per case: the identified resonance (mean and standard deviation over the
phases), its ratio to the new axis's, sqrt(K/K0), the resonance of the
linearized closed velocity loop (python-control, :meth:`FeedDrive.linearize`) and
the exponent n of f ~ K^n fitted from the identified means; then the identified
friction and steady-state gain against their true values.
"""

from __future__ import annotations

import argparse
import math
import tempfile
from datetime import UTC, datetime
from pathlib import Path

import numpy as np

from feeddrive.fleet.daily import RecordInfo, analyse, run_daily, write_record
from feeddrive.plot import resonance
from feeddrive.sim import FeedDrive
from feeddrive.sim.params import DriveParams
from feeddrive.sim.presets import scr_axis_params

K_RATIOS = (1.0, 0.9, 0.81, 0.7, 0.6, 0.5)


def _tests(params: DriveParams, nameplate: DriveParams, phases: int, folder: Path) -> list[dict]:
    info = RecordInfo.nameplate(
        nameplate, axis="a", machine="m", timestamp=datetime(2024, 1, 1, tzinfo=UTC), day=0
    )
    rows = []
    for i, phase in enumerate(np.linspace(0.0, math.pi, phases, endpoint=False)):
        frame = run_daily(params, line_phase=float(phase), rng=np.random.default_rng(i))
        rows.append(analyse(write_record(frame, info, folder / f"{i}.parquet")))
    return rows


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--phases", type=int, default=12)
    args = parser.parse_args()
    p = scr_axis_params()
    with tempfile.TemporaryDirectory() as tmp:
        folder = Path(tmp)
        print("| K/K0 | identified [Hz] | std [Hz] | ratio | sqrt(K/K0) | linearized loop [Hz] |")
        print("|---|---|---|---|---|---|")
        means = []
        for k in K_RATIOS:
            axis = p.replace(K=k * p.K)
            f = np.array([r["resonance_hz"] for r in _tests(axis, p, args.phases, folder)])
            means.append(f.mean())
            lin = resonance(FeedDrive(axis).linearize().vp_vrv)
            lin_hz = f"{lin[0]:.2f}" if lin else "-"
            print(
                f"| {k:.2f} | {f.mean():.2f} | {f.std(ddof=1):.2f} | {f.mean() / means[0]:.3f} "
                f"| {math.sqrt(k):.3f} | {lin_hz} |"
            )
        n = np.polyfit(np.log(K_RATIOS), np.log(np.array(means) / means[0]), 1)[0]
        print(f"\nexponent n of f ~ K^n (identified means): {n:.3f}")
        print("\n| change | friction [N] (true) | steady-state gain [(m/min)/V] |")
        print("|---|---|---|")
        for name, axis in {
            "new": p,
            "Fc x 1.3": p.replace(Fc=1.3 * p.Fc, Fs=1.3 * p.Fs),
            "Fc x 2": p.replace(Fc=2 * p.Fc, Fs=2 * p.Fs),
            "Ktac x 0.95": p.replace(Ktac=0.95 * p.Ktac),
            "Ktac x 0.9": p.replace(Ktac=0.9 * p.Ktac),
        }.items():
            rows = _tests(axis, p, args.phases, folder)
            fric = np.array([r["friction_n"] for r in rows])
            gain = 60 * np.array([r["dc_gain"] for r in rows])
            true = axis.Fc + (axis.c1 + axis.c2) * np.mean([r["speed_mps"] for r in rows])
            print(
                f"| {name} | {fric.mean():.0f} +- {fric.std(ddof=1):.0f} ({true:.0f}) "
                f"| {gain.mean():.3f} +- {gain.std(ddof=1):.3f} |"
            )


if __name__ == "__main__":
    main()
