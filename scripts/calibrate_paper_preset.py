"""Calibrate the paper preset: fit drive parameters so that the paper's two
experiments, identified by equation-error least squares exactly as in the
paper (100 samples at 4 ms, initial conditions zero), give the poles of
Tables 1 and 2.

This is the "quick least-squares check" of the simulator issue: its own small
LS fit (numpy.linalg.lstsq on the column-scaled regressor), independent of
feeddrive.ident. Run it to reproduce the numbers in docs/simulator.md:

    python scripts/calibrate_paper_preset.py            # evaluate the preset
    python scripts/calibrate_paper_preset.py --search   # search from the preset
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path

import numpy as np
from scipy import optimize

from feeddrive import signals
from feeddrive.sim import DriveParams, FeedDrive
from feeddrive.sim.presets import paper_params

TABLES = json.loads((Path(__file__).resolve().parents[2] / "shared/paper/tables.json").read_text())


def _poles(entry) -> np.ndarray:
    out = []
    for p in entry:
        if isinstance(p, list):
            out += [complex(p[0], p[1]), complex(p[0], -p[1])]
        else:
            out.append(complex(p))
    return np.array(out)


T1 = _poles(TABLES["table1"]["poles"]["3"])
T2 = _poles(TABLES["table2"]["poles"]["4"])


def ls_fit(u: np.ndarray, y: np.ndarray, m: int, d: int) -> tuple[np.ndarray, np.ndarray, float]:
    """Equation-error LS, zero initial conditions (rows k = 0..n-1). Returns a, b, mean sq error."""
    n = y.size
    cols = []
    for i in range(1, m + 1):
        cols.append(-np.concatenate([np.zeros(i), y[: n - i]]))
    for i in range(d, m + 1):
        cols.append(np.concatenate([np.zeros(i), u[: n - i]]))
    A = np.column_stack(cols)
    scale = np.linalg.norm(A, axis=0)
    theta = np.linalg.lstsq(A / scale, y, rcond=None)[0] / scale
    e = y - A @ theta
    return np.concatenate([[1.0], theta[:m]]), theta[m:], float(np.mean(e**2))


def match(found: np.ndarray, target: np.ndarray) -> np.ndarray:
    """Distance of each target pole to its assigned identified pole (optimal assignment)."""
    cost = np.abs(found[:, None] - target[None, :])
    r, c = optimize.linear_sum_assignment(cost)
    out = np.empty(target.size)
    out[c] = cost[r, c]
    return out


def experiments(params: DriveParams, line_phase: float = 0.0) -> dict[str, object]:
    drive = FeedDrive(params)
    r1 = drive.simulate(vrv=signals.step(1.0), dt=0.004, samples=100, line_phase=line_phase)
    a1, b1, e1 = ls_fit(r1["vrv"], r1["v_p"], 3, 2)
    r2 = drive.simulate(fl=signals.step(10230.0), dt=0.004, samples=100, line_phase=line_phase)
    a2, b2, e2 = ls_fit(r2["fl"], r2["x_p"], 4, 1)
    p1, p2 = np.roots(a1), np.roots(a2)
    return {
        "poles1": p1, "poles2": p2, "d1": match(p1, T1), "d2": match(p2, T2),
        "eq1_cm2": e1 * 1e4, "eq2_cm2": e2 * 1e4,
        "imax1": float(np.max(np.abs(r1["i_a"]))), "imax2": float(np.max(np.abs(r2["i_a"]))),
        "vmax1": float(np.max(np.abs(r1["v_a"]))),
        "ripple1": float(np.std(r1["i_a"][50:])),
    }


def report(params: DriveParams) -> None:
    r = experiments(params)
    np.set_printoptions(precision=4, suppress=True)
    print("Table 1 order 3 poles:", np.sort_complex(r["poles1"]), "dist", r["d1"])
    print("Table 2 order 4 poles:", np.sort_complex(r["poles2"]), "dist", r["d2"])
    print(f"eq err T1 {r['eq1_cm2']:.4g} cm2/s2 (paper 3.449e-3); T2 {r['eq2_cm2']:.4g} cm2")
    print(f"peak current T1 {r['imax1']:.1f} A, T2 {r['imax2']:.1f} A; peak v_a {r['vmax1']:.0f} V; "
          f"current ripple (std, 0.2-0.4 s) {r['ripple1']:.1f} A")
    rec = FeedDrive(params).simulate(vrv=signals.step(1.0), dt=0.004, duration=4.0)
    v = np.mean(rec["v_p"][-250:]) * 60
    print(f"steady velocity at 1 V: {v:.4f} m/min (paper 2.65)")


FREE = ("K", "M2", "La", "R", "Kv", "tau1", "tau3", "tau4", "c2", "Kt")


def search(params: DriveParams, iters: int) -> DriveParams:
    x0 = np.log([getattr(params, k) if getattr(params, k) > 0 else 1.0 for k in FREE])

    def build(z):
        ch = dict(zip(FREE, np.exp(z), strict=True))
        ch["Kb"] = ch["Kt"]
        return params.replace(**ch)

    def cost(z):
        try:
            r = experiments(build(z))
        except Exception:
            return 1e3
        c = float(np.sum(r["d1"] ** 2) + 4 * np.sum(r["d2"] ** 2))
        c += 0.02 * max(0.0, r["imax1"] / 250.0 - 1.0) ** 2
        return c

    res = optimize.minimize(cost, x0, method="Nelder-Mead",
                            options={"maxiter": iters, "xatol": 1e-4, "fatol": 1e-9})
    best = build(res.x)
    print("cost", res.fun, {k: float(getattr(best, k)) for k in FREE})
    return best


if __name__ == "__main__":
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--search", action="store_true")
    ap.add_argument("--iters", type=int, default=400)
    args = ap.parse_args()
    p = paper_params()
    if args.search:
        p = search(p, args.iters)
    report(p)
