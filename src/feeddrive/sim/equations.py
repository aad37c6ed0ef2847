"""The drive's equations as compiled functions shared by the integrator and its reference.

A hybrid system: seven continuous states and a discrete mode.

States ``x`` (SI): armature current i [A], motor angle theta [rad], motor speed
omega [rad/s], slide position x_p [m], slide velocity v_p [m/s], and the lag
and lead compensator states z1, z2 [V].

Mode ``mode`` (integers): conducting (0/1), bank (+1 positive, -1 negative
converter), pair (+1: output +v_line, -1: output -v_line), armed (gate pulse on
for the rest of the half-cycle), fired (this half-cycle's pulse given),
friction (0 stuck, +1/-1 slipping in that direction, 2 no friction), half
(index k of the line half-cycle: line angle in [k pi, (k + 1) pi)).

Inputs are piecewise linear: on the current segment input j is
``u0[j] + u1[j] * t`` (j = 0: V_rv [V], 1: F_L [N], 2: x_r [m]). The
parameters ``p`` (in ``PARAM_INDEX`` order), options ``opts`` and input
coefficients are tuples: passed by value, they cost the compiled loop no
reference counting (arrays made the right-hand side 3 times slower).

Events follow one convention: event j happens when ``g[j]`` goes from > 0
to <= 0. The event functions of events that cannot happen in the current mode
are NaN, so an event that a mode change has just made possible never counts
as a crossing at that instant.
"""

from __future__ import annotations

import math

import numba as nb
import numpy as np

from feeddrive.sim.params import PARAM_INDEX

_P = {name: i for i, name in enumerate(PARAM_INDEX)}

P_VLINE = _P["line_voltage"]
P_FLINE = _P["line_frequency"]
P_VREF = _P["v_ref"]
P_AMIN = _P["alpha_min"]
P_AMAX = _P["alpha_max"]
P_DB = _P["bank_deadband"]
P_ILIM = _P["current_limit"]
P_ILIMG = _P["current_limit_gain"]
P_R = _P["R"]
P_LA = _P["La"]
P_KT = _P["Kt"]
P_KB = _P["Kb"]
P_LEAD = _P["lead"]
P_M1 = _P["M1"]
P_M2 = _P["M2"]
P_K = _P["K"]
P_C1 = _P["c1"]
P_C2 = _P["c2"]
P_FC = _P["Fc"]
P_FS = _P["Fs"]
P_KTAC = _P["Ktac"]
P_KV = _P["Kv"]
P_TAU1 = _P["tau1"]
P_TAU2 = _P["tau2"]
P_TAU3 = _P["tau3"]
P_TAU4 = _P["tau4"]
P_KE = _P["Ke"]
P_KC = _P["Kc"]

# options: line phase at t = 0 [rad], ideal amplifier (0/1), position loop closed (0/1),
# circulating-current converter (0/1: the fired pair conducts both ways, no extinction)
O_PHASE, O_IDEAL, O_CLOSED, O_CCM = 0, 1, 2, 3

X_I, X_TH, X_W, X_XP, X_VP, X_Z1, X_Z2 = range(7)
N_STATES = 7

M_COND, M_BANK, M_PAIR, M_ARMED, M_FIRED, M_FRIC, M_HALF = range(7)
N_MODES = 7
FRIC_STUCK, FRIC_FREE = 0, 2

EV_FIRE, EV_EXTINCT, EV_TURNON, EV_STOP, EV_BREAKAWAY = range(5)
N_EVENTS = 5

_jit = nb.njit(cache=True, nogil=True, error_model="numpy", inline="always")


@_jit
def reference_voltage(
    t: float, x: np.ndarray, p: tuple, opts: tuple, u0: tuple, u1: tuple
) -> float:
    """Velocity reference V_rv [V] in force: the input, plus the position loop when closed."""
    vrv = u0[0] + u1[0] * t
    if opts[O_CLOSED] != 0.0:
        xr = u0[2] + u1[2] * t
        vrv += p[P_KC] * p[P_KE] * (xr - x[X_XP])
    return vrv


