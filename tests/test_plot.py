"""Tests of feeddrive.plot: every figure is checked by the data behind its curves."""

from __future__ import annotations

import control
import numpy as np
import pandas as pd
import pytest
from scipy import signal

from feeddrive.data import IOData
from feeddrive.exceptions import DataError
from feeddrive.ident.model import PulseTransferFunction
from feeddrive.plot import (
    display_unit,
    gain_unit,
    parameter_text,
    plot_bode,
    plot_order_tests,
    plot_pole_zero,
    plot_residuals,
    plot_response,
    resonance,
)
from feeddrive.validate import compare, residual_analysis

DT = 0.004
A3 = np.real(np.poly([0.6519, 0.3973 + 0.9088j, 0.3973 - 0.9088j]))
B3 = np.array([0.0, 0.0, 0.0126, 0.0012])  # (m/s)/V, b2 and b3


def record(u: np.ndarray, y: np.ndarray) -> IOData:
    return IOData(
        u,
        y,
        dt=DT,
        input_name="Vrv",
        output_name="slide velocity",
        input_unit="V",
        output_unit="m/s",
    )


MODEL = PulseTransferFunction(A3, B3, 2, dt=DT)


def pulse_record() -> IOData:
    u = (np.arange(100) < 4).astype(float)
    return record(u, signal.lfilter(B3 * 1.05, A3, u))


def test_units_are_centimetres_at_the_edge() -> None:
    assert display_unit("m") == (100.0, "cm")
    assert display_unit("N") == (1.0, "N")
    assert gain_unit("m", "N") == (100.0, "cm/N")
    assert gain_unit("m/s", "V") == (100.0, "(cm/s)/V")


def test_response_figure_carries_both_curves_in_cm() -> None:
    c = compare(MODEL, pulse_record())
    p = plot_response(c, model_label="third-order model")
    assert set(p.curves) == {"simulated drive", "third-order model", "input"}
    np.testing.assert_allclose(p.curves["simulated drive"].y, 100 * c.y)
    np.testing.assert_allclose(p.curves["third-order model"].y, 100 * c.y_model)
    np.testing.assert_allclose(p.curves["third-order model"].x, np.arange(100) * DT)
    np.testing.assert_allclose(p.curves["input"].y, c.u)
    output_axes = p.figure.axes[0]
    assert output_axes.get_ylabel() == "slide velocity [cm/s]"
    drawn = [line.get_ydata() for line in output_axes.get_lines()]
    np.testing.assert_allclose(drawn[1], p.curves["third-order model"].y)
    assert p.png.startswith(b"\x89PNG")


def test_parameter_text_lists_the_coefficients_in_display_units() -> None:
    text = parameter_text(MODEL, u_unit="V", y_unit="m/s")
    assert "b0" not in text and "b1" not in text
    assert f"b2 = {1.26: .5g}" in text and f"a3 = {A3[3]: .5g}" in text
    assert "(cm/s)/V" in text


def test_order_figure_scales_mean_squares_and_draws_the_reference(tmp_path) -> None:
    table = pd.DataFrame(
        {
            "order": [2, 3, 4],
            "equation_error": [2e-5, 3e-7, 2.9e-7],
            "response_error": [1e-4, 2e-6, 1.9e-6],
            "condition_number": [6e3, 5e4, 1e7],
            "determinant": [0.7, 28.0, 7.8e4],
            "determinant_ratio": [38.0, 2700.0, np.nan],
            "a_tilde": [1.3, 3.75, 3.74],
            "fpe": [2.1e-5, 3.3e-7, 3.4e-7],
        }
    ).set_index("order")
    paper = pd.DataFrame(
        {"a_tilde": [1.3098, 3.7552, 3.7359], "equation_error": 3e-5}, index=[2, 3, 4]
    )
    p = plot_order_tests(table, output_unit="m/s", reference=paper, recommended=3)
    np.testing.assert_allclose(p.curves["equation error"].y, 1e4 * table["equation_error"])
    np.testing.assert_allclose(p.curves["condition number"].y, table["condition_number"])
    np.testing.assert_allclose(p.curves["a tilde (paper)"].y, paper["a_tilde"])
    np.testing.assert_allclose(p.curves["equation error (paper)"].y, 0.3)
    assert "determinant (paper)" not in p.curves
    assert p.marks == {"recommended_order": 3.0}
    scales = {ax.get_ylabel(): ax.get_yscale() for ax in p.figure.axes}
    assert scales["A-tilde [samples]"] == "linear"
    assert scales["condition number of M"] == "log"
    assert p.save(tmp_path / "orders.png").stat().st_size > 10_000
    with pytest.raises(DataError, match="a_tilde"):
        plot_order_tests(table.drop(columns="a_tilde"))


