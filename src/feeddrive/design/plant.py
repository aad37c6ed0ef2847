"""The plant a digital position controller sees: V_rv to slide position, from an identified model.

A model of the slide velocity (the paper's Table 1, ``v_p / V_rv``) gets the
position integrator by the trapezoidal rule, x(k+1) = x(k) + T (v(k+1) + v(k)) / 2,
exact for a velocity that is linear between samples; a model of the position
is used as it is. Either becomes a discrete state-space realization in
python-control with input ``vrv`` [V] and output ``x_p`` [m].
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Literal

import control as ct
import numpy as np

from feeddrive.exceptions import ParameterError
from feeddrive.ident.criteria import a_tilde
from feeddrive.ident.model import PulseTransferFunction

__all__ = ["DesignPlant", "design_plant", "exact_integrator", "velocity_model", "OutputKind"]

OutputKind = Literal["velocity", "position"]

#: a pole this close to z = 1 counts as the position integrator
INTEGRATOR_TOL = 1e-3


@dataclass(frozen=True)
class DesignPlant:
    """The identified drive as a design model.

    Attributes
    ----------
    model : PulseTransferFunction
        The identified model it came from.
    output : {"velocity", "position"}
        What that model's output is.
    ss : control.StateSpace
        Input ``vrv`` [V], output ``x_p`` [m]; discrete, ``dt`` = the model's.
    velocity_gain : float
        Steady-state slide velocity per volt of V_rv [m/s per V].
    lag : float
        Sum of the velocity loop's time constants [s] (Isermann's A-tilde times
        T): the delay with which the slide follows a velocity ramp.
    """

    model: PulseTransferFunction
    output: OutputKind
    ss: ct.StateSpace
    velocity_gain: float
    lag: float

    @property
    def dt(self) -> float:
        """Sampling interval [s]."""
        return self.model.dt


def exact_integrator(model: PulseTransferFunction) -> PulseTransferFunction:
    """A position model with its pole nearest z = 1 (within :data:`INTEGRATOR_TOL`) put at
    exactly 1: an identified integrator is never exact, and the design needs it to be.

    Raises
    ------
    ParameterError
        If no pole is that close to 1 (the output is not a position).
    """
    poles = model.poles
    k = int(np.argmin(np.abs(poles - 1.0)))
    if not abs(poles[k] - 1.0) < INTEGRATOR_TOL:
        raise ParameterError(
            "a position model needs its integrator (a pole at z = 1); this one has poles "
            f"{np.round(poles, 4).tolist()}: is its output a velocity?"
        )
    poles = poles.copy()
    poles[k] = 1.0
    a = np.real(np.poly(poles))
    return PulseTransferFunction(
        np.append(a, np.zeros(model.order - a.size + 1)), model.b, model.delay, dt=model.dt
    )


def velocity_model(model: PulseTransferFunction, output: OutputKind) -> PulseTransferFunction:
    """V_rv to slide velocity: the model itself, or a position model's backward difference
    (which averages two velocity samples: half a sample more lag than the velocity)."""
    if output == "velocity":
        return model
    a = np.append(np.polydiv(model.a, [1.0, -1.0])[0], 0.0)  # A = (1 - z^-1) A'
    return PulseTransferFunction(a, model.b / model.dt, model.delay, dt=model.dt)


def _check_stable(model: PulseTransferFunction, *, allow_integrator: bool) -> None:
    poles = model.poles
    radius = np.abs(poles)
    near_one = np.abs(poles - 1.0) < INTEGRATOR_TOL
    bad = (radius >= 1.0) & ~(near_one & allow_integrator)
    if np.any(bad):
        raise ParameterError(
            f"the model has pole(s) {np.round(poles[bad], 6).tolist()} on or outside the unit "
            "circle: the design needs a stable velocity loop (identify again, or check the data)"
        )


#: a zero this close to a pole (relative to the pole's distance from 0, at least 1e-9)
#: cancels it: the mode is neither controllable nor observable
CANCELLATION_TOL = 1e-6


def _check_cancellation(g: ct.TransferFunction) -> None:
    poles, zeros = g.poles(), g.zeros()
    if zeros.size == 0:
        return
    gap = np.abs(poles[:, None] - zeros[None, :])
    i, j = np.unravel_index(np.argmin(gap), gap.shape)
    if gap[i, j] <= CANCELLATION_TOL * max(abs(poles[i]), 1e-3):
        raise ParameterError(
            f"the model's pole {poles[i]:.6g} is cancelled by its zero {zeros[j]:.6g}: that mode "
            "is not controllable (identify a lower order)"
        )


def design_plant(model: PulseTransferFunction, output: OutputKind = "velocity") -> DesignPlant:
    """Build the design model from an identified pulse transfer function.

    Parameters
    ----------
    model : PulseTransferFunction
        V_rv to slide velocity [m/s per V] or to slide position [m per V].
    output : {"velocity", "position"}
        What the model's output is. A position model must have a pole within
        :data:`INTEGRATOR_TOL` of z = 1; it is put at exactly 1.

    Raises
    ------
    ParameterError
        If the velocity loop is unstable, a position model lacks its integrator,
        or a zero cancels a pole (the realization would not be controllable).
    """
    if output not in ("velocity", "position"):
        raise ParameterError(f"output == {output!r}, must be 'velocity' or 'position'")
    dt = model.dt
    if output == "velocity":
        _check_stable(model, allow_integrator=False)
        g = model.to_control() * ct.tf([dt / 2, dt / 2], [1.0, -1.0], dt)
    else:
        model = exact_integrator(model)
        _check_stable(model, allow_integrator=True)
        g = model.to_control()
    _check_cancellation(g)
    sys = ct.ss(g)
    sys = ct.ss(sys.A, sys.B, sys.C, sys.D, dt, inputs="vrv", outputs="x_p", name="plant")
    vel = velocity_model(model, output)
    gain = vel.dcgain
    if not (np.isfinite(gain) and gain != 0.0):
        raise ParameterError(f"the velocity model's steady-state gain is {gain}: no velocity loop")
    lag = a_tilde(vel.a, vel.b) * dt - (dt / 2 if output == "position" else 0.0)
    return DesignPlant(model, output, sys, float(gain), float(lag))
