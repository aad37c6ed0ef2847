"""The sampled loop on the nonlinear drive, the verification figures and the claims of #7."""

from __future__ import annotations

import math
import warnings

import control as ct
import numpy as np
import pytest

from feeddrive import signals
from feeddrive.design import DesignWarning, design_plant, proportional, state_feedback
from feeddrive.design.verify import FIGURES, monte_carlo, perturbed_drives, verify
from feeddrive.exceptions import ParameterError
from feeddrive.paper import TABLE1
from feeddrive.sim import FeedDrive
from feeddrive.sim.sampled import reference_derivatives, simulate_sampled

DT = 0.004


def _p_controller(kp: float) -> ct.StateSpace:
    return ct.ss(np.zeros((0, 0)), np.zeros((0, 4)), np.zeros((1, 0)), [[kp, 0, 0, -kp]], DT)


def test_sampled_loop_equals_the_discretized_linear_drive():
    """Ideal amplifier, no friction: the simulator under a digital P loop is the ZOH
    discretization of the linearized drive under the same loop, to integration accuracy."""
    params = FeedDrive.paper().params.replace(Fc=0.0, Fs=0.0)
    drive = FeedDrive(params, amplifier="ideal")
    kp = 300.0
    rec = simulate_sampled(drive, _p_controller(kp), xr=signals.step(1e-3), samples=200)
    g = ct.c2d(ct.ss(drive.linearize().ss[["x_p"], ["vrv"]]), DT, "zoh")
    closed = ct.feedback(kp * g, 1)
    t = DT * np.arange(200)
    y = np.asarray(ct.forced_response(closed, T=t, U=1e-3 * np.ones_like(t)).outputs).ravel()
    assert np.max(np.abs(rec["x_p"] - y)) < 1e-6 * 1e-3
    assert np.allclose(rec["vrv"], kp * (1e-3 - rec["x_p"]), atol=1e-12)
    assert np.all(rec["x_r"] == 1e-3) and rec.experiment["position_loop"] == "digital"


def test_the_output_limit_holds():
    rec = simulate_sampled(
        FeedDrive.paper(), _p_controller(5e3), xr=signals.step(1e-3), samples=50, vrv_limit=1.5
    )
    assert np.max(np.abs(rec["vrv"])) == pytest.approx(1.5)  # 5 V asked for at the step


def test_reference_derivatives_of_a_planned_move():
    t = DT * np.arange(10)
    ramp = signals.Signal(np.array([0.0, 0.02, 0.02]), np.array([0.0, 0.001, 0.003]))
    v, a = reference_derivatives(ramp, t)
    assert np.allclose(v[:5], 0.05) and v[5] == 0.0  # the jump at 0.02 s is no velocity
    assert a[0] == pytest.approx(0.05 / DT) and a[5] == pytest.approx(-0.05 / DT)
    v2, _ = reference_derivatives(signals.ramp(0.04), t)
    assert np.allclose(v2, 0.04)


@pytest.mark.parametrize(
    "controller, word",
    [
        (ct.ss([], [], [], [[1.0, 0, 0, -1.0]]), "discrete-time"),
        (ct.ss([], [], [], [[1.0, -1.0]], DT), "inputs"),
    ],
)
def test_bad_controllers_are_refused(controller, word):
    with pytest.raises(ParameterError, match=word):
        simulate_sampled(FeedDrive.paper(), controller, samples=10)


@pytest.fixture(scope="module")
def scan():
    return TABLE1.scan()


@pytest.fixture(scope="module")
def runs(scan):
    plant = design_plant(scan.models[3])
    design = state_feedback(plant, "place")
    baseline = proportional(plant)
    drive = FeedDrive.paper()
    return {
        "design": verify(design, drive),
        "baseline": verify(baseline, drive),
        "lq": verify(state_feedback(plant, "lq"), drive),
        "design_controller": design,
    }


def test_figures_are_read_from_the_records(runs):
    v = runs["baseline"]
    f, step, ramp, load = v.figures, v.records["step"], v.records["ramp"], v.records["load"]
    assert f.step_overshoot == pytest.approx(max(0.0, step["x_p"].max() - 1e-3) / 1e-3)
    err = np.abs(step["x_p"] - 1e-3)
    last = np.flatnonzero(err > 0.02e-3)[-1]
    assert f.step_settling_time == pytest.approx(step.t[last + 1])
    quarter = ramp.t.size // 4
    assert f.following_error == pytest.approx(np.mean((ramp["x_r"] - ramp["x_p"])[-quarter:]))
    assert f.load_peak_deflection == pytest.approx(np.max(np.abs(load["x_p"])))
    assert f.static_stiffness == pytest.approx(10230.0 / abs(np.mean(load["x_p"][-quarter:])))
    assert set(f.to_dict()) == {*FIGURES, "static_stiffness", "stable"}


@pytest.mark.parametrize("method", ["design", "lq"])
def test_model_based_design_beats_the_baseline_on_the_nonlinear_drive(runs, method):
    d, b = runs[method].figures, runs["baseline"].figures
    assert d.stable and b.stable
    assert d.load_peak_deflection < b.load_peak_deflection
    assert abs(d.following_error) < 0.2 * abs(b.following_error)
    assert d.static_stiffness > b.static_stiffness


def test_design_from_the_wrong_order_is_worse(scan, runs):
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", DesignWarning)
        wrong = state_feedback(design_plant(scan.models[2]), "place")
    w, d = verify(wrong, FeedDrive.paper()).figures, runs["design"].figures
    assert w.load_peak_deflection > d.load_peak_deflection


@pytest.mark.slow
def test_design_stays_stable_on_100_perturbed_drives(runs):
    mc = monte_carlo(runs["design_controller"], FeedDrive.paper(), runs=100, seed=0)
    assert mc.runs == 100 and mc.stable == 100
    spread = mc.spread_of("load_peak_deflection")
    assert spread["min"] <= spread["mean"] <= spread["max"] and spread["std"] > 0
    d = mc.to_dict()
    assert set(d["design"]) == set(FIGURES) and d["runs"] == 100


def test_perturbed_drives_are_seeded_and_within_the_spread():
    base = FeedDrive.paper()
    a = perturbed_drives(base, 30, seed=3)
    b = perturbed_drives(base, 30, seed=3)
    assert [d.params for d in a] == [d.params for d in b]
    p0 = base.params
    for d in a:
        for name in ("M2", "K", "Fc", "line_voltage"):
            assert 0.8 <= getattr(d.params, name) / getattr(p0, name) <= 1.2
        assert d.params.Fs / d.params.Fc == pytest.approx(p0.Fs / p0.Fc)
    assert not math.isclose(a[0].params.K, a[1].params.K)


@pytest.mark.parametrize(
    "kwargs, word",
    [({"step_size": 0.0}, "step_size"), ({"duration": 0.02}, "duration")],
)
def test_bad_experiments_are_refused(runs, kwargs, word):
    with pytest.raises(ParameterError, match=word):
        verify(runs["design_controller"], FeedDrive.paper(), **kwargs)
