"""Digital position controllers designed mechanically from an identified model.

Two designs share one structure (Franklin, Powell & Workman, *Digital Control
of Dynamic Systems*, ch. 8): a current state observer, state feedback with
integral action on the position error, and a reference path that feeds the
planned velocity and acceleration forward and moves the state reference
with them,

    x_hat(k) = x_bar(k) + M (y(k) - C x_bar(k))            current observer
    u(k)     = u_ff(k) - K (x_hat(k) - x_ref(k)) - K_I x_I(k)
    x_bar(k+1) = A x_hat(k) + B u(k)
    x_I(k+1) = lambda x_I(k) + T (r_t(k) - y(k))          leaky integral, lambda <= 1
    x_ref = N_x r_t + M_x v_t,          u_ff = (v_t + T_sum a_t) / K_g
    r_p(k+1) = r_p(k) + T v_r(k)        the planned position

with (r_t, v_t, a_t) the trajectory followed: the planned motion (r_p, v_r,
a_r) plus the reference model's smoothing of the jumps r - r_p; K_g the
velocity loop's gain and T_sum its sum of time constants (from the model's
A-tilde). N_x is the model's state at rest at 1 m and M_x its
extra state per m/s of a steady ramp, so a planned motion (r_p, the
integral of the planned velocity) is followed with no error on the model,
while a jump of the reference (a step, which cannot be followed) is turned
into a trajectory by a critically damped reference model at the loop's
bandwidth. The integral, leaky by default (:class:`DesignSpec`), acts on the
error from that trajectory. ``method="place"`` places the closed-loop poles,
``method="lq"`` minimises a quadratic cost whose input weight is tuned to the
same bandwidth. The baseline is the paper's proportional position loop,
u = K_p (r - y), with the largest K_p whose step response on the model does
not overshoot.

Every default follows from the model (:class:`DesignSpec`), and the choices
made are recorded in the controller.
"""

from __future__ import annotations

import math
import warnings
from dataclasses import asdict, dataclass, field
from typing import Any, Literal

import control as ct
import numpy as np
from scipy import linalg

from feeddrive.design.plant import DesignPlant
from feeddrive.exceptions import ParameterError
from feeddrive.sim.sampled import CONTROLLER_INPUTS

__all__ = [
    "DesignSpec",
    "DesignWarning",
    "DigitalController",
    "proportional",
    "state_feedback",
]

Method = Literal["place", "lq"]

#: default leak of the error integral: integral_time = INTEGRAL_PERIODS / (dominant frequency)
INTEGRAL_PERIODS = 1.5


class DesignWarning(UserWarning):
    """A design that works on the model but leans on something fragile."""


