"""``feeddrive reproduce``: the paper's experiments, tables, figures and report in one run."""

from __future__ import annotations

import time
from pathlib import Path
from typing import Annotated

import typer
from rich.console import Console
from rich.markup import escape
from rich.progress import BarColumn, Progress, TextColumn, TimeElapsedColumn
from rich.table import Table

from feeddrive.paper import EXPERIMENTS, comparison
from feeddrive.report.reproduction import ExperimentRun, reproduce, write_reproduction

from ._app import app
from .report import output_folder

#: progress steps: one per experiment, then the two of write_reproduction (page, files)
STEPS = len(EXPERIMENTS) + 2


def paper_table(run: ExperimentRun) -> Table:
    """Our order tests beside the paper's, one column pair per order, as a rich table."""
    exp = run.experiment
    header, rows = comparison(exp, run.scan)
    title = (
        f"Table {exp.key[-1]}: {exp.title} - recommended order {run.scan.recommended_order} "
        f"(paper: {exp.chosen_order})"
    )
    table = Table(title=escape(title), show_lines=True)
    table.add_column(header[0], style="bold")
    for head in header[1:]:
        table.add_column(escape(head), justify="right", style="dim" if "paper" in head else None)
    for label, cells in rows:
        table.add_row(escape(label), *map(escape, cells))
    return table


@app.command("reproduce")
def reproduce_command(
    out: Annotated[
        Path, typer.Option("--out", help="Folder for figures, tables, models and report.html.")
    ] = Path("reproduction"),
) -> None:
    """Rerun the paper's experiments on the simulated drive and write the report."""
    start = time.perf_counter()
    out = output_folder(out)
    err = Console(stderr=True)
    columns = (TextColumn("{task.description}"), BarColumn(), TimeElapsedColumn())
    with Progress(*columns, console=err) as progress:
        task = progress.add_task("reproduce", total=STEPS)
        done = 0

        def step(text: str) -> None:  # called as each step starts
            nonlocal done
            progress.update(task, description=text, completed=done)
            done += 1

        rep = reproduce(progress=step)
        paths = write_reproduction(rep, out, progress=step)
        progress.update(task, description="done", completed=STEPS)
    console = Console(width=200)
    for run in rep.runs:
        console.print(paper_table(run))
        m = run.experiment.chosen_order
        for figure, c in run.validations.items():
            console.print(
                f"{figure}, order-{m} model: RMS error {100 * c.relative_error:.1f} % of the "
                f"RMS signal, fit {c.fit_percent:.1f} %, lag {c.lag} samples, "
                f"{int((~c.polarity_agrees).sum())} sign disagreements at "
                f"{c.turning_points.size} turning points"
            )
    err.print(f"wrote {paths['report']} and {out}/ in {time.perf_counter() - start:.1f} s")