@_jit
def velocity_error_and_lag(
    t: float, x: np.ndarray, p: tuple, opts: tuple, u0: tuple, u1: tuple
) -> tuple[float, float]:
    """Velocity-loop error e = V_rv - Ktac omega [V] and the lag stage's output [V]."""
    e = reference_voltage(t, x, p, opts, u0, u1) - p[P_KTAC] * x[X_W]
    r1 = p[P_TAU1] / p[P_TAU2]
    return e, r1 * e + (1.0 - r1) * x[X_Z1]


@_jit
def control_voltage(t: float, x: np.ndarray, p: tuple, opts: tuple, u0: tuple, u1: tuple) -> float:
    """SCR control voltage V_c [V]: compensator output with current-limit foldback."""
    lag = velocity_error_and_lag(t, x, p, opts, u0, u1)[1]
    r3 = p[P_TAU3] / p[P_TAU4]
    lead = r3 * lag + (1.0 - r3) * x[X_Z2]
    vc = p[P_KV] * lead
    i = x[X_I]
    if i > p[P_ILIM]:
        vc -= p[P_ILIMG] * (i - p[P_ILIM])
    elif i < -p[P_ILIM]:
        vc -= p[P_ILIMG] * (i + p[P_ILIM])
    return vc


@_jit
def line_voltage(t: float, p: tuple, opts: tuple) -> float:
    """Instantaneous line voltage [V]."""
    return p[P_VLINE] * math.sin(2.0 * math.pi * p[P_FLINE] * t + opts[O_PHASE])


@_jit
def firing_level(vc: float, bank: int, p: tuple) -> float:
    """cos(alpha) commanded for ``bank``: bank * V_c / v_ref clamped to the firing-angle limits."""
    c = bank * vc / p[P_VREF]
    hi = math.cos(p[P_AMIN])
    lo = math.cos(p[P_AMAX])
    return min(max(c, lo), hi)


@_jit
def timing_cosine(t: float, mode: np.ndarray, p: tuple, opts: tuple) -> float:
    """The cosine timing wave cos(psi), psi the angle since the start of the half-cycle."""
    theta = 2.0 * math.pi * p[P_FLINE] * t + opts[O_PHASE]
    return math.cos(theta - mode[M_HALF] * math.pi)


@_jit
def armature_voltage(
    t: float,
    x: np.ndarray,
    mode: np.ndarray,
    p: tuple,
    opts: tuple,
    u0: tuple,
    u1: tuple,
) -> float:
    """Armature terminal voltage [V]: bridge output while conducting, else the back emf."""
    if opts[O_IDEAL] != 0.0:
        return p[P_VLINE] * 2.0 / math.pi / p[P_VREF] * control_voltage(t, x, p, opts, u0, u1)
    if mode[M_COND] == 1:
        return mode[M_PAIR] * line_voltage(t, p, opts)
    return p[P_KB] * x[X_W]


@_jit
def spring_force(x: np.ndarray, p: tuple) -> float:
    """Axial force of the screw on the slide [N]."""
    return p[P_K] * (p[P_LEAD] / (2.0 * math.pi) * x[X_TH] - x[X_XP])