@dataclass(frozen=True)
class DesignSpec:
    """The choices of a design; each has a default derived from the model.

    Attributes
    ----------
    bandwidth_fraction : float
        Closed-loop natural frequency of the dominant poles as a fraction of
        the transmission resonance (the model's least damped complex pair).
    max_bandwidth_fraction : float
        Upper bound as a fraction of the velocity loop's own speed 1/T_sum.
    damping : float
        Damping ratio of the dominant closed-loop pair.
    observer_speed : float
        Observer poles: the controller poles with their decay rate
        multiplied by this factor (frequency kept).
    resonance_damping : float or None
        Closed-loop damping of the resonance pair; None keeps it where it is
        (the design does not lean on it).
    integral_time : float or None
        Time constant of the error integral's leak [s]: x_I decays as
        exp(-t / integral_time) besides integrating, so the loop is type 2 above
        1 / integral_time and type 1 below it. A pure integral (inf) hunts on the
        SCR's small-signal dead zone and on stick-slip; None: ``INTEGRAL_PERIODS``
        / (dominant frequency), which keeps the integral's stiffness where the load acts.
    feedforward : {"acceleration", "velocity", "none"}
        Reference feedforward: planned velocity, plus acceleration, or none.
    poles : tuple of complex or None
        Closed-loop poles (z) to place instead of the derived ones.
    observer : {"place", "kalman"}
        The observer gain by pole placement (``observer_speed``), or the
        steady-state Kalman filter for white noise of ``input_noise`` [V rms]
        on V_rv and ``position_noise`` [m rms] on the measured position (the
        quantisation of a 1 um encoder by default).
    """

    bandwidth_fraction: float = 0.12
    max_bandwidth_fraction: float = 1.0
    damping: float = 0.9
    observer_speed: float = 2.0
    resonance_damping: float | None = None
    integral_time: float | None = None
    feedforward: Literal["acceleration", "velocity", "none"] = "acceleration"
    poles: tuple[complex, ...] | None = None
    observer: Literal["place", "kalman"] = "place"
    input_noise: float = 0.01
    position_noise: float = 1e-6 / math.sqrt(12)

    def __post_init__(self) -> None:
        for name in ("bandwidth_fraction", "max_bandwidth_fraction"):
            value = getattr(self, name)
            if not (math.isfinite(value) and value > 0):
                raise ParameterError(f"{name} == {value!r}, must be positive")
        if not 0 < self.damping <= 1.5:
            raise ParameterError(f"damping == {self.damping!r}, must be in (0, 1.5]")
        if self.integral_time is not None and not self.integral_time > 0:
            raise ParameterError(
                f"integral_time == {self.integral_time!r}, must be a positive time [s] or inf"
            )
        if not (math.isfinite(self.observer_speed) and self.observer_speed >= 1):
            raise ParameterError(f"observer_speed == {self.observer_speed!r}, must be >= 1")
        if self.resonance_damping is not None and not 0 < self.resonance_damping < 1:
            raise ParameterError(
                f"resonance_damping == {self.resonance_damping!r}, must be in (0, 1)"
            )
        if self.feedforward not in ("acceleration", "velocity", "none"):
            raise ParameterError(
                f"feedforward == {self.feedforward!r}, must be 'acceleration', 'velocity' or 'none'"
            )
        if self.observer not in ("place", "kalman"):
            raise ParameterError(f"observer == {self.observer!r}, must be 'place' or 'kalman'")
        for name in ("input_noise", "position_noise"):
            value = getattr(self, name)
            if not (math.isfinite(value) and value > 0):
                raise ParameterError(f"{name} == {value!r}, must be a positive rms value")
        if self.poles is not None:
            z = np.asarray(self.poles, dtype=complex)
            if np.any(np.abs(z) >= 1.0):
                raise ParameterError(
                    f"requested poles {np.round(z[np.abs(z) >= 1], 6).tolist()} are on or outside "
                    "the unit circle: the loop would be unstable"
                )


@dataclass(frozen=True)
class DigitalController:
    """A digital position controller and how it was designed.

    Attributes
    ----------
    ss : control.StateSpace
        Discrete, ``dt`` = the model's; inputs ``x_r`` [m], ``v_r`` [m/s],
        ``a_r`` [m/s^2], ``x_p`` [m]; output ``vrv`` [V].
    method : str
        ``"place"``, ``"lq"`` or ``"proportional"``.
    plant : DesignPlant
        The design model.
    gains : dict
        The named gains (lists for vectors), as designed.
    poles : ndarray
        Closed-loop poles of the state feedback on the model (z).
    observer_poles : ndarray
        Poles of the observer's error (z); empty without an observer.
    choices : dict
        Every design choice, derived or given.
    reference_states : int
        How many of the last states only the reference inputs drive.
    """

    ss: ct.StateSpace
    method: str
    plant: DesignPlant
    gains: dict[str, Any]
    poles: np.ndarray
    observer_poles: np.ndarray = field(default_factory=lambda: np.zeros(0, complex))
    choices: dict[str, Any] = field(default_factory=dict)
    reference_states: int = 0

    @property
    def dt(self) -> float:
        """Sampling interval [s]."""
        return float(self.ss.dt)

    def feedback(self) -> ct.StateSpace:
        """The controller from measured position to V_rv: reference inputs dropped, and with
        them the last ``reference_states`` states, which only the reference drives."""
        n = self.ss.nstates - self.reference_states
        j = CONTROLLER_INPUTS.index("x_p")
        A, B, C, D = ct.ssdata(self.ss)
        return ct.ss(A[:n, :n], B[:n, [j]], C[:, :n], D[:, [j]], self.dt)

    def closed_loop(self) -> ct.StateSpace:
        """The model under this controller: inputs of the controller's reference, output x_p."""
        plant = self.plant.ss
        return ct.interconnect(
            [plant, self.ss],
            inplist=list(CONTROLLER_INPUTS[:3]),
            outlist=["x_p"],
            connections=[["plant.vrv", "controller.vrv"], ["controller.x_p", "plant.x_p"]],
            check_unused=False,
        )

    def to_dict(self) -> dict[str, Any]:
        """JSON-ready: ``dt``, ``method``, the gains, poles as [re, im], the choices."""

        def roots(z: np.ndarray) -> list[list[float]]:
            return [[float(v.real), float(v.imag)] for v in np.asarray(z, dtype=complex)]

        return {
            "dt": self.dt,
            "method": self.method,
            **_plain(self.gains),
            "poles": roots(self.poles),
            "observer_poles": roots(self.observer_poles),
            "choices": _plain(self.choices),
        }


