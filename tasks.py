#!/usr/bin/env python3
"""Set up and run feeddrive from a fresh clone, with only Python 3.11+ and pip.

    python3 tasks.py reproduce [--out DIR]   the paper's reproduction on the built-in simulator
    python3 tasks.py test [pytest args]      the test suite

Each command first makes a virtual environment in .venv (once) and installs
the package with its test dependencies into it (again whenever pyproject.toml
changes), then runs inside it.
"""

from __future__ import annotations

import hashlib
import os
import subprocess
import sys
import venv
from pathlib import Path

ROOT = Path(__file__).resolve().parent
VENV = ROOT / ".venv"
BIN = VENV / ("Scripts" if os.name == "nt" else "bin")
PY = BIN / ("python.exe" if os.name == "nt" else "python")


def setup() -> None:
    """Create .venv and install the package (editable, with test extras) when needed."""
    if sys.version_info < (3, 11):  # noqa: UP036 - run by whatever python3 a user has
        sys.exit(f"feeddrive needs Python 3.11 or newer, this is {sys.version.split()[0]}")
    stamp = VENV / ".feeddrive-installed"
    digest = hashlib.sha256((ROOT / "pyproject.toml").read_bytes()).hexdigest()
    if PY.exists() and stamp.exists() and stamp.read_text() == digest:
        return
    if not PY.exists():
        print("creating .venv ...", file=sys.stderr)
        try:
            venv.EnvBuilder(with_pip=True).create(VENV)
        except (OSError, subprocess.CalledProcessError) as exc:
            sys.exit(f"could not create .venv ({exc}); on Debian/Ubuntu: apt install python3-venv")
    print("installing feeddrive and its dependencies into .venv ...", file=sys.stderr)
    subprocess.run([str(PY), "-m", "pip", "install", "-q", "--upgrade", "pip"], check=True)
    subprocess.run([str(PY), "-m", "pip", "install", "-q", "-e", f"{ROOT}[test]"], check=True)
    stamp.write_text(digest)


def main(argv: list[str]) -> int:
    if not argv or argv[0] not in ("reproduce", "test"):
        print(__doc__, file=sys.stderr)
        return 2
    setup()
    env = dict(os.environ, MPLBACKEND="Agg")
    if argv[0] == "test":
        cmd = [str(PY), "-m", "pytest", *argv[1:]]
    else:
        cmd = [str(BIN / "feeddrive"), "reproduce", *argv[1:]]
    return subprocess.run(cmd, cwd=ROOT, env=env).returncode


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
