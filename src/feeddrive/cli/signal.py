"""``feeddrive signal``: excitation files a drive can play (columns t [s], u)."""

from __future__ import annotations

from enum import StrEnum
from pathlib import Path
from typing import Annotated

import typer

from feeddrive.exceptions import ParameterError

from ._app import app

signal_app = typer.Typer(
    help="Design excitation signals (multisine, PRBS, chirp) and write them as t,u CSV.",
    no_args_is_help=True,
    pretty_exceptions_show_locals=False,
    pretty_exceptions_enable=False,
)
app.add_typer(signal_app, name="signal")


class Grid(StrEnum):
    full = "full"
    odd = "odd"
    odd_random = "odd-random"


class Phase(StrEnum):
    schroeder = "schroeder"
    random = "random"


class Sweep(StrEnum):
    linear = "linear"
    logarithmic = "logarithmic"


def parse_band(text: str) -> tuple[float, float]:
    """``"1:200"`` -> (1.0, 200.0) [Hz]."""
    lo, sep, hi = text.partition(":")
    try:
        band = (float(lo), float(hi))
    except ValueError:
        raise ParameterError(f"--band {text!r}: give low:high in Hz, e.g. 1:200") from None
    if not sep:
        raise ParameterError(f"--band {text!r}: give low:high in Hz, e.g. 1:200")
    return band


def _written(sig, out: Path) -> None:  # type: ignore[no-untyped-def]
    sig.to_csv(out)
    typer.echo(
        f"wrote {out}: {sig.u.size} samples ({sig.periods} x {sig.period_samples}), "
        f"dt {sig.dt:g} s, crest factor {sig.crest_factor:.2f}",
        err=True,
    )


Out = Annotated[Path, typer.Option("--out", help="CSV file to write (columns t, u).")]
Dt = Annotated[float, typer.Option("--dt", help="Sampling interval in s.")]
Amplitude = Annotated[float, typer.Option("--amplitude", help="Peak value (input unit).")]
Periods = Annotated[int, typer.Option("--periods", help="Number of periods.")]


@signal_app.command()
def multisine(
    band: Annotated[str, typer.Option("--band", help="Excited band low:high in Hz.")],
    period_samples: Annotated[int, typer.Option("--period-samples", help="Samples per period.")],
    dt: Dt,
    out: Out,
    periods: Periods = 1,
    amplitude: Amplitude = 1.0,
    grid: Annotated[Grid, typer.Option("--grid", help="Lines: full, odd, odd-random.")] = Grid.full,
    phase: Annotated[
        Phase, typer.Option("--phase", help="schroeder or random phases.")
    ] = Phase.schroeder,
    crest_iterations: Annotated[
        int, typer.Option("--crest-iterations", help="Crest-factor minimisation iterations.")
    ] = 0,
    seed: Annotated[int | None, typer.Option("--seed", help="Seed of random phases/grid.")] = None,
) -> None:
    """A multisine of equal-amplitude lines, repeated over whole periods."""
    from feeddrive.frequency import multisine as design

    sig = design(
        period_samples,
        dt,
        parse_band(band),
        periods=periods,
        amplitude=amplitude,
        grid=grid.value,
        phase=phase.value,
        crest_iterations=crest_iterations,
        seed=seed,
    )
    _written(sig, out)


@signal_app.command()
def prbs(
    bits: Annotated[int, typer.Option("--bits", help="Shift-register length n: 2^n - 1 bits.")],
    dt: Dt,
    out: Out,
    clock: Annotated[int, typer.Option("--clock", help="Samples per bit.")] = 1,
    periods: Periods = 1,
    amplitude: Amplitude = 1.0,
) -> None:
    """A maximum-length binary sequence (levels +/- amplitude)."""
    from feeddrive.frequency import prbs as design

    _written(design(bits, dt, clock=clock, periods=periods, amplitude=amplitude), out)


@signal_app.command()
def chirp(
    band: Annotated[str, typer.Option("--band", help="Start:end frequency in Hz.")],
    samples: Annotated[int, typer.Option("--samples", help="Samples per sweep.")],
    dt: Dt,
    out: Out,
    periods: Periods = 1,
    amplitude: Amplitude = 1.0,
    sweep: Annotated[Sweep, typer.Option("--sweep", help="linear or logarithmic.")] = Sweep.linear,
) -> None:
    """A swept sine."""
    from feeddrive.frequency import chirp as design

    sig = design(
        samples, dt, parse_band(band), periods=periods, amplitude=amplitude, method=sweep.value
    )
    _written(sig, out)
