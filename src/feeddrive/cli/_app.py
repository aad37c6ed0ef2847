"""The typer application that every command module registers on."""

from __future__ import annotations

import typer

app = typer.Typer(
    name="feeddrive",
    help="Identify, validate and control machine-tool feed drives.",
    no_args_is_help=True,
    pretty_exceptions_show_locals=False,
    pretty_exceptions_enable=False,
    add_completion=False,
)


@app.callback()
def _root() -> None:
    """Identify, validate and control machine-tool feed drives."""
