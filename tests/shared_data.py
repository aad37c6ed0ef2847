"""Where the real records live: ``../shared/data`` beside the repository, or $FEEDDRIVE_DATA.

The records are read in place, never copied into the repository; tests that need
a folder that is absent are skipped with a message naming it.
"""

from __future__ import annotations

import os
from pathlib import Path

import pytest

DATA = Path(
    os.environ.get("FEEDDRIVE_DATA", Path(__file__).resolve().parents[2] / "shared" / "data")
)


def record(folder: str, name: str) -> Path:
    """Path of ``DATA/folder/name``; skip the test if it is absent."""
    path = DATA / folder / name
    if not path.is_file():
        pytest.skip(f"real record {path} not found (set FEEDDRIVE_DATA to the shared data folder)")
    return path