@_jit
def rhs(
    t: float,
    x: np.ndarray,
    mode: np.ndarray,
    p: tuple,
    opts: tuple,
    u0: tuple,
    u1: tuple,
    dx: np.ndarray,
) -> None:
    """Time derivative of the state in the current mode, written into ``dx``."""
    alpha_r = p[P_LEAD] / (2.0 * math.pi)
    e, lag = velocity_error_and_lag(t, x, p, opts, u0, u1)
    dx[X_Z1] = (e - x[X_Z1]) / p[P_TAU2]
    dx[X_Z2] = (lag - x[X_Z2]) / p[P_TAU4]
    if opts[O_IDEAL] != 0.0 or mode[M_COND] == 1:
        va = armature_voltage(t, x, mode, p, opts, u0, u1)
        dx[X_I] = (va - p[P_R] * x[X_I] - p[P_KB] * x[X_W]) / p[P_LA]
    else:
        dx[X_I] = 0.0
    fspring = spring_force(x, p)
    # M1 x1'' = Kt i / alpha_r - c1 x1' - F_spring with x1 = alpha_r theta
    dx[X_TH] = x[X_W]
    dx[X_W] = (p[P_KT] * x[X_I] / alpha_r - p[P_C1] * alpha_r * x[X_W] - fspring) / (
        p[P_M1] * alpha_r
    )
    fric = mode[M_FRIC]
    if fric == FRIC_STUCK:
        dx[X_XP] = 0.0
        dx[X_VP] = 0.0
    else:
        ff = 0.0 if fric == FRIC_FREE else p[P_FC] * fric
        fl = u0[1] + u1[1] * t
        dx[X_XP] = x[X_VP]
        dx[X_VP] = (fspring - p[P_C2] * x[X_VP] - ff + fl) / p[P_M2]


@_jit
def slide_net_force(t: float, x: np.ndarray, p: tuple, u0: tuple, u1: tuple) -> float:
    """Force on a slide at rest, friction excluded [N]."""
    return spring_force(x, p) + u0[1] + u1[1] * t


@_jit
def events(
    t: float,
    x: np.ndarray,
    mode: np.ndarray,
    p: tuple,
    opts: tuple,
    u0: tuple,
    u1: tuple,
    g: np.ndarray,
) -> None:
    """Event functions of the current mode into ``g`` (event: g falls to <= 0; NaN: inactive)."""
    for j in range(N_EVENTS):
        g[j] = np.nan
    if opts[O_IDEAL] == 0.0:
        ccm = opts[O_CCM] != 0.0
        vc = control_voltage(t, x, p, opts, u0, u1)
        if mode[M_FIRED] == 0:
            if mode[M_COND] == 1 or ccm:  # a circulating-current converter keeps bank 1
                g[EV_FIRE] = timing_cosine(t, mode, p, opts) - firing_level(vc, mode[M_BANK], p)
            else:
                bank = 1 if vc >= 0.0 else -1
                g[EV_FIRE] = max(
                    timing_cosine(t, mode, p, opts) - firing_level(vc, bank, p),
                    (p[P_DB] - abs(vc)) / p[P_VREF],
                )
        if ccm:
            pass  # current flows both ways: no extinction, no turn-on
        elif mode[M_COND] == 1:
            g[EV_EXTINCT] = mode[M_BANK] * x[X_I]
        elif mode[M_ARMED] == 1:
            g[EV_TURNON] = -mode[M_BANK] * (
                mode[M_PAIR] * line_voltage(t, p, opts) - p[P_KB] * x[X_W]
            )
    fric = mode[M_FRIC]
    if fric == FRIC_STUCK:
        g[EV_BREAKAWAY] = p[P_FS] - abs(slide_net_force(t, x, p, u0, u1))
    elif fric != FRIC_FREE:
        g[EV_STOP] = fric * x[X_VP]


@_jit
def half_cycle_end(mode: np.ndarray, p: tuple, opts: tuple) -> float:
    """Time [s] at which the current line half-cycle ends."""
    return ((mode[M_HALF] + 1) * math.pi - opts[O_PHASE]) / (2.0 * math.pi * p[P_FLINE])


@_jit
def start_half_cycle(mode: np.ndarray) -> None:
    """A new line half-cycle: the gate pulse ends, the next firing is free."""
    mode[M_HALF] += 1
    mode[M_FIRED] = 0
    mode[M_ARMED] = 0


@_jit
def forward_biased(t: float, x: np.ndarray, mode: np.ndarray, p: tuple, opts: tuple) -> bool:
    """True where the armed pair's voltage would drive current in its bank's direction."""
    v = mode[M_PAIR] * line_voltage(t, p, opts) - p[P_KB] * x[X_W]
    return mode[M_BANK] * v > 0.0


