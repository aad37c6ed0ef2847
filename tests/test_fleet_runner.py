"""Identifying a fleet on dask.distributed: everything stored once, whatever dies on the way."""

from __future__ import annotations

import logging
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest
from distributed import Client, LocalCluster
from typer.testing import CliRunner

from feeddrive.cli import main
from feeddrive.cli._app import app
from feeddrive.fleet.runner import identify_records
from feeddrive.fleet.store import Store, file_hash
from fleet_data import DETECT, TINY, copy_fleet, fleet, records


@pytest.fixture(scope="module")
def client():
    """One LocalCluster of two single-threaded worker processes for the module."""
    with (
        LocalCluster(
            n_workers=2,
            threads_per_worker=1,
            processes=True,
            dashboard_address=None,
            silence_logs=logging.CRITICAL,
        ) as cluster,
        Client(cluster) as c,
    ):
        yield c


def test_every_record_once_and_a_rerun_skips_them(client, tmp_path: Path) -> None:
    paths = records(fleet(**TINY))
    store = Store(tmp_path / "s.sqlite")
    seen = []
    summary = identify_records(paths, store, client=client, progress=lambda d, t: seen.append(d))
    assert (summary.submitted, summary.stored, summary.failed, summary.lost) == (24, 24, 0, [])
    assert seen[-1] == 24
    rows = store.frame()
    assert len(rows) == 24 and rows["data_hash"].is_unique
    assert set(rows["data_hash"]) == {file_hash(p) for p in paths}
    assert rows["resonance_hz"].between(30, 60).all() and rows["friction_n"].between(150, 600).all()
    assert (rows["method"] == "ls").all() and (rows["order"] == 3).all()
    again = identify_records(paths, store, client=client)
    assert (again.already_stored, again.submitted, again.stored) == (24, 0, 0)
    store.close()


def test_corrupt_records_are_stored_as_failed_and_the_run_goes_on(client, tmp_path) -> None:
    folder = copy_fleet(fleet(**TINY), tmp_path / "fleet")
    paths = records(folder)
    paths[3].write_bytes(paths[3].read_bytes()[:2000])  # truncated: the footer is gone
    paths[7].write_text("t,vrv\n0,1\n")  # not Parquet at all
    store = Store(tmp_path / "s.sqlite")
    summary = identify_records(paths, store, client=client)
    assert (summary.stored, summary.failed) == (24, 2)
    failed = store.frame(status="failed").set_index("path")
    assert set(failed.index) == {str(paths[3].resolve()), str(paths[7].resolve())}
    assert failed["reason"].str.startswith("DataError:").all()
    assert "not a readable Parquet file" in failed.loc[str(paths[7].resolve()), "reason"]
    assert store.count("ok") == 22
    store.close()


@pytest.mark.slow
def test_a_worker_killed_mid_run_loses_nothing(client, tmp_path: Path) -> None:
    paths = records(fleet(**DETECT))[:160]
    store = Store(tmp_path / "s.sqlite")
    pids = client.run(os.getpid)
    killed = []

    def kill_one(done: int, total: int) -> None:
        if not killed and done < total:
            victim = sorted(pids.values())[0]
            os.kill(victim, signal.SIGKILL)
            killed.append(victim)

    summary = identify_records(paths, store, client=client, progress=kill_one)
    assert killed, "the run ended before a worker could be killed"
    assert (summary.stored, summary.failed, summary.lost) == (160, 0, [])
    assert set(store.frame()["data_hash"]) == {file_hash(p) for p in paths}
    client.wait_for_workers(2, timeout=60)  # the nanny restarts it for the next tests
    store.close()


def _cli(*args: str, **kwargs) -> subprocess.Popen:
    return subprocess.Popen(
        [sys.executable, "-m", "feeddrive", "fleet", *args],
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
        **kwargs,
    )


@pytest.mark.slow
def test_sigkill_of_the_whole_run_then_restart(tmp_path: Path) -> None:
    folder = fleet(**DETECT)
    url = str(tmp_path / "s.sqlite")
    pattern = f"{folder}/**/*.parquet"
    run = _cli("identify", pattern, "--store", url, "--workers", "1", start_new_session=True)
    store = Store(url)
    deadline = time.monotonic() + 120
    while store.count() < 64 and run.poll() is None and time.monotonic() < deadline:
        time.sleep(0.05)
    os.killpg(run.pid, signal.SIGKILL)  # the client, its scheduler and its worker at once
    run.communicate()
    at_kill = store.count()
    assert 64 <= at_kill < 480, f"{at_kill} rows when killed: the run was not caught mid-way"
    restart = _cli("identify", pattern, "--store", url, "--workers", "0")
    _, err = restart.communicate(timeout=120)
    assert restart.returncode == 0, err
    assert f"{at_kill} already stored" in err
    rows = store.frame(status=None)
    assert len(rows) == 480 and rows["data_hash"].is_unique
    assert set(rows["data_hash"]) == {file_hash(p) for p in records(folder)}
    store.close()


def test_cli_errors_are_one_line(tmp_path: Path, monkeypatch, capsys) -> None:
    pattern = str(tmp_path / "none-*.parquet")
    argv = ["feeddrive", "fleet", "identify", pattern, "--store", str(tmp_path / "s.db")]
    monkeypatch.setattr(sys, "argv", argv)
    with pytest.raises(SystemExit) as exit_:
        main()
    assert exit_.value.code == 1
    assert capsys.readouterr().err.splitlines() == [
        f"feeddrive: error: {pattern!r} matches no file"
    ]
    both = ["fleet", "identify", "x", "--store", "s", "--workers", "1", "--scheduler", "tcp://h:1"]
    result = CliRunner().invoke(app, both)
    assert result.exit_code == 2 and "not both" in result.output