def _plain(value: Any) -> Any:
    """``value`` with numpy scalars and arrays made plain Python, inf and nan None (for JSON)."""
    if isinstance(value, dict):
        return {k: _plain(v) for k, v in value.items()}
    if isinstance(value, list | tuple | np.ndarray):
        return [_plain(v) for v in value]
    if isinstance(value, np.generic):
        value = value.item()
    if isinstance(value, float) and not math.isfinite(value):
        return None
    return value


def _named(ss: ct.StateSpace, dt: float) -> ct.StateSpace:
    return ct.ss(
        ss.A, ss.B, ss.C, ss.D, dt, inputs=list(CONTROLLER_INPUTS), outputs="vrv", name="controller"
    )


# ------------------------------------------------------------------ baseline
def _overshoot(step: np.ndarray) -> float:
    final = step[-1]
    return float(max(0.0, step.max() - final) / abs(final)) if final else math.inf


def proportional(
    plant: DesignPlant, *, gain: float | None = None, overshoot: float = 0.0
) -> DigitalController:
    """The paper's proportional position loop, u = K_p (r - y) [V per m].

    Parameters
    ----------
    plant : DesignPlant
    gain : float, optional
        K_p [V/m]; default: the largest whose closed-loop step on the model
        overshoots by no more than ``overshoot`` (a fraction; 0: none, to
        1e-3), found by bisection.
    """
    dt = plant.dt
    g = plant.ss
    n = int(round(4.0 / dt))

    def step_overshoot(kp: float) -> float:
        loop = ct.feedback(kp * g, 1)
        if np.any(np.abs(loop.poles()) >= 1.0):
            return math.inf
        return _overshoot(np.asarray(ct.step_response(loop, T=np.arange(n) * dt).outputs).ravel())

    chosen = "given"
    if gain is None:
        tol = max(overshoot, 1e-3)
        lo, hi = 0.0, 1.0 / (plant.velocity_gain * dt)  # a loop gain of 1 per sample: too much
        if step_overshoot(hi) <= tol:
            raise ParameterError("no proportional gain overshoots on this model: check the model")
        for _ in range(60):
            mid = 0.5 * (lo + hi)
            lo, hi = (mid, hi) if step_overshoot(mid) <= tol else (lo, mid)
        gain, chosen = lo, f"largest with overshoot <= {tol:g} on the model"
    if not (math.isfinite(gain) and gain > 0):
        raise ParameterError(f"gain == {gain!r}, must be a positive number of V/m")
    D = np.array([[gain, 0.0, 0.0, -gain]])
    ss = _named(ct.ss(np.zeros((0, 0)), np.zeros((0, 4)), np.zeros((1, 0)), D, dt), dt)
    poles = ct.feedback(gain * g, 1).poles()
    return DigitalController(
        ss,
        "proportional",
        plant,
        {"Kp": float(gain), "velocity_gain": float(gain * plant.velocity_gain)},
        np.asarray(poles, dtype=complex),
        choices={"gain": chosen},
    )


