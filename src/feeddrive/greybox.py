"""Physical parameters of a feed axis: mass, viscous and Coulomb friction, offset.

The inverse dynamic identification model (IDIM) of a rigid axis,

    tau(t) = M q''(t) + Fv q'(t) + Fc sign(q'(t)) + offset,

is linear in the parameters, so they follow from least squares on measured
position q [m] and force tau [N] (a drive voltage or current times its gain).
The derivatives are band-pass filtered as in the EMPS benchmark's IDIM-LS
recipe (Janot, Gautier, Brunot 2019): the position is low-pass filtered by a
Butterworth filter run forward and backward (no lag), differentiated by
central differences, and then every column of the observation matrix and the
force are low-pass filtered and decimated in parallel (scipy.signal.decimate),
which removes the force ripple the controller rejects.

Asymmetric Coulomb friction: Fc+ (moving forward) and Fc- (backward). In
motion the constant part of the friction, (Fc+ - Fc-)/2, is indistinguishable
from the offset; only samples at rest tell them apart. With
``asymmetric=True`` samples with |q'| <= ``v_rest`` count as at rest (no
friction there) and the model is

    tau = M q'' + Fv q' + Fc s(q') + dFc m(q') + offset,

s the sign with a dead band, m = 1 in motion; Fc = (Fc+ + Fc-)/2 and
dFc = (Fc+ - Fc-)/2. By default the friction is symmetric (dFc = 0, not
estimated) and the offset holds the constant force in motion, as in the
benchmark's reference model.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass
from types import MappingProxyType
from typing import Any

import numpy as np
import scipy.linalg
import scipy.signal

from feeddrive.data import IOData
from feeddrive.exceptions import DataError, ParameterError

__all__ = ["AxisParameters", "identify_axis", "cross_validate", "PARAMETERS", "UNITS"]

#: Parameter names in the order of the observation matrix's columns.
PARAMETERS = ("mass", "viscous", "coulomb", "coulomb_asymmetry", "offset")
_SYMMETRIC = tuple(x for x in PARAMETERS if x != "coulomb_asymmetry")
#: SI unit of each parameter (a linear axis).
UNITS = MappingProxyType(
    {"mass": "kg", "viscous": "N s/m", "coulomb": "N", "coulomb_asymmetry": "N", "offset": "N"}
)
#: Butterworth order of the position filter.
BUTTER_ORDER = 4


@dataclass(frozen=True, eq=False)
class AxisParameters:
    """The identified physical parameters of an axis (a result: immutable).

    Attributes
    ----------
    mass : float
        Moving mass M [kg] (an inertia [kg m^2] for a rotary axis in rad, N m).
    viscous : float
        Viscous friction Fv [N s/m].
    coulomb : float
        Coulomb friction Fc [N], the mean of both directions.
    coulomb_asymmetry : float
        (Fc+ - Fc-)/2 [N]; 0 when not estimated (``asymmetric=False``).
    offset : float
        Constant force offset [N].
    std : Mapping[str, float or None]
        Standard error of each parameter (None where not estimated).
    relative_error : float
        ||tau - Phi theta|| / ||tau|| over the rows of the fit (a fraction).
    condition_number : float
        Condition number of the observation matrix Phi.
    n_rows : int
        Rows of the fit (after decimation).
    cutoff_hz : float
        Cut-off of the position filter [Hz].
    decimation : int
        Decimation factor of the parallel filter.
    v_rest : float or None
        Speed at or below which the axis counted as at rest [m/s]; None for
        the symmetric model.
    """

    mass: float
    viscous: float
    coulomb: float
    coulomb_asymmetry: float
    offset: float
    std: Mapping[str, float | None]
    relative_error: float
    condition_number: float
    n_rows: int
    cutoff_hz: float
    decimation: int
    v_rest: float | None

    def to_dict(self) -> dict[str, Any]:
        """The contract of ``feeddrive axis --json``: the parameters, relative error, std."""
        out: dict[str, Any] = {name: float(getattr(self, name)) for name in PARAMETERS}
        out["relative_error"] = float(self.relative_error)
        out["std"] = dict(self.std)
        return out

    def relative_std(self, name: str) -> float | None:
        """Standard error of ``name`` relative to its magnitude (None if not estimated)."""
        value, sd = getattr(self, name), self.std[name]
        return None if sd is None or value == 0 else sd / abs(value)

    def summary(self) -> str:
        """The parameters with their standard errors and relative standard errors, as text."""
        lines = [f"{'parameter':<18} {'value':>12} {'std':>10} {'std %':>7}  unit"]
        for name in PARAMETERS:
            sd, rel = self.std[name], self.relative_std(name)
            lines.append(
                f"{name:<18} {getattr(self, name):>12.5g} {'-' if sd is None else f'{sd:.4g}':>10} "
                f"{'-' if rel is None else f'{100 * rel:.2f}':>7}  {UNITS[name]}"
            )
        lines.append(
            f"relative error {100 * self.relative_error:.3f} %, cond(Phi) "
            f"{self.condition_number:.4g}, {self.n_rows} rows "
            f"(cut-off {self.cutoff_hz:g} Hz, decimation {self.decimation})"
        )
        return "\n".join(lines)


def _columns(q: np.ndarray, dt: float, b: np.ndarray, a: np.ndarray, v_rest: float | None):
    """Observation matrix of one experiment, before the parallel filter."""
    qf = scipy.signal.filtfilt(b, a, q)
    v = np.gradient(qf, dt)
    acc = np.gradient(v, dt)
    if v_rest is None:
        return np.column_stack((acc, v, np.sign(v), np.ones_like(v)))
    moving = (np.abs(v) > v_rest).astype(float)
    return np.column_stack((acc, v, np.sign(v) * moving, moving, np.ones_like(v)))


def identify_axis(
    data: IOData,
    *,
    cutoff_hz: float | None = None,
    decimation: int | None = None,
    asymmetric: bool = False,
    v_rest: float | None = None,
) -> AxisParameters:
    """Estimate M, Fv, Fc (optionally its asymmetry) and the offset by IDIM least squares.

    Parameters
    ----------
    data : IOData
        Input ``u`` the force [N], output ``y`` the position [m] (rad and N m
        for a rotary axis give an inertia and torques). Several experiments
        (``data.segments``) are filtered each on its own and stacked.
    cutoff_hz : float, optional
        Cut-off of the Butterworth filter on the position [Hz]; default a tenth
        of the sampling rate. The benchmark's rule of thumb: at least 5 times
        the highest closed-loop mode.
    decimation : int, optional
        Decimation factor of the parallel filter; default fs / (2 cutoff_hz),
        at least 1.
    asymmetric : bool
        Estimate the Coulomb asymmetry (Fc+ - Fc-)/2 apart from the offset; this
        needs samples at rest.
    v_rest : float, optional
        Speed at or below which the axis counts as at rest [m/s], with
        ``asymmetric``; default 1 % of the peak filtered speed.

    Raises
    ------
    DataError
        For several inputs, a record too short for the filters, or an
        observation matrix without full rank (e.g. an axis that never moves,
        or never rests with ``asymmetric``).
    ParameterError
        For a cut-off outside (0, fs/2) or a decimation factor < 1.
    """
    if data.n_inputs != 1:
        raise DataError(f"identify_axis takes one force input, the data has {data.n_inputs}")
    fs = 1.0 / data.dt
    cutoff = fs / 10.0 if cutoff_hz is None else float(cutoff_hz)
    if not 0.0 < cutoff < fs / 2.0:
        raise ParameterError(f"cutoff_hz == {cutoff_hz!r}, must be in (0, {fs / 2:g}) Hz")
    nd = max(1, int(fs / (2.0 * cutoff))) if decimation is None else decimation
    if isinstance(nd, bool) or not isinstance(nd, int | np.integer) or nd < 1:
        raise ParameterError(f"decimation == {decimation!r}, must be an integer >= 1")
    rest = None
    if asymmetric:
        if v_rest is None:
            b, a = scipy.signal.butter(BUTTER_ORDER, cutoff, fs=fs)
            peak = max(
                np.abs(np.gradient(scipy.signal.filtfilt(b, a, p.y), p.dt)).max()
                for p in data.experiments()
            )
            rest = 0.01 * float(peak)
        else:
            rest = float(v_rest)
    phi, tau = _observations(data, cutoff, nd, rest)
    return _least_squares(phi, tau, rest, cutoff, nd)


def _observations(
    data: IOData, cutoff: float, nd: int, rest: float | None
) -> tuple[np.ndarray, np.ndarray]:
    """Band-pass filtered observation matrix and force, experiments stacked."""
    b, a = scipy.signal.butter(BUTTER_ORDER, cutoff, fs=1.0 / data.dt)
    rows, force = [], []
    for part in data.experiments():
        if len(part) <= max(3 * (BUTTER_ORDER + 1), 27 if nd > 1 else 0):
            raise DataError(f"an experiment of {len(part)} samples is too short for the filters")
        phi = _columns(part.y, part.dt, b, a, rest)
        if nd > 1:
            phi = scipy.signal.decimate(phi, nd, axis=0, zero_phase=True)
            tau = scipy.signal.decimate(part.u, nd, zero_phase=True)
        else:
            tau = np.asarray(part.u, dtype=float)
        rows.append(phi)
        force.append(tau)
    return np.vstack(rows), np.concatenate(force)


def cross_validate(result: AxisParameters, data: IOData) -> float:
    """Relative error of the force the parameters predict on another record (a fraction).

    The record goes through the same filters and decimation as the fit
    (``result.cutoff_hz``, ``result.decimation``, ``result.v_rest``); the
    benchmark's cross-test validation, ||tau - Phi theta|| / ||tau||.
    """
    if data.n_inputs != 1:
        raise DataError(f"cross_validate takes one force input, the data has {data.n_inputs}")
    phi, tau = _observations(data, result.cutoff_hz, result.decimation, result.v_rest)
    names = PARAMETERS if result.v_rest is not None else _SYMMETRIC
    theta = np.array([getattr(result, k) for k in names])
    return float(np.linalg.norm(tau - phi @ theta) / np.linalg.norm(tau))


def _least_squares(
    phi: np.ndarray, tau: np.ndarray, rest: float | None, cutoff: float, nd: int
) -> AxisParameters:
    """theta = argmin ||tau - Phi theta|| by QR, its standard errors from R^-1."""
    n, p = phi.shape
    q, r = scipy.linalg.qr(phi, mode="economic")
    sv = np.linalg.svd(r, compute_uv=False)
    if n <= p or sv[-1] <= sv[0] * 1e-12:
        what = "never rests (or never moves)" if rest is not None else "does not move enough"
        raise DataError(
            f"the observation matrix ({n} x {p}) does not have full rank: the axis {what} "
            "to identify every parameter"
        )
    theta = scipy.linalg.solve_triangular(r, q.T @ tau)
    resid = tau - phi @ theta
    sigma = float(np.linalg.norm(resid)) / np.sqrt(n - p)
    r_inv = scipy.linalg.solve_triangular(r, np.eye(p))
    sd = sigma * np.linalg.norm(r_inv, axis=1)
    names = PARAMETERS if rest is not None else _SYMMETRIC
    values = dict(zip(names, theta.tolist(), strict=True))
    std: dict[str, float | None] = dict(zip(names, sd.tolist(), strict=True))
    values.setdefault("coulomb_asymmetry", 0.0)
    std.setdefault("coulomb_asymmetry", None)
    return AxisParameters(
        **{k: float(values[k]) for k in PARAMETERS},
        std=MappingProxyType({k: std[k] for k in PARAMETERS}),
        relative_error=float(np.linalg.norm(resid) / np.linalg.norm(tau)),
        condition_number=float(sv[0] / sv[-1]),
        n_rows=n,
        cutoff_hz=cutoff,
        decimation=int(nd),
        v_rest=rest,
    )
