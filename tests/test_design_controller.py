"""Controller design on identified models: plant, placement, LQ, baseline, margins, bad input."""

from __future__ import annotations

import math
import warnings

import control as ct
import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from scipy import linalg

from feeddrive import PulseTransferFunction
from feeddrive.design import DesignSpec, design_plant, proportional, state_feedback
from feeddrive.design.analysis import margins
from feeddrive.design.controller import DesignWarning
from feeddrive.exceptions import ParameterError
from feeddrive.sim.sampled import CONTROLLER_INPUTS

DT = 0.004


def velocity_model(
    resonance_hz: float = 46.0, damping: float = 0.02, tau: float = 0.012, gain: float = 0.044
) -> PulseTransferFunction:
    """A velocity loop like Table 1's: a real pole and a light resonance, delay 2, T = 4 ms."""
    w = 2 * np.pi * resonance_hz
    s = np.array([-1 / tau, w * (-damping + 1j * math.sqrt(1 - damping**2))])
    z = np.exp(np.concatenate([s, s[1:].conj()]) * DT)
    a = np.real(np.poly(z))
    b = np.array([0.0, 0.0, 0.3, 0.7])
    b *= gain * a.sum() / b.sum()
    return PulseTransferFunction(a, b, 2, dt=DT)


@pytest.fixture(scope="module")
def plant():
    return design_plant(velocity_model())


def _closed_loop_step(controller, inputs, n: int = 600) -> np.ndarray:
    t = DT * np.arange(n)
    u = np.vstack([f(t) for f in inputs])
    return np.asarray(ct.forced_response(controller.closed_loop(), T=t, U=u).outputs).ravel()


# ---------------------------------------------------------------- the plant
def test_velocity_model_gains_the_position_integrator(plant):
    m = plant.model
    assert plant.ss.nstates == m.order + 1
    assert np.min(np.abs(plant.ss.poles() - 1.0)) < 1e-9
    assert plant.velocity_gain == pytest.approx(0.044, rel=1e-12)
    # the lag is A-tilde * T: for a first-order-like loop near tau plus the delay
    assert plant.lag == pytest.approx(
        DT * (np.sum(np.arange(4) * m.b) / m.b.sum() - np.sum(np.arange(4) * m.a) / m.a.sum())
    )
    # trapezoidal integration: a constant velocity ramps the position at K_g m/s per V
    y = ct.step_response(plant.ss, T=DT * np.arange(2000)).outputs.ravel()
    assert np.diff(y[-100:]) / DT == pytest.approx(0.044, rel=1e-6)


def test_position_model_gives_the_same_design_plant(plant):
    vel = plant.model
    g = vel.to_control() * ct.tf([DT / 2, DT / 2], [1.0, -1.0], DT)
    pos = PulseTransferFunction.from_control(g)
    other = design_plant(pos, "position")
    assert other.velocity_gain == pytest.approx(plant.velocity_gain, rel=1e-9)
    assert other.lag == pytest.approx(plant.lag, rel=1e-9)  # the difference's T/2 removed
    w = np.linspace(1.0, 700.0, 50)
    z = np.exp(1j * w * DT)
    assert np.allclose(other.ss(z), plant.ss(z), rtol=1e-8)


@pytest.mark.parametrize(
    "model, output, word",
    [
        (PulseTransferFunction([1.0, -1.05], [0.0, 0.1], 1, dt=DT), "velocity", "outside"),
        (PulseTransferFunction([1.0, -0.5], [0.0, 0.1], 1, dt=DT), "position", "integrator"),
        (PulseTransferFunction([1.0, -0.5], [0.0, 0.0], 1, dt=DT), "velocity", "gain"),
        (
            PulseTransferFunction(np.poly([0.5, 0.8]), [0.0, 1.0, -0.8], 1, dt=DT),
            "velocity",
            "cancelled",
        ),
    ],
)
def test_unusable_models_are_refused_with_the_cause(model, output, word):
    with pytest.raises(ParameterError, match=word):
        design_plant(model, output)


# --------------------------------------------------------- state feedback
def _loop_poles(c):
    """Poles of the model under the controller's feedback path (u = C_y y)."""
    return np.sort_complex(ct.feedback(c.plant.ss, c.feedback(), sign=1).poles())


def test_place_puts_the_poles_where_the_rule_says(plant):
    c = state_feedback(plant, "place")
    got = np.sort_complex(c.poles)
    s = np.log(got) / DT
    w_c = 2 * np.pi * c.choices["bandwidth_hz"]
    assert c.choices["bandwidth_hz"] == pytest.approx(DesignSpec().bandwidth_fraction * 46.0)
    # the resonance is kept where it is, every other pole decays at least at 0.9 w_c
    res = np.exp(2 * np.pi * 46.0 * DT * (-0.02 + 1j * math.sqrt(1 - 0.02**2)))
    assert np.min(np.abs(got - res)) < 1e-9
    others = np.abs(got - res) > 1e-6
    others &= np.abs(got - res.conjugate()) > 1e-6
    assert np.all(-s.real[others] >= 0.9 * w_c * (1 - 1e-9))
    # separation: the loop's poles are the state feedback's and the observer's
    want = np.sort_complex(np.concatenate([c.poles, c.observer_poles]))
    assert np.allclose(_loop_poles(c), want, atol=1e-6)


