"""The fleet generator, the wear laws and the daily test: deterministic, documented, observable."""

from __future__ import annotations

import json
import math

import numpy as np
import pandas as pd
import pytest
from typer.testing import CliRunner

from feeddrive.cli._app import app
from feeddrive.exceptions import DataError, ParameterError
from feeddrive.fleet.daily import SAMPLES, RecordInfo, analyse, read_info, run_daily, write_record
from feeddrive.fleet.generate import Fleet, make_fleet
from feeddrive.fleet.store import file_hash
from feeddrive.fleet.wear import NUT_COMPLIANCE_SHARE, SERVICE_SIZE, WearLaw
from feeddrive.sim.presets import paper_params
from fleet_data import TINY, fleet, records


def test_same_seed_same_files_other_seed_other_files(tmp_path) -> None:
    first = fleet(**TINY)
    again = CliRunner().invoke(
        app,
        ["fleet", "generate", "--machines", "2", "--days", "4", "--seed", "5", "--out",
         str(tmp_path / "again")],
    )  # fmt: skip
    assert again.exit_code == 0, again.output
    ours, theirs = records(first), records(tmp_path / "again")
    assert len(ours) == 2 * 3 * 4 == len(theirs)
    assert [p.relative_to(first) for p in ours] == [
        p.relative_to(tmp_path / "again") for p in theirs
    ]
    assert [file_hash(p) for p in ours] == [file_hash(p) for p in theirs]
    assert (first / "truth.json").read_text() == (tmp_path / "again" / "truth.json").read_text()
    other = make_fleet(2, 4, seed=6)
    assert [a.params.K for a in other.axes] != [a.params.K for a in make_fleet(2, 4, 5).axes]


def test_truth_layout_and_manifest() -> None:
    folder = fleet(**TINY)
    truth = json.loads((folder / "truth.json").read_text())
    assert list(truth) == ["worn"]
    assert truth["worn"], "a fleet of 6 axes has a worn one"
    for item in truth["worn"]:
        assert list(item) == ["axis", "onset_day", "kind"]
        assert isinstance(item["axis"], str) and isinstance(item["onset_day"], int)
        assert item["kind"] in ("stiffness", "friction", "gain")
    manifest = Fleet.load(folder)
    assert manifest.truth() == truth
    assert {a.axis for a in manifest.axes} == {f"m00{m}-{x}" for m in range(2) for x in "xyz"}


def test_record_layout_identity_and_timestamp() -> None:
    path = records(fleet(**TINY))[5]
    info = read_info(path)
    frame = pd.read_parquet(path)
    assert list(frame.columns) == ["t", "vrv", "v_p", "omega_m", "i_a"]
    assert len(frame) == SAMPLES
    assert info.axis in path.name and info.time.date().isoformat() in path.name
    assert info.time.tzinfo is not None and info.day == 1
    assert info.kt == paper_params().Kt


def test_wear_laws_formulas() -> None:
    law = WearLaw("stiffness", 10, 0.05)
    assert law.change(10) == 0.0
    # preload down to 1 - 0.5 = 0.5 on day 20: K/K0 = 1/((1 - c) + c 0.5^(-1/3))
    c = NUT_COMPLIANCE_SHARE
    assert law.change(20) == pytest.approx(1 - 1 / ((1 - c) + c * 0.5 ** (-1 / 3)), rel=1e-12)
    for kind in ("stiffness", "friction", "gain"):
        law = WearLaw.crossing_after(kind, 20, 12.0)
        assert law.crossing_day() == 32
        assert law.change(32) == pytest.approx(SERVICE_SIZE[kind], rel=1e-9)
        assert law.change(31) < SERVICE_SIZE[kind]
    p = paper_params()
    worn = WearLaw("friction", 0, 0.1).apply(p, 5)
    assert (worn.Fc, worn.Fs) == pytest.approx((1.5 * p.Fc, 1.5 * p.Fs))
    assert WearLaw("gain", 0, 0.01).apply(p, 10).Ktac == pytest.approx(0.9 * p.Ktac)
    with pytest.raises(ParameterError, match="kind"):
        WearLaw("backlash", 0, 0.1)  # type: ignore[arg-type]
    with pytest.raises(ParameterError, match="rate"):
        WearLaw("gain", 0, 0.0)


def test_identified_resonance_tracks_stiffness(tmp_path) -> None:
    """The daily test's resonance follows the axial stiffness; gain and friction theirs."""
    p = paper_params()
    found = {}
    for name, params in {
        "new": p,
        "K 0.81": p.replace(K=0.81 * p.K),
        "K 0.64": p.replace(K=0.64 * p.K),
        "Fc 1.5": p.replace(Fc=1.5 * p.Fc, Fs=1.5 * p.Fs),
        "Ktac 0.95": p.replace(Ktac=0.95 * p.Ktac),
    }.items():
        frame = run_daily(params, line_phase=0.0, rng=np.random.default_rng(3))
        info = RecordInfo.nameplate(
            p, axis="a", machine="m", timestamp=pd.Timestamp("2024-01-01", tz="UTC"), day=0
        )
        found[name] = analyse(write_record(frame, info, tmp_path / f"{name}.parquet"))
    f0 = found["new"]["resonance_hz"]
    # the closed-loop resonance falls a little faster than sqrt(K): exponent 0.55-0.65
    for name, k in (("K 0.81", 0.81), ("K 0.64", 0.64)):
        exponent = math.log(found[name]["resonance_hz"] / f0) / math.log(k)
        assert 0.45 < exponent < 0.7, (name, exponent)
    assert found["new"]["friction_n"] == pytest.approx(p.Fc, rel=0.06)
    assert found["Fc 1.5"]["friction_n"] == pytest.approx(1.5 * p.Fc, rel=0.06)
    gain_rise = found["Ktac 0.95"]["dc_gain"] / found["new"]["dc_gain"]
    assert gain_rise == pytest.approx(1 / 0.95, abs=0.02)
    assert found["new"]["dc_gain"] == pytest.approx(2.65 / 60, rel=0.03)


def test_bad_arguments_and_foreign_files(tmp_path) -> None:
    with pytest.raises(ParameterError, match="machines == 0"):
        make_fleet(0, 3)
    plain = tmp_path / "plain.parquet"
    pd.DataFrame({"t": [0.0, 0.004], "vrv": [0.0, 1.0]}).to_parquet(plain)
    with pytest.raises(DataError, match="not a feeddrive daily test record"):
        analyse(plain)
    result = CliRunner().invoke(
        app, ["fleet", "generate", "--machines", "1", "--days", "0", "--out", str(tmp_path)]
    )
    assert result.exit_code == 2