# ------------------------------------------------------------ state feedback
def _s_plane(z: np.ndarray, dt: float) -> np.ndarray:
    """Poles z as s = ln(z)/T [1/s]; a real z is a real mode, a negative one (which ln
    would put at the Nyquist frequency) by its decay rate ln|z|/T alone."""
    z = np.asarray(z, dtype=complex)
    real = np.abs(z.imag) <= 1e-12 * np.maximum(np.abs(z), 1.0)
    with np.errstate(divide="ignore"):
        return np.where(real, np.log(np.abs(z)) + 0j, np.log(z)) / dt


def _model_modes(plant: DesignPlant) -> np.ndarray:
    """The design model's poles as s [1/s] (:func:`_s_plane`), integrator (s = 0) included."""
    return _s_plane(np.linalg.eigvals(plant.ss.A), plant.dt)


#: a complex mode with less damping than this is lightly damped (a resonance)
LIGHT_DAMPING = 0.1
#: a pole within this fraction of a mode's natural frequency is that mode
SAME_MODE = 0.1


def _lightly_damped(s: np.ndarray) -> np.ndarray:
    """Which of the modes s [1/s] are complex with damping below :data:`LIGHT_DAMPING`."""
    return (np.abs(s.imag) > 1e-9) & (-s.real < LIGHT_DAMPING * np.abs(s))


def _kept_resonances(s: np.ndarray, plant: DesignPlant) -> np.ndarray:
    """Which of the poles s [1/s] are (within :data:`SAME_MODE`) a lightly damped model mode."""
    modes = _model_modes(plant)
    light = modes[_lightly_damped(modes)]
    return np.array([np.any(np.abs(light - si) < SAME_MODE * np.abs(light)) for si in s], bool)


def _target_poles(plant: DesignPlant, spec: DesignSpec) -> tuple[np.ndarray, dict[str, Any]]:
    """Closed-loop poles (z) for the plant augmented with the error integral."""
    dt = plant.dt
    s = _model_modes(plant)
    wn, zeta = np.abs(s), np.where(np.abs(s) > 0, -s.real / np.maximum(np.abs(s), 1e-300), 1.0)
    complex_pairs = np.abs(s.imag) > 1e-9
    choices: dict[str, Any] = {}
    if np.any(complex_pairs):
        k = np.flatnonzero(complex_pairs)[np.argmin(zeta[complex_pairs])]
        w_res, z_res = float(wn[k]), float(zeta[k])
        choices["model_resonance_hz"] = w_res / (2 * np.pi)
        choices["model_resonance_damping"] = z_res
    else:
        w_res, z_res = math.nan, math.nan
    w_limit = spec.max_bandwidth_fraction / max(plant.lag, dt)
    w_c = spec.bandwidth_fraction * w_res if math.isfinite(w_res) else w_limit
    w_c = min(w_c, w_limit)
    choices["bandwidth_hz"] = w_c / (2 * np.pi)
    choices["damping"] = spec.damping
    out = []
    for si, wi, zi in zip(s, wn, zeta, strict=True):
        if wi < 1e-6:  # the position integrator and the error integral: the dominant pair
            continue
        if abs(si.imag) > 1e-9:
            if si.imag < 0:
                continue
            if spec.resonance_damping is not None and zi < spec.resonance_damping:
                zi = spec.resonance_damping
            pair = -zi * wi + 1j * wi * math.sqrt(max(0.0, 1 - zi**2))
            out += [pair, pair.conjugate()]
        else:
            out.append(complex(min(si.real, -w_c)))  # no slower than the dominant poles
    zd = spec.damping
    if zd < 1:
        pair = w_c * (-zd + 1j * math.sqrt(1 - zd**2))
        out += [pair, pair.conjugate()]
    else:
        out += [
            complex(-w_c * (zd - math.sqrt(zd**2 - 1))),
            complex(-w_c * (zd + math.sqrt(zd**2 - 1))),
        ]
    return np.exp(np.array(out) * dt), choices


