"""Where the closed-loop and observer poles go: each mode of the design model keeps its place.

A model pole z is read as s = ln(z)/T [1/s] (:func:`s_plane`); the targets are
built in s and mapped back with exp. The warnings for a design that leans on the
model's resonance, or whose Kalman observer is slower than the loop, live here too.
"""

from __future__ import annotations

import math
import warnings
from typing import Any

import numpy as np

from feeddrive.design.controller import DesignSpec, DesignWarning
from feeddrive.design.plant import DesignPlant

__all__ = [
    "LIGHT_DAMPING",
    "SAME_MODE",
    "dominant_frequency",
    "kept_resonances",
    "lightly_damped",
    "model_modes",
    "observer_poles",
    "s_plane",
    "target_poles",
    "warn_resonance",
    "warn_slow_observer",
]


def s_plane(z: np.ndarray, dt: float) -> np.ndarray:
    """Poles z as s = ln(z)/T [1/s]; a real z is a real mode, a negative one (which ln
    would put at the Nyquist frequency) by its decay rate ln|z|/T alone."""
    z = np.asarray(z, dtype=complex)
    real = np.abs(z.imag) <= 1e-12 * np.maximum(np.abs(z), 1.0)
    with np.errstate(divide="ignore"):
        return np.where(real, np.log(np.abs(z)) + 0j, np.log(z)) / dt


def model_modes(plant: DesignPlant) -> np.ndarray:
    """The design model's poles as s [1/s] (:func:`s_plane`), integrator (s = 0) included."""
    return s_plane(np.linalg.eigvals(plant.ss.A), plant.dt)


#: a complex mode with less damping than this is lightly damped (a resonance)
LIGHT_DAMPING = 0.1
#: a pole within this fraction of a mode's natural frequency is that mode
SAME_MODE = 0.1


def lightly_damped(s: np.ndarray) -> np.ndarray:
    """Which of the modes s [1/s] are complex with damping below :data:`LIGHT_DAMPING`."""
    return (np.abs(s.imag) > 1e-9) & (-s.real < LIGHT_DAMPING * np.abs(s))


def kept_resonances(s: np.ndarray, plant: DesignPlant) -> np.ndarray:
    """Which of the poles s [1/s] are (within :data:`SAME_MODE`) a lightly damped model mode."""
    modes = model_modes(plant)
    light = modes[lightly_damped(modes)]
    return np.array([np.any(np.abs(light - si) < SAME_MODE * np.abs(light)) for si in s], bool)


def target_poles(plant: DesignPlant, spec: DesignSpec) -> tuple[np.ndarray, dict[str, Any]]:
    """Closed-loop poles (z) for the plant augmented with the error integral."""
    dt = plant.dt
    s = model_modes(plant)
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


def dominant_frequency(poles: np.ndarray, plant: DesignPlant) -> float:
    """|s| of the slowest closed-loop pole that is not a kept lightly damped model mode [rad/s]."""
    s = s_plane(poles, plant.dt)
    keep = s[~kept_resonances(s, plant)]
    return float(np.min(np.abs(keep))) if keep.size else math.inf


def observer_poles(plant: DesignPlant, w_c: float, speed: float) -> np.ndarray:
    """Observer poles (z): each model mode no slower than ``w_c``, its decay rate times ``speed``.

    The position integrator (s = 0) becomes -speed w_c; complex modes keep their frequency;
    a lightly damped mode (damping < 0.1) is left where it is: the observer does not
    estimate it from the measurement, so no gain at the resonance relies on its frequency.
    """
    s = model_modes(plant)
    light = lightly_damped(s)
    decay = np.where(np.abs(s.imag) > 1e-9, s.real, np.minimum(s.real, -w_c))
    decay = np.where(light, decay, speed * decay)
    return np.exp((decay + 1j * s.imag) * plant.dt)


def warn_slow_observer(observer: np.ndarray, loop: np.ndarray, plant: DesignPlant) -> None:
    """Warn when the observer's slowest well-damped pole decays slower than the loop's
    dominant poles (those that are not kept, lightly damped model modes)."""
    s_o = s_plane(observer, plant.dt)
    s_l = s_plane(loop, plant.dt)
    kept = kept_resonances(s_l, plant)
    damped = ~lightly_damped(s_o)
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


def warn_resonance(
    plant: DesignPlant, poles: np.ndarray, choices: dict[str, Any], what: str = "design"
) -> None:
    """Warn when a lightly damped open-loop mode (damping < 0.1) is moved by more than 10 %
    (of its frequency) by the state feedback (``what="design"``) or the observer."""
    s_open = model_modes(plant)
    s_closed = s_plane(poles, plant.dt)
    for s in s_open[lightly_damped(s_open) & (s_open.imag > 0)]:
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
