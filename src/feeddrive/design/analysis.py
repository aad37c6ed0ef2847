"""Margins of a digital position loop on its design model.

The loop is broken at the plant input: L(z) = -C_y(z) G(z), with C_y the
controller from measured position to V_rv and G the model. Gain and phase
margins come from python-control's ``stability_margins`` on the frequency
response up to the Nyquist frequency; the sensitivity peak is
max |1 / (1 + L)|, whose inverse is the shortest distance of L from -1.
:func:`load_response` predicts a loop's deflection under a cutting-load step
from the identified models alone (the paper's Table 2 model of the load).
"""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass

import control as ct
import numpy as np

from feeddrive.design.controller import DigitalController
from feeddrive.exceptions import ParameterError
from feeddrive.ident.model import PulseTransferFunction

__all__ = ["Margins", "margins", "load_response"]


@dataclass(frozen=True)
class Margins:
    """Robustness of a loop on its model.

    Attributes
    ----------
    gain_margin : float
        Factor by which the loop gain may grow (inf: no phase crossover).
    phase_margin : float
        [deg] (inf: no gain crossover).
    sensitivity_peak : float
        max |S| over frequency; 2 or less is the usual target.
    crossover_hz : float
        Gain crossover frequency [Hz] (nan: none).
    """

    gain_margin: float
    phase_margin: float
    sensitivity_peak: float
    crossover_hz: float

    def to_dict(self) -> dict[str, float | None]:
        """JSON-ready (an infinite or undefined value is null)."""
        return {k: (v if math.isfinite(v) else None) for k, v in asdict(self).items()}


def margins(controller: DigitalController, points: int = 4000) -> Margins:
    """Gain and phase margins and the sensitivity peak of ``controller`` on its model."""
    dt = controller.dt
    loop = -controller.feedback() * controller.plant.ss
    w = np.logspace(-2, math.log10(math.pi / dt), points)[:-1]  # [rad/s], below Nyquist
    response = np.asarray(loop(np.exp(1j * w * dt))).ravel()
    gm, pm, _, _, wc, _ = ct.stability_margins(ct.frd(response, w))
    peak = float(np.max(np.abs(1.0 / (1.0 + response))))
    return Margins(
        float(gm) if gm is not None else math.inf,
        float(pm) if pm is not None else math.inf,
        peak,
        float(wc) / (2 * math.pi) if wc is not None and math.isfinite(wc) else math.nan,
    )


def load_response(
    controller: DigitalController, load_model: PulseTransferFunction, force: float, samples: int
) -> np.ndarray:
    """Slide deflection [m] under a cutting-load step of ``force`` [N], predicted from models
    alone: x = G_F F / (1 - G C_y), with G_F the identified load model (F_L to x_p with
    the position loop open, the paper's Table 2), G the design model and C_y the
    controller's feedback.

    Raises
    ------
    ParameterError
        If the load model's sampling interval is not the controller's.
    """
    dt = controller.dt
    if not math.isclose(load_model.dt, dt, rel_tol=1e-9):
        raise ParameterError(f"load model dt == {load_model.dt} s, the controller's is {dt} s")
    loop = controller.plant.ss * controller.feedback()
    closed = load_model.to_control() * ct.feedback(ct.ss([], [], [], [[1.0]], dt), loop, sign=1)
    t = dt * np.arange(samples)
    return force * np.asarray(ct.step_response(closed, T=t).outputs).ravel()
