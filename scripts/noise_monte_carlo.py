"""Monte Carlo of the estimators under measurement noise; writes the table of docs/noise.md.

Each run simulates the paper's drive without slide friction and with the
ideal amplifier (so that the record is that of the linearized drive and the
errors are those of the noise) under its own PRBS on V_rv,
adds measurement noise to the slide velocity v_p (white and coloured, at
each SNR) and fits every method. The reference of a run is the output-error
model of its clean record: the best model of the chosen order for the
noise-free response (the drive itself is of higher order, so no model of
that order is exact; on the clean record LS, IV and OE agree to within
0.001 Hz). The bias of a method is the mean over the runs of its noisy
estimate minus the reference (so the table shows what the noise does, not
the approximation of a high-order drive by a low-order model); the spread is
the standard deviation of the same differences (the scatter the noise
causes). The quantities are the frequency [Hz] and damping of the
least-damped complex pole pair (the resonance) and the steady-state gain
B(1)/A(1) [m/s per V]. The resonance of a noisy model is its complex pair
nearest in frequency to the clean model's resonance (a noisy fit may place a
spurious lightly damped pair elsewhere).

    python scripts/noise_monte_carlo.py [--runs 100] [--out docs/noise.md]

The table is written between the markers of ``--out`` (the rest of the file
is kept). tests/test_monte_carlo.py runs the same code with fewer runs.
"""

from __future__ import annotations

import argparse
import dataclasses
import os
import time
import warnings
from pathlib import Path

# One BLAS thread: the fits are small, and threads fighting over shared cores slow them 50-fold.
for _var in ("OPENBLAS_NUM_THREADS", "OMP_NUM_THREADS", "MKL_NUM_THREADS"):
    os.environ.setdefault(_var, "1")

import numpy as np  # noqa: E402
import pandas as pd  # noqa: E402

from feeddrive import (  # noqa: E402
    ARMAX,
    ARX,
    IV,
    IOData,
    OutputError,
    PulseTransferFunction,
    signals,
)
from feeddrive.exceptions import ConvergenceWarning  # noqa: E402
from feeddrive.noise import add_noise  # noqa: E402
from feeddrive.sim import FeedDrive  # noqa: E402

#: The experiment: sampling interval [s], samples, PRBS amplitude [V] and bit time [s].
DT, SAMPLES, AMPLITUDE, BIT_TIME = 0.004, 1000, 1.0, 0.004
#: The model fitted by every method: order and input delay [samples].
ORDER, DELAY = 5, 1
SNRS_DB = (40.0, 30.0, 20.0)
COLORS = ("white", "colored")
METHODS = {"LS": ARX, "IV": IV, "ARMAX": ARMAX, "OE": OutputError}
QUANTITIES = ("freq_hz", "damping", "gain")
BEGIN, END = "<!-- monte-carlo table: begin -->", "<!-- monte-carlo table: end -->"


def drive(nonlinear: bool = False) -> FeedDrive:
    """The paper's drive, ideal amplifier, no slide friction: the linearized drive's record.

    ``nonlinear=True``: the paper's drive as it is (converter firing, stick-slip friction), where
    the errors mix the noise's with those of fitting a linear model to a nonlinear drive.
    """
    paper = FeedDrive.paper()
    if nonlinear:
        return paper
    return FeedDrive(dataclasses.replace(paper.params, Fc=0.0, Fs=0.0), amplifier="ideal")


def features(model: PulseTransferFunction, near_hz: float | None = None) -> dict[str, float]:
    """Resonance frequency [Hz], its damping and the steady-state gain of ``model``.

    The resonance is the complex pair nearest ``near_hz`` [Hz], or the least damped one.
    """
    table = model.pole_table()
    pairs = table[table["pole"].to_numpy().imag > 0]
    freq, damping = np.nan, np.nan
    if not pairs.empty:
        f = pairs["freq_hz"].to_numpy(dtype=float)
        z = pairs["damping"].to_numpy(dtype=float)
        i = int(np.argmin(z) if near_hz is None else np.argmin(np.abs(f - near_hz)))
        freq, damping = float(f[i]), float(z[i])
    return {"freq_hz": freq, "damping": damping, "gain": model.dcgain}


def fit(method: str, data: IOData) -> PulseTransferFunction:
    """The model of ``method`` (non-convergence is left to the spread, not raised)."""
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", ConvergenceWarning)
        warnings.simplefilter("ignore", RuntimeWarning)
        return METHODS[method](order=ORDER, delay=DELAY).fit(data).model_