def _augmented(plant: DesignPlant, leak: float) -> tuple[np.ndarray, np.ndarray]:
    """The plant with the (leaky) integral of the position error as its last state."""
    A, B, C = plant.ss.A, plant.ss.B, plant.ss.C
    n = A.shape[0]
    Aa = np.block([[A, np.zeros((n, 1))], [-plant.dt * C, np.full((1, 1), leak)]])
    return Aa, np.vstack([B, np.zeros((1, 1))])


def _acker(
    A: np.ndarray, B: np.ndarray, poles: np.ndarray, what: str, lacks: str = "controllable"
) -> np.ndarray:
    """Single-input pole placement, checked: the gain row K with eig(A - B K) = poles.
    ``lacks`` names the property a rank-deficient (A, B) lacks in the error."""
    if np.linalg.matrix_rank(ct.ctrb(A, B)) < A.shape[0]:
        raise ParameterError(f"{what}: the realization is not {lacks}")
    K = np.atleast_2d(np.real(ct.acker(A, B, poles)))
    got = np.sort_complex(np.linalg.eigvals(A - B @ K))
    want = np.sort_complex(np.asarray(poles, dtype=complex))
    if np.max(np.abs(got - want)) > 1e-4:
        raise ParameterError(
            f"{what}: pole placement is ill-conditioned (placed {got}, not {want})"
        )
    return K


def _dominant_frequency(poles: np.ndarray, plant: DesignPlant) -> float:
    """|s| of the slowest closed-loop pole that is not a kept lightly damped model mode [rad/s]."""
    s = _s_plane(poles, plant.dt)
    keep = s[~_kept_resonances(s, plant)]
    return float(np.min(np.abs(keep))) if keep.size else math.inf


def _dlqr(A: np.ndarray, B: np.ndarray, Q: np.ndarray, R: np.ndarray) -> np.ndarray | None:
    """The discrete LQ gain K = (R + B'PB)^-1 B'PA, P from the Riccati equation; None when
    it cannot be solved. Balancing, scipy's default, fails on some lightly damped plants:
    then it is solved unbalanced."""
    for balanced in (True, False):
        try:
            P = linalg.solve_discrete_are(A, B, Q, R, balanced=balanced)
        except (ValueError, np.linalg.LinAlgError):
            continue
        return np.linalg.solve(R + B.T @ P @ B, B.T @ P @ A)
    return None


def _lq_gain(
    Aa: np.ndarray, Ba: np.ndarray, plant: DesignPlant, w_c: float
) -> tuple[np.ndarray, dict[str, Any]]:
    """Discrete LQ on position error and its integral; the input weight tuned to ``w_c``.

    Q = Ca' Ca + (2 w_c)^2 e_I' e_I (position error [m] and its integral [m s];
    the integral's weight puts the cheap-control limit of the integral mode
    at twice the target, so the target is reached), R = rho
    [m^2/V^2]; rho is found by bisection (in log) so that the dominant
    closed-loop pole (the slowest one that is not a kept, lightly damped
    model mode) has natural frequency ``w_c``.
    """
    n = Aa.shape[0]
    Ca = np.zeros((1, n))
    Ca[0, :-1] = plant.ss.C
    ei = np.zeros((1, n))
    ei[0, -1] = 1.0
    Q = Ca.T @ Ca + (2 * w_c) ** 2 * (ei.T @ ei)

    def solve(log_rho: float) -> tuple[np.ndarray | None, float]:
        R = np.array([[math.exp(log_rho)]])
        K = _dlqr(Aa, Ba, Q, R)
        if K is None:
            return None, math.inf
        return K, _dominant_frequency(np.linalg.eigvals(Aa - Ba @ K), plant)

    lo, hi = -50.0, 10.0  # log rho; a smaller rho is a faster loop
    for _ in range(60):
        mid = 0.5 * (lo + hi)
        lo, hi = (mid, hi) if solve(mid)[1] > w_c else (lo, mid)
    K, w = solve(lo)
    if K is None or not abs(w - w_c) < 0.05 * w_c:
        raise ParameterError(
            f"LQ: no input weight gives a dominant frequency of {w_c:.3g} rad/s (reached {w:.3g})"
        )
    return K, {"Q_integral": (2 * w_c) ** 2, "R": math.exp(lo), "dominant_rad_s": w}