def test_design_follows_steps_and_ramps_on_its_model(plant):
    c = state_feedback(plant, "place")
    step = _closed_loop_step(c, [np.ones_like, np.zeros_like, np.zeros_like])
    assert step[-1] == pytest.approx(1.0, abs=1e-6)
    assert step.max() < 1.01  # the reference model: no overshoot beyond the resonance ripple
    v = 0.044
    ramp = _closed_loop_step(
        c, [lambda t: v * t, lambda t: v * np.ones_like(t), lambda t: v / DT * (t == 0)]
    )
    t = DT * np.arange(ramp.size)
    no_ff = state_feedback(plant, "place", DesignSpec(feedforward="none"))
    ramp2 = _closed_loop_step(
        no_ff, [lambda t: v * t, lambda t: v * np.ones_like(t), lambda t: v / DT * (t == 0)]
    )
    # with the feedforward the model ends on the ramp (to 0.01 um); without it the leaky
    # integral leaves the type-1 loop's constant following error
    assert np.max(np.abs(ramp[-100:] - v * t[-100:])) < 1e-8
    lag = ramp2[-100:] - v * t[-100:]
    assert np.ptp(lag) < 1e-8 and -lag[-1] > 1e-4
    pure = state_feedback(plant, "place", DesignSpec(feedforward="none", integral_time=math.inf))
    ramp3 = _closed_loop_step(
        pure, [lambda t: v * t, lambda t: v * np.ones_like(t), lambda t: v / DT * (t == 0)]
    )
    assert np.max(np.abs(ramp3[-100:] - v * t[-100:])) < 1e-8  # a pure integral: type 2


def test_lq_gain_is_the_riccati_solution_at_the_tuned_weight(plant):
    c = state_feedback(plant, "lq")
    lq = c.choices["lq"]
    A, B, C = plant.ss.A, plant.ss.B, plant.ss.C
    n = A.shape[0]
    leak = math.exp(-DT / c.choices["integral_time_s"])
    Aa = np.block([[A, np.zeros((n, 1))], [-DT * C, np.full((1, 1), leak)]])
    Ba = np.vstack([B, [[0.0]]])
    Ca = np.hstack([C, [[0.0]]])
    ei = np.zeros((1, n + 1))
    ei[0, -1] = 1.0
    Q = Ca.T @ Ca + lq["Q_integral"] * ei.T @ ei
    R = np.array([[lq["R"]]])
    P = linalg.solve_discrete_are(Aa, Ba, Q, R)
    K = np.linalg.solve(R + Ba.T @ P @ Ba, Ba.T @ P @ Aa)
    assert np.allclose(np.concatenate([c.gains["K"], [c.gains["K_I"]]]), K[0], rtol=1e-6)
    assert lq["dominant_rad_s"] == pytest.approx(2 * np.pi * c.choices["bandwidth_hz"], rel=0.05)


def test_observer_is_faster_than_the_loop_and_current(plant):
    c = state_feedback(plant, "place")
    s_obs = np.log(c.observer_poles) / DT
    s_cl = np.log(c.poles) / DT
    light = np.abs(s_obs.imag) > 1
    assert np.min(-s_obs.real[~light]) > np.min(-s_cl.real)
    A, C = plant.ss.A, plant.ss.C
    M = np.array(c.gains["observer_gain"])[:, None]
    assert np.allclose(
        np.sort_complex(np.linalg.eigvals(A - M @ C @ A)),
        np.sort_complex(c.observer_poles),
        atol=1e-6,
    )


def test_kalman_observer_is_the_steady_state_filter(plant):
    spec = DesignSpec(observer="kalman")
    with pytest.warns(DesignWarning, match="observer moves the 46.0 Hz resonance"):
        c = state_feedback(plant, "place", spec)
    A, B, C = plant.ss.A, plant.ss.B, plant.ss.C
    L, _, _ = ct.dlqe(A, B, C, spec.input_noise**2, spec.position_noise**2)
    M = np.array(c.gains["observer_gain"])[:, None]
    assert np.allclose(A @ M, L, rtol=1e-6)  # python-control's predictor gain is A M
    assert np.max(np.abs(c.observer_poles)) < 1.0


def test_a_near_integrator_is_made_exact():
    vel = velocity_model()
    g = vel.to_control() * ct.tf([DT / 2, DT / 2], [1.0, -0.9995], DT)  # a leaky "integrator"
    plant = design_plant(PulseTransferFunction.from_control(g), "position")
    assert np.min(np.abs(plant.ss.poles() - 1.0)) < 1e-9
    for method in ("place", "lq"):
        c = state_feedback(plant, method)
        assert np.max(np.abs(_loop_poles(c))) < 1.0


