"""Command-line interface: ``feeddrive COMMAND``, one module per command.

Library errors (:class:`feeddrive.FeedDriveError`) are printed as one line on
stderr with exit status 1; usage errors exit with status 2 (typer's own).
"""

from __future__ import annotations

import sys

from feeddrive.exceptions import FeedDriveError

from ._app import app

# Each import registers its command(s) on ``app``.
from . import simulate  # noqa: E402,F401
from . import report  # noqa: E402,F401
from . import reproduce  # noqa: E402,F401
from . import identify  # noqa: E402,F401
from . import paper  # noqa: E402,F401


def main() -> None:
    """Entry point of the ``feeddrive`` console script."""
    try:
        app()
    except FeedDriveError as exc:
        print(f"feeddrive: error: {exc}", file=sys.stderr)
        sys.exit(1)