def _observer_poles(plant: DesignPlant, w_c: float, speed: float) -> np.ndarray:
    """Observer poles (z): each model mode no slower than ``w_c``, its decay rate times ``speed``.

    The position integrator (s = 0) becomes -speed w_c; complex modes keep their frequency;
    a lightly damped mode (damping < 0.1) is left where it is: the observer does not
    estimate it from the measurement, so no gain at the resonance relies on its frequency.
    """
    s = _model_modes(plant)
    light = _lightly_damped(s)
    decay = np.where(np.abs(s.imag) > 1e-9, s.real, np.minimum(s.real, -w_c))
    decay = np.where(light, decay, speed * decay)
    return np.exp((decay + 1j * s.imag) * plant.dt)


def _kalman_gain(plant: DesignPlant, input_noise: float, position_noise: float) -> np.ndarray:
    """The steady-state Kalman filter's measurement-update gain M (current estimator).

    Process noise enters with the input (covariance B B' input_noise^2), the
    measurement noise is position_noise^2; P is the a-priori covariance of the
    filter Riccati equation and M = P C' (C P C' + R)^-1.
    """
    A, B, C = plant.ss.A, plant.ss.B, plant.ss.C
    Qn = (B @ B.T) * input_noise**2
    Rn = np.array([[position_noise**2]])
    for balanced in (True, False):
        try:
            P = linalg.solve_discrete_are(A.T, C.T, Qn, Rn, balanced=balanced)
        except (ValueError, np.linalg.LinAlgError):
            continue
        return P @ C.T / (C @ P @ C.T + Rn).item()
    raise ParameterError("Kalman observer: the filter Riccati equation has no solution")


def _warn_slow_observer(observer: np.ndarray, loop: np.ndarray, plant: DesignPlant) -> None:
    """Warn when the observer's slowest well-damped pole decays slower than the loop's
    dominant poles (those that are not kept, lightly damped model modes)."""
    s_o = _s_plane(observer, plant.dt)
    s_l = _s_plane(loop, plant.dt)
    kept = _kept_resonances(s_l, plant)
    damped = ~_lightly_damped(s_o)
    if not (np.any(damped) and np.any(~kept)):
        return
    slowest, dominant = np.min(-s_o.real[damped]), np.min(-s_l.real[~kept])
    if slowest < dominant:
        warnings.warn(
            f"the Kalman observer (slowest decay {slowest:.3g} 1/s) is slower than the loop's "
            f"dominant poles ({dominant:.3g} 1/s): raise input_noise",
            DesignWarning,
            stacklevel=4,
        )


def _reference_states(plant: DesignPlant) -> tuple[np.ndarray, np.ndarray]:
    """N_x (the rest state at x_p = 1 m) and M_x (the extra state per m/s of a steady ramp)."""
    A, B, C = plant.ss.A, plant.ss.B, plant.ss.C
    n = A.shape[0]
    eye = np.eye(n)
    lhs = np.block([[A - eye, B], [C, np.zeros((1, 1))]])
    sol = np.linalg.lstsq(lhs, np.concatenate([np.zeros(n), [1.0]]), rcond=None)[0]
    Nx = sol[:n]
    rhs = np.concatenate([Nx * plant.dt - B[:, 0] / plant.velocity_gain, [0.0]])
    Mx, *_ = np.linalg.lstsq(np.vstack([A - eye, C]), rhs, rcond=None)
    residual = np.linalg.norm(np.vstack([A - eye, C]) @ Mx - rhs) / max(np.linalg.norm(rhs), 1e-300)
    if residual > 1e-6:
        raise ParameterError(f"no steady ramp state for this model (residual {residual:.2g})")
    return Nx, Mx


