"""The README's example and command lines run as written."""

import re
import shlex
from pathlib import Path

from typer.testing import CliRunner

from feeddrive.cli import app

README = (Path(__file__).resolve().parents[1] / "README.md").read_text()


def test_readme_python_example_runs(capsys):
    block = re.search(r"```python\n(.*?)```", README, re.S).group(1)
    namespace: dict = {}
    exec(compile(block, "README.md", "exec"), namespace)
    assert namespace["scan"].recommended_order == 3
    assert namespace["model"].order == 3
    assert "Verdicts" in capsys.readouterr().out


def test_readme_command_lines_run(tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    block = re.search(r"Command line.*?```\n(.*?)```", README, re.S).group(1)
    lines = [ln for ln in block.splitlines() if ln.startswith("feeddrive ")]
    assert len(lines) >= 4
    runner = CliRunner()
    for line in lines:
        result = runner.invoke(app, shlex.split(line)[1:])
        assert result.exit_code == 0, (line, result.output)
    assert (tmp_path / "result.json").exists()
    assert (tmp_path / "reproduction" / "report.html").exists()
