"""Calibrated axes. :func:`paper_params` is the axis of the 1984 paper.

``docs/simulator.md`` gives the source of every value; the calibration is
reproduced by ``scripts/calibrate_paper_preset.py``.
"""

from __future__ import annotations

import math

from feeddrive.sim.params import DriveParams

__all__ = ["paper_params", "ktac_for_speed", "PAPER_SPEED_PER_VOLT"]

#: slide speed per volt of velocity reference in the paper: 2.65 m/min per V [m/s / V]
PAPER_SPEED_PER_VOLT = 2.65 / 60.0


def ktac_for_speed(params: DriveParams, speed_per_volt: float) -> float:
    """Tachometer gain [V s/rad] that makes 1 V of V_rv drive the slide at ``speed_per_volt`` [m/s].

    Steady state in continuous conduction: the amplifier delivers
    K_SCR Kv (V_rv - Ktac omega) = R i + Kb omega, with the current i carrying
    the viscous and Coulomb friction at that speed.
    """
    p = params
    omega = speed_per_volt / p.alpha_r
    force = (p.c1 + p.c2) * speed_per_volt + p.Fc
    current = force * p.alpha_r / p.Kt
    voltage = p.R * current + p.Kb * omega
    return (1.0 - voltage / (p.K_scr * p.Kv)) / omega


def paper_params() -> DriveParams:
    """The horizontal machining centre axis of the paper, calibrated to Tables 1 and 2."""
    p = DriveParams(
        line_voltage=325.0,
        R=0.5,
        La=0.01,
        Kt=0.7,
        Kb=0.7,
        M1=0.06 / (0.0127 / (2 * math.pi)) ** 2,
        M2=2000.0,
        K=1.5e8,
        c2=14000.0,
        Kv=100.0,
        tau1=0.03,
        tau3=0.05,
        tau4=0.006,
    )
    return p.replace(Ktac=ktac_for_speed(p, PAPER_SPEED_PER_VOLT))