def _reference_model(w: float, dt: float) -> tuple[np.ndarray, np.ndarray]:
    """A critically damped second-order filter at ``w`` [rad/s], zero-order-hold discretized:
    state (position, velocity), input the position to reach."""
    model = ct.ss([[0.0, 1.0], [-(w**2), -2.0 * w]], [[0.0], [w**2]], np.eye(2), 0.0)
    d = ct.c2d(model, dt, "zoh")
    return np.asarray(d.A), np.asarray(d.B)


def _assemble(
    plant: DesignPlant,
    K: np.ndarray,
    K_I: float,
    leak: float,
    M: np.ndarray,
    Nx: np.ndarray,
    Mx: np.ndarray,
    kv: float,
    ka: float,
    w_m: float,
) -> ct.StateSpace:
    """The controller as one state-space system.

    State [x_bar (n), x_I, r_p, m_x, m_v], inputs [r, v_r, a_r, y]: the
    observer's prediction, the (leaky) error integral, the planned position,
    and the reference model that turns the jumps of r (r - r_p) into a
    trajectory at ``w_m`` [rad/s]. The trajectory followed is r_t = r_p + m_x,
    v_t = v_r + m_v, a_t = a_r + w_m^2 (r - r_p - m_x) - 2 w_m m_v.
    """
    A, B, C, dt = plant.ss.A, plant.ss.B, plant.ss.C, plant.dt
    n = A.shape[0]
    N = n + 4
    ix, ip, im = n, n + 1, n + 2  # x_I, r_p, m_x (m_v = im + 1)

    def row(state: dict[int, float], inp: dict[int, float]) -> tuple[np.ndarray, np.ndarray]:
        a, b = np.zeros((1, N)), np.zeros((1, 4))
        for j, v in state.items():
            a[0, j] = v
        for j, v in inp.items():
            b[0, j] = v
        return a, b

    w2 = w_m**2
    r_t = row({ip: 1.0, im: 1.0}, {})
    v_t = row({im + 1: 1.0}, {1: 1.0})
    a_t = row({ip: -w2, im: -w2, im + 1: -2.0 * w_m}, {0: w2, 2: 1.0})
    xh_s = np.hstack([np.eye(n) - M @ C, np.zeros((n, 4))])  # x_hat = xh_s state + xh_i input
    xh_i = np.hstack([np.zeros((n, 3)), M])
    k_r, k_v = (K @ Nx).item(), (K @ Mx).item() + kv
    Cu = k_r * r_t[0] + k_v * v_t[0] + ka * a_t[0] - K @ xh_s
    Cu[0, ix] -= K_I
    Du = k_r * r_t[1] + k_v * v_t[1] + ka * a_t[1] - K @ xh_i

    Phi, Gam = _reference_model(w_m, dt)
    Ac, Bc = np.zeros((N, N)), np.zeros((N, 4))
    Ac[:n], Bc[:n] = A @ xh_s + B @ Cu, A @ xh_i + B @ Du
    Ac[ix], Bc[ix] = dt * r_t[0][0], dt * r_t[1][0]
    Ac[ix, ix] += leak
    Bc[ix, 3] -= dt
    Ac[ip, ip], Bc[ip, 1] = 1.0, dt
    Ac[im : im + 2, im : im + 2] = Phi
    Ac[im : im + 2, ip] = -Gam[:, 0]
    Bc[im : im + 2, 0] = Gam[:, 0]
    return _named(ct.ss(Ac, Bc, Cu, Du, dt), dt)


