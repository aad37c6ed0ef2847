"""``feeddrive simulate``: run one test on a preset drive and write the record."""

from __future__ import annotations

import math
from dataclasses import replace
from enum import Enum
from pathlib import Path
from typing import cast

import numpy as np
import typer

from feeddrive import noise, signals
from feeddrive.exceptions import ParameterError
from feeddrive.sim import DEFAULT_LINE_PHASE, FeedDrive
from feeddrive.sim.presets import PAPER_AMPLIFIER
from feeddrive.sim.record import CONTRACT_COLUMNS, SimRecord

from ._app import app


class Preset(str, Enum):
    paper = "paper"


class Input(str, Enum):
    vrv = "vrv"
    fl = "fl"


class NoiseColor(str, Enum):
    white = "white"
    colored = "colored"


#: Columns that are not measured outputs (time and the inputs): never noisy.
CLEAN_COLUMNS = ("t", "vrv", "fl", "xr")


def add_measurement_noise(
    record: SimRecord,
    snr_db: float,
    color: noise.NoiseColor,
    seed: int | None,
    columns: tuple[str, ...] | None,
) -> tuple[SimRecord, list[str]]:
    """The record with noise on every output column it writes, and the constant ones skipped.

    A constant output (at rest through the test) has no signal power to set
    a noise level against, and is written clean.
    """
    names = [c for c in (columns or tuple(record.columns)) if c not in CLEAN_COLUMNS]
    moving = [c for c in names if np.ptp(record[c]) > 0.0]
    noisy = noise.noise_frame({c: record[c] for c in moving}, snr_db, color, seed)
    noisy_record = replace(record, columns={**record.columns, **noisy})
    return noisy_record, [c for c in names if c not in moving]


class SignalKind(str, Enum):
    step = "step"
    rect = "rect"
    tri = "tri"
    ramp = "ramp"
    prbs = "prbs"
    chirp = "chirp"


def build_signal(kind: str, amplitude: float, start: float, width: float | None,
                 seed: int | None, bit_time: float, f0: float, f1: float,
                 t_end: float) -> signals.Signal:
    """The test signal the CLI options describe (``width`` defaults to the rest of the record)."""
    rest = t_end - start
    if kind in ("rect", "tri") and width is None:
        raise ParameterError(f"--signal {kind} needs --width (the pulse duration in s)")
    if kind == "step":
        return signals.step(amplitude, start)
    if kind == "rect":
        return signals.rect(amplitude, width, start)
    if kind == "tri":
        return signals.tri(amplitude, width, start)
    if kind == "ramp":
        return signals.ramp(amplitude, start, math.inf if width is None else width)
    if rest <= 0 and width is None:
        raise ParameterError(f"--start {start} is at or after the end of the record ({t_end} s)")
    duration = rest if width is None else width
    if kind == "prbs":
        return signals.prbs(amplitude, bit_time, duration, start, seed=seed)
    return signals.chirp(amplitude, f0, f1, duration, start)


def plot_record(record: SimRecord, path: Path, input_name: str) -> None:
    """Input, slide position and slide velocity of a record against time, as a PNG."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(3, 1, sharex=True, figsize=(7, 6), constrained_layout=True)
    unit = record.units[input_name]
    label = "velocity reference V_rv" if input_name == "vrv" else "cutting load F_L"
    axes[0].plot(record.t, record[input_name], drawstyle="steps-post")
    axes[0].set_ylabel(f"{label} [{unit}]")
    axes[1].plot(record.t, record["x_p"] * 1e3)
    axes[1].set_ylabel("slide position x_p [mm]")
    axes[2].plot(record.t, record["v_p"] * 60.0)
    axes[2].set_ylabel("slide velocity [m/min]")
    axes[2].set_xlabel("time t [s]")
    for ax in axes:
        ax.grid(True, alpha=0.3)
    fig.savefig(path, dpi=110)
    plt.close(fig)


@app.command()
def simulate(
    out: Path = typer.Option(..., "--out", help="Output file, .csv or .parquet."),
    preset: Preset = typer.Option(Preset.paper, help="Drive preset."),
    input: Input = typer.Option(Input.vrv, "--input", help="Which input gets the test signal."),
    signal: SignalKind = typer.Option(SignalKind.step, "--signal", help="Test signal."),
    amplitude: float = typer.Option(1.0, help="Amplitude [V for vrv, N for fl; per s for ramp]."),
    start: float = typer.Option(0.0, help="Start of the test signal [s]."),
    width: float | None = typer.Option(None, help="Pulse width, ramp/PRBS/chirp duration [s]."),
    line_phase: float = typer.Option(DEFAULT_LINE_PHASE, help="Line-voltage angle at t = 0 [rad]."),
    seed: int | None = typer.Option(
        None,
        help="Seed of the PRBS and of the measurement noise (each its own stream: the clean "
        "record is the same with or without --noise-snr).",
    ),
    bit_time: float | None = typer.Option(None, help="PRBS bit time [s] (default: dt)."),
    f0: float = typer.Option(1.0, help="Chirp start frequency [Hz]."),
    f1: float = typer.Option(100.0, help="Chirp end frequency [Hz]."),
    dt: float = typer.Option(0.004, help="Sampling interval [s]."),
    samples: int = typer.Option(100, help="Number of samples (from t = 0)."),
    amplifier: str = typer.Option(
        PAPER_AMPLIFIER,
        help="'ccm' (circulating-current converter, the preset's), 'scr' (circulating-current "
        "free) or 'ideal' (K_SCR, no firing).",
    ),
    all_columns: bool = typer.Option(False, help="Also write v_c and alpha."),
    plot: Path | None = typer.Option(None, "--plot", help="Also draw the record into this PNG."),
    noise_snr: float | None = typer.Option(
        None, "--noise-snr", help="Add measurement noise to every output column at this SNR [dB]."
    ),
    noise_color: NoiseColor = typer.Option(
        NoiseColor.white, "--noise-color", help="Noise spectrum: white, or colored (low-pass)."
    ),
) -> None:
    """Simulate a test on the drive, at rest before the signal starts; write one row per sample."""
    if out.suffix.lower() not in (".csv", ".parquet", ".pq"):
        raise ParameterError(f"--out {out}: the suffix must be .csv or .parquet")
    drive = FeedDrive.paper(amplifier=amplifier)
    t_end = dt * samples  # a signal without --width lasts through the last sample
    sig = build_signal(signal.value, amplitude, start, width, seed,
                       dt if bit_time is None else bit_time, f0, f1, t_end)
    kwargs = {input.value: sig}
    record = drive.simulate(**kwargs, dt=dt, samples=samples, line_phase=line_phase)
    columns = None if all_columns else CONTRACT_COLUMNS
    if noise_snr is not None:
        color = cast(noise.NoiseColor, noise_color.value)
        record, clean = add_measurement_noise(record, noise_snr, color, seed, columns)
        typer.echo(f"noise at {noise_snr:g} dB ({noise_color.value}) on the outputs", err=True)
        if clean:
            typer.echo(f"constant columns left without noise: {', '.join(clean)}", err=True)
    record.write(out, columns=columns)
    if plot is not None:
        plot_record(record, plot, input.value)
    typer.echo(f"wrote {samples} samples to {out}", err=True)