def test_negative_real_poles_are_real_modes():
    """ARX fits of high order put poles on the negative real axis; they are real modes."""
    vel = velocity_model()
    a = np.real(np.polymul(vel.a, [1.0, 0.6]))  # one more pole, at z = -0.6
    b = np.concatenate([vel.b, [0.0]])
    plant = design_plant(PulseTransferFunction(a, b, 2, dt=DT))
    for method in ("place", "lq"):
        c = state_feedback(plant, method)
        assert len(c.poles) == plant.ss.nstates + 1
        assert np.max(np.abs(_loop_poles(c))) < 1.0
        assert c.choices["model_resonance_hz"] == pytest.approx(46.0, rel=1e-6)


def test_controller_io_and_json(plant):
    c = state_feedback(plant, "place")
    assert tuple(c.ss.input_labels) == CONTROLLER_INPUTS and c.ss.output_labels == ["vrv"]
    d = c.to_dict()
    assert d["dt"] == DT and d["method"] == "place"
    assert {"K", "K_I", "observer_gain", "k_v", "k_a", "poles", "choices"} <= set(d)
    assert d["k_v"] == pytest.approx(1 / 0.044)


def test_moving_the_resonance_warns(plant):
    with pytest.warns(DesignWarning, match="resonance"):
        state_feedback(plant, "place", DesignSpec(resonance_damping=0.3))


@pytest.mark.parametrize(
    "kwargs, word",
    [
        ({"poles": (1.2, 0.5, 0.5, 0.5, 0.5)}, "outside the unit circle"),
        ({"damping": 0.0}, "damping"),
        ({"bandwidth_fraction": -1.0}, "bandwidth_fraction"),
        ({"feedforward": "jerk"}, "feedforward"),
        ({"observer_speed": 0.5}, "observer_speed"),
        ({"observer": "luenberger"}, "observer"),
        ({"integral_time": 0.0}, "integral_time"),
        ({"position_noise": -1.0}, "position_noise"),
    ],
)
def test_bad_design_choices_are_named(kwargs, word):
    with pytest.raises(ParameterError, match=word):
        DesignSpec(**kwargs)


def test_wrong_number_of_given_poles(plant):
    with pytest.raises(ParameterError, match="give 5 poles"):
        state_feedback(plant, "place", DesignSpec(poles=(0.5, 0.6)))


def test_given_poles_are_placed(plant):
    poles = (0.9, 0.85, 0.8, 0.7, 0.6)
    with pytest.warns(DesignWarning):  # these poles move the resonance
        c = state_feedback(plant, "place", DesignSpec(poles=poles))
    assert np.allclose(np.sort(np.abs(c.poles)), np.sort(poles), atol=1e-6)


# ---------------------------------------------------------------- baseline
def test_baseline_is_the_largest_gain_without_overshoot(plant):
    c = proportional(plant)
    kp = c.gains["Kp"]

    def overshoot(k: float) -> float:
        y = ct.step_response(ct.feedback(k * plant.ss, 1), T=DT * np.arange(1000)).outputs.ravel()
        return y.max() - y[-1]

    assert overshoot(kp) <= 1e-3 * 1.0001
    assert overshoot(1.05 * kp) > 1e-3
    assert c.gains["velocity_gain"] == pytest.approx(kp * 0.044)


# ----------------------------------------------------------------- margins
@pytest.mark.parametrize("method", ["proportional", "place", "lq"])
def test_gain_margin_is_where_the_loop_goes_unstable(plant, method):
    c = proportional(plant) if method == "proportional" else state_feedback(plant, method)
    m = margins(c)
    assert 1.5 < m.gain_margin < 1e3 and 20 < m.phase_margin < 120
    assert 1.0 < m.sensitivity_peak < 3.0
    loop = -c.feedback() * plant.ss

    def radius(k: float) -> float:
        return float(np.max(np.abs(ct.feedback(k * loop, 1).poles())))

    assert radius(0.98 * m.gain_margin) < 1.0 < radius(1.02 * m.gain_margin)


@settings(max_examples=10)
@given(
    hz=st.floats(20.0, 80.0),
    damping=st.floats(0.005, 0.08),
    tau=st.floats(0.006, 0.03),
)
def test_designs_stabilize_their_model_for_any_plausible_drive(hz, damping, tau):
    plant = design_plant(velocity_model(hz, damping, tau))
    for method in ("place", "lq"):
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", DesignWarning)
            c = state_feedback(plant, method)
        assert np.max(np.abs(_loop_poles(c))) < 1.0
        step = _closed_loop_step(c, [np.ones_like, np.zeros_like, np.zeros_like], 1500)
        assert np.mean(step[-500:]) == pytest.approx(1.0, abs=1e-4)  # the resonance may ring