def state_feedback(
    plant: DesignPlant, method: Method = "place", spec: DesignSpec | None = None
) -> DigitalController:
    """Observer-based state feedback with integral action and reference feedforward.

    Parameters
    ----------
    plant : DesignPlant
        The design model (:func:`feeddrive.design.design_plant`).
    method : {"place", "lq"}
        Discrete pole placement or discrete LQ.
    spec : DesignSpec, optional
        Design choices (defaults derived from the model).

    Raises
    ------
    ParameterError
        If the realization is not controllable or observable, or the
        requested poles are outside the unit circle.

    Warns
    -----
    DesignWarning
        When the closed loop moves a lightly damped resonance (the design then
        leans on the model's resonance frequency).
    """
    if method not in ("place", "lq"):
        raise ParameterError(f"method == {method!r}, must be 'place' or 'lq'")
    spec = spec or DesignSpec()
    dt = plant.dt
    A, C = plant.ss.A, plant.ss.C
    n = A.shape[0]
    targets, choices = _target_poles(plant, spec)
    if len(targets) != n + 1:  # every model mode maps to one target: a bug if not
        raise ParameterError(f"{len(targets)} target poles for a plant of order {n} + 1")
    if spec.poles is not None:
        if len(spec.poles) != n + 1:
            raise ParameterError(f"give {n + 1} poles (plant order {n} plus the integral)")
        targets, choices["poles"] = np.asarray(spec.poles, dtype=complex), "given"
    w_c = 2 * np.pi * choices["bandwidth_hz"]
    t_i = INTEGRAL_PERIODS / w_c if spec.integral_time is None else spec.integral_time
    choices["integral_time_s"] = t_i
    leak = math.exp(-dt / t_i)
    Aa, Ba = _augmented(plant, leak)
    if method == "place":
        Ka = _acker(Aa, Ba, targets, "state feedback")
    else:
        Ka, lq = _lq_gain(Aa, Ba, plant, w_c)
        choices["lq"] = lq
    poles = np.linalg.eigvals(Aa - Ba @ Ka)
    K, K_I = Ka[:, :n], float(Ka[0, n])

    if spec.observer == "place":
        obs = _observer_poles(plant, w_c, spec.observer_speed)
        # current observer: eig(A - M C A), by duality
        Mt = _acker(A.T, (C @ A).T, obs, "observer", "observable from the position").T
    else:
        Mt = _kalman_gain(plant, spec.input_noise, spec.position_noise)
        obs = np.linalg.eigvals(A - Mt @ C @ A)
        _warn_slow_observer(obs, poles, plant)
        _warn_resonance(plant, obs, choices, "observer")
    Nx, Mx = _reference_states(plant)
    kv = 0.0 if spec.feedforward == "none" else 1.0 / plant.velocity_gain
    ka = plant.lag / plant.velocity_gain if spec.feedforward == "acceleration" else 0.0

    ss = _assemble(plant, K, K_I, leak, Mt, Nx, Mx, kv, ka, w_c)
    choices["reference_model_rad_s"] = w_c

    choices.update({k: v for k, v in asdict(spec).items() if k != "poles"})
    _warn_resonance(plant, poles, choices)
    gains = {
        "K": K[0].tolist(),
        "K_I": K_I,
        "observer_gain": Mt[:, 0].tolist(),
        "N_x": Nx.tolist(),
        "M_x": Mx.tolist(),
        "k_v": kv,
        "k_a": ka,
    }
    return DigitalController(ss, method, plant, gains, poles, obs, choices, reference_states=3)


def _warn_resonance(
    plant: DesignPlant, poles: np.ndarray, choices: dict[str, Any], what: str = "design"
) -> None:
    """Warn when a lightly damped open-loop mode (damping < 0.1) is moved by more than 10 %
    (of its frequency) by the state feedback (``what="design"``) or the observer."""
    s_open = _model_modes(plant)
    s_closed = _s_plane(poles, plant.dt)
    for s in s_open[_lightly_damped(s_open) & (s_open.imag > 0)]:
        zeta = -s.real / abs(s)
        moved = np.min(np.abs(s_closed - s)) / abs(s)
        if moved > SAME_MODE:
            choices[f"{what}_leans_on_resonance"] = True
            warnings.warn(
                f"the {what} moves the {abs(s) / (2 * np.pi):.1f} Hz resonance (damping "
                f"{zeta:.3f}) by {100 * moved:.0f} % of its frequency: it relies on the model's "
                "resonance being right",
                DesignWarning,
                stacklevel=3,
            )