@_jit
def apply_event(
    ev: int,
    t: float,
    x: np.ndarray,
    mode: np.ndarray,
    p: tuple,
    opts: tuple,
    u0: tuple,
    u1: tuple,
) -> None:
    """Change the mode (and clip the state) for event ``ev`` happening at ``t``."""
    if ev == EV_FIRE:
        ccm = opts[O_CCM] != 0.0
        if mode[M_COND] == 0 and not ccm:
            vc = control_voltage(t, x, p, opts, u0, u1)
            mode[M_BANK] = 1 if vc >= 0.0 else -1
        h = 1 if mode[M_HALF] % 2 == 0 else -1
        mode[M_PAIR] = mode[M_BANK] * h
        mode[M_FIRED] = 1
        mode[M_ARMED] = 1
        if mode[M_COND] == 0 and (ccm or forward_biased(t, x, mode, p, opts)):
            mode[M_COND] = 1
    elif ev == EV_EXTINCT:
        mode[M_COND] = 0
        x[X_I] = 0.0
    elif ev == EV_TURNON:
        mode[M_COND] = 1
        x[X_I] = 0.0
    elif ev == EV_STOP:
        x[X_VP] = 0.0
        fnet = slide_net_force(t, x, p, u0, u1)
        if abs(fnet) <= p[P_FS]:
            mode[M_FRIC] = FRIC_STUCK
        else:
            mode[M_FRIC] = 1 if fnet > 0.0 else -1
    elif ev == EV_BREAKAWAY:
        fnet = slide_net_force(t, x, p, u0, u1)
        mode[M_FRIC] = 1 if fnet > 0.0 else -1


def initial_state(p: tuple, opts: tuple) -> tuple[np.ndarray, np.ndarray]:
    """State and mode of a drive at rest at t = 0, slide stuck (or free without friction).

    The circulating-current converter is already running: at rest it fires at the
    angle alpha0 of zero command (90 deg within the usual limits) and its current is in
    its periodic ripple, of zero mean at 90 deg. Over each half-cycle, with phi the angle
    since the conducting pair fired, L di/dt = V_peak sin(alpha0 + phi) - R i gives
    i = c ((a sin(theta) - cos(theta)) / (1 + a^2) + A exp(-a phi)), theta = alpha0 + phi,
    c = V_peak / (omega La), a = R / (omega La), A making i repeat every half-cycle.
    The other converters start without current.
    """
    x = np.zeros(N_STATES)
    mode = np.zeros(N_MODES, dtype=np.int64)
    mode[M_BANK] = 1
    mode[M_PAIR] = 1
    mode[M_FRIC] = FRIC_FREE if p[P_FS] == 0.0 and p[P_FC] == 0.0 else FRIC_STUCK
    mode[M_HALF] = int(math.floor(opts[O_PHASE] / math.pi))
    if opts[O_CCM] != 0.0 and opts[O_IDEAL] == 0.0:
        alpha0 = math.acos(firing_level(0.0, 1, p))
        psi = opts[O_PHASE] - mode[M_HALF] * math.pi  # angle since the line's zero crossing
        h = 1 if mode[M_HALF] % 2 == 0 else -1
        fired = psi >= alpha0  # this half-cycle's pair has fired
        phi = psi - alpha0 if fired else psi + math.pi - alpha0
        omega_la = 2.0 * math.pi * p[P_FLINE] * p[P_LA]
        a, c = p[P_R] / omega_la, p[P_VLINE] / omega_la

        def forced(theta: float) -> float:
            return (a * math.sin(theta) - math.cos(theta)) / (1.0 + a * a)

        decay = 2.0 * forced(alpha0) / math.expm1(-a * math.pi)  # i(pi) = i(0)
        x[X_I] = c * (forced(alpha0 + phi) + decay * math.exp(-a * phi))
        mode[M_COND] = 1
        mode[M_PAIR] = h if fired else -h
        mode[M_FIRED] = mode[M_ARMED] = int(fired)
    return x, mode