def run(
    runs: int,
    snrs: tuple[float, ...] = SNRS_DB,
    colors: tuple[str, ...] = COLORS,
    plant: FeedDrive | None = None,
) -> pd.DataFrame:
    """One row per (run, color, snr, method): the noisy features and the reference ones.

    Run r uses PRBS seed r; the noise of (r, color, snr) has its own seed.
    """
    plant = drive() if plant is None else plant
    rows = []
    for r in range(runs):
        prbs = signals.prbs(AMPLITUDE, BIT_TIME, DT * SAMPLES, seed=r)
        record = plant.simulate(vrv=prbs, dt=DT, samples=SAMPLES)
        clean = IOData.from_record(record)
        reference = features(fit("OE", clean))
        for ci, color in enumerate(colors):
            for snr in snrs:
                seed = int(np.random.SeedSequence([r, ci, int(snr * 10)]).generate_state(1)[0])
                noisy = IOData(clean.u, add_noise(clean.y, snr, color, seed=seed), dt=DT)
                for method in METHODS:
                    feats = features(fit(method, noisy), reference["freq_hz"])
                    row = {"run": r, "color": color, "snr_db": snr, "method": method}
                    for q in QUANTITIES:
                        row[q] = feats[q]
                        row[f"{q}_clean"] = reference[q]
                    rows.append(row)
    return pd.DataFrame(rows)


def summarize(results: pd.DataFrame) -> pd.DataFrame:
    """Bias (mean of noisy - reference) and spread (std of noisy - reference) per color, snr,
    method: the spread is the noise's scatter alone, not the runs' different references."""
    frame = results.copy()
    for q in QUANTITIES:
        frame[f"{q}_error"] = frame[q] - frame[f"{q}_clean"]
    keys = ["color", "snr_db", "method"]
    grouped = frame.groupby(keys, sort=False)
    out = {}
    for q in QUANTITIES:
        out[f"{q}_clean"] = grouped[f"{q}_clean"].mean()
        out[f"{q}_bias"] = grouped[f"{q}_error"].mean()
        out[f"{q}_spread"] = grouped[f"{q}_error"].std(ddof=1)
    return pd.DataFrame(out)


def markdown(summary: pd.DataFrame, runs: int) -> str:
    """The summary as a markdown table: bias ± spread of each quantity."""
    head = (
        "| noise | SNR [dB] | method | resonance bias ± spread [Hz] | damping bias ± spread "
        "| gain bias ± spread [m/s/V] |\n|---|---|---|---|---|---|"
    )
    legend = "bias = mean(estimate - reference), spread = std(estimate - reference)"
    lines = [f"{runs} runs per row; {legend}.", "", head]
    for (color, snr, method), row in summary.iterrows():
        cells = [f"{row[f'{q}_bias']:+.3g} ± {row[f'{q}_spread']:.3g}" for q in QUANTITIES]
        lines.append(f"| {color} | {snr:g} | {method} | " + " | ".join(cells) + " |")
    ref = summary.iloc[0]
    lines += [
        "",
        f"Mean reference (clean-record output-error model of order {ORDER}): resonance "
        f"{ref['freq_hz_clean']:.3f} Hz, damping {ref['damping_clean']:.4f}, "
        f"gain {ref['gain_clean']:.5f} m/s/V.",
    ]
    return "\n".join(lines)


def write_table(path: Path, table: str, begin: str = BEGIN, end: str = END) -> None:
    """Put ``table`` between the markers of ``path`` (appended with markers if absent)."""
    text = path.read_text() if path.exists() else ""
    block = f"{begin}\n{table}\n{end}"
    if begin in text and end in text:
        text = text[: text.index(begin)] + block + text[text.index(end) + len(end) :]
    else:
        text = f"{text.rstrip()}\n\n{block}\n" if text else f"{block}\n"
    path.write_text(text)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--runs", type=int, default=100)
    parser.add_argument("--out", type=Path, default=Path("docs/noise.md"))
    parser.add_argument(
        "--nonlinear",
        action="store_true",
        help="the drive with its converter and friction (its own table in --out)",
    )
    args = parser.parse_args()
    start = time.perf_counter()
    summary = summarize(run(args.runs, plant=drive(args.nonlinear)))
    table = markdown(summary, args.runs)
    if args.nonlinear:
        write_table(
            args.out,
            table,
            BEGIN.replace("table", "table, nonlinear drive"),
            END.replace("table", "table, nonlinear drive"),
        )
    else:
        write_table(args.out, table)
    print(table)
    print(f"{args.runs} runs in {time.perf_counter() - start:.0f} s; wrote {args.out}")


if __name__ == "__main__":
    main()