def test_pole_zero_map_has_every_order() -> None:
    m4 = PulseTransferFunction(
        np.convolve(A3, [1.0, -0.35]), np.convolve(B3, [1.0, -0.36]), 2, dt=DT
    )
    p = plot_pole_zero({4: m4, 3: MODEL})
    assert set(p.curves) == {"unit circle", "poles m=3", "zeros m=3", "poles m=4", "zeros m=4"}
    circle = p.curves["unit circle"]
    np.testing.assert_allclose(np.hypot(circle.x, circle.y), 1.0)
    poles4 = p.curves["poles m=4"]
    np.testing.assert_allclose(np.sort_complex(poles4.x + 1j * poles4.y), np.sort_complex(m4.poles))
    np.testing.assert_allclose(p.curves["zeros m=3"].x, [-B3[3] / B3[2]])
    # a zero far outside the unit circle is listed, not drawn, and the view keeps its size
    far = PulseTransferFunction(A3, [0.0, 0.0, 1.0, 6.6], 2, dt=DT)
    p = plot_pole_zero({3: far})
    assert p.curves["zeros m=3"].x[0] == pytest.approx(-6.6)
    assert p.figure.axes[0].get_xlim() == (-1.5, 1.5)
    assert "m=3 zero -6.600+0.000j" in p.figure.axes[0].texts[0].get_text()


def test_bode_matches_both_responses_and_marks_the_resonance() -> None:
    wn, zeta = 2 * np.pi * 46.0, 0.007
    truth = control.tf([wn**2 * 0.0441 * 100], np.polymul([1, 2 * zeta * wn, wn**2], [1, 100]))
    f = np.geomspace(1.0, 120.0, 50)
    p = plot_bode({"order 3": MODEL}, truth, f_hz=f, u_unit="V", y_unit="m/s")
    np.testing.assert_allclose(
        p.curves["order 3 magnitude"].y, 20 * np.log10(100 * np.abs(MODEL.freqresp(f)))
    )
    h = truth(2j * np.pi * f)
    np.testing.assert_allclose(
        p.curves["linearized drive magnitude"].y, 20 * np.log10(100 * abs(h))
    )
    np.testing.assert_allclose(np.diff(p.curves["linearized drive phase"].y) <= 0, True)
    assert p.marks["resonance_hz"] == pytest.approx(46.0)
    assert p.marks["resonance_zeta"] == pytest.approx(0.007)
    assert p.figure.axes[0].get_ylabel() == "magnitude [dB re 1 (cm/s)/V]"
    # a discrete truth resonates at the same frequency
    f_n, z_n = resonance(control.c2d(truth, DT))
    assert f_n == pytest.approx(46.0, rel=1e-3) and z_n == pytest.approx(0.007, rel=1e-2)
    assert resonance(control.tf([1], [1, 10])) is None
    assert "resonance_hz" not in plot_bode({"order 3": MODEL}).marks


def test_residual_figure_has_both_correlations() -> None:
    rng = np.random.default_rng(0)
    u = rng.standard_normal(300)
    rec = record(u, signal.lfilter(B3, A3, u) + 1e-3 * rng.standard_normal(300))
    res = residual_analysis(MODEL, rec)
    p = plot_residuals(res)
    np.testing.assert_allclose(p.curves["autocorrelation"].y, res.autocorrelation)
    np.testing.assert_allclose(p.curves["cross-correlation"].x, res.cross_lags)
    assert p.marks["bound"] == res.bound


def test_figures_stay_out_of_pyplot() -> None:
    # Built on Figure directly: nothing registered with pyplot, so nothing
    # leaks across thousands of figures and no GUI backend is ever asked for.
    from matplotlib import pyplot

    plot_response(compare(MODEL, pulse_record()))
    plot_pole_zero({3: MODEL})
    assert pyplot.get_fignums() == []
