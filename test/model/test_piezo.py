"""Tapered bimorph (Eqs. 1-6) against closed forms and independent integration."""

import math

import numpy as np
import pytest

from pliobot_msgs_py.params import ParameterError, load
from pliobot_sim.model import piezo
from pliobot_sim.model.piezo import PiezoParams

PARAMS = piezo.load_piezo_params()


def _taper_integral(wr: float) -> float:
    """R(wr) as the tip-load deflection integral of a linearly tapered beam, 80-point
    Gauss-Legendre."""
    x, w = np.polynomial.legendre.leggauss(80)
    s = (x + 1.0) / 2.0
    return float(np.sum(w / 2.0 * (1.0 - s) ** 2 / (wr + 2.0 * (1.0 - wr) * s)))


def test_taper_factor_is_one_third_for_a_rectangle():
    assert piezo.taper_factor(1.0) == pytest.approx(1.0 / 3.0, rel=1e-15)


@pytest.mark.parametrize(
    "wr", [0.05, 0.3, 0.7, 0.95, 0.96, 0.999, 1.001, 1.04, 1.2, 4 / 3, 1.7, 1.95]
)
def test_taper_factor_matches_integration(wr):
    # The integrand is analytic on [0, 1] for wr in (0, 2); 80 Gauss points converge to ~1e-15
    # except near wr -> 0 where 1/(wr + ...) is sharp: 1e-9 covers wr = 0.05.
    assert piezo.taper_factor(wr) == pytest.approx(_taper_integral(wr), rel=1e-9)


def test_taper_factor_is_continuous_across_the_series_branch():
    # Either side of the branch point |1 - wr| = 0.05, and through wr = 1 with slope dR/dwr = -1/6.
    for edge in (0.95, 1.05):
        below, above = piezo.taper_factor(edge - 1e-12), piezo.taper_factor(edge + 1e-12)
        assert abs(above - below) < 1e-12
    h = 1e-6
    slope = (piezo.taper_factor(1.0 + h) - piezo.taper_factor(1.0 - h)) / (2 * h)
    assert slope == pytest.approx(-1.0 / 6.0, rel=1e-6)


def test_bimorph_curvature_is_three_strain_over_thickness():
    # Two equal PZT layers, no shim: kappa = 3 d31 E3 / h, C44 = 12 / (Y h^3) (elementary bimorph).
    h = PARAMS.thickness_m
    assert PARAMS.shim_thickness_m == 0.0
    assert piezo.curvature_1_per_m(1e6, PARAMS) == pytest.approx(
        3 * PARAMS.d31_m_per_v * 1e6 / h, rel=1e-12
    )
    assert piezo.bending_compliance_per_nm(PARAMS) == pytest.approx(
        12 / (PARAMS.modulus_pa * h**3), rel=1e-12
    )


def test_shim_layup_matches_hand_laminate():
    # PZT 0.1 mm / shim 0.1 mm / PZT 0.1 mm: D = Y_p (h^3 - c^3)/12 + Y_s c^3/12,
    # M^P = Y_p d31 E (h^2 - c^2)/4, kappa = M^P / D.
    p = load(
        PiezoParams, dict(piezo_layer_thickness_m=1e-4, shim_thickness_m=1e-4, shim_modulus_pa=2e11)
    )
    h, c, yp, ys = 3e-4, 1e-4, p.modulus_pa, 2e11
    d = yp * (h**3 - c**3) / 12 + ys * c**3 / 12
    kappa = yp * p.d31_m_per_v * 1e6 * (h**2 - c**2) / 4 / d
    assert piezo.curvature_1_per_m(1e6, p) == pytest.approx(kappa, rel=1e-12)


def test_table_4_size_and_free_stroke():
    assert piezo.volume_m3(PARAMS) == pytest.approx(21.6e-9, rel=1e-12)
    assert piezo.mass_kg(PARAMS) == pytest.approx(108e-6, rel=1e-12)
    stroke = piezo.free_stroke_m(PARAMS)
    print(
        f"free stroke {stroke * 1e6:.1f} um, "
        f"series stiffness {piezo.series_stiffness_n_per_m(PARAMS):.0f} N/m, "
        f"blocked force {piezo.blocked_force_n(PARAMS):.3f} N"
    )
    assert 190e-6 <= stroke <= 210e-6  # target: about +-200 um (5 %)
    assert piezo.free_displacement_m(-PARAMS.max_field_v_per_m, PARAMS) == pytest.approx(-stroke)


def test_load_line_free_stroke_to_blocked_force():
    stroke, blocked = piezo.free_stroke_m(PARAMS), piezo.blocked_force_n(PARAMS)
    e_max = PARAMS.max_field_v_per_m
    assert piezo.tip_displacement_m(e_max, 0.0, PARAMS) == pytest.approx(stroke, rel=1e-15)
    assert piezo.tip_displacement_m(e_max, blocked, PARAMS) == pytest.approx(0.0, abs=1e-18)
    assert piezo.tip_displacement_m(e_max, blocked / 2, PARAMS) == pytest.approx(
        stroke / 2, rel=1e-12
    )
    # Rectangle (wr = 1) collapses to a cantilever: k = 3 Y I / lP^3 with I = w h^3 / 12.
    rect = load(PiezoParams, dict(root_width_m=3e-3, tip_width_m=3e-3))
    i = 3e-3 * rect.thickness_m**3 / 12
    cantilever = 3 * rect.modulus_pa * i / rect.length_m**3
    assert piezo.series_stiffness_n_per_m(rect) == pytest.approx(cantilever, rel=1e-12)


@pytest.mark.parametrize(
    "displacement_m, force_n", [(150e-6, 0.2), (-80e-6, -0.1), (0.0, 0.5), (197e-6, 0.0)]
)
def test_inverse_of_forward(displacement_m, force_n):
    field = piezo.field_for_displacement_v_per_m(displacement_m, force_n, PARAMS)
    assert piezo.tip_displacement_m(field, force_n, PARAMS) == pytest.approx(
        displacement_m, abs=1e-18
    )
    volts = piezo.voltage_for_displacement_v(displacement_m, force_n, PARAMS)
    assert volts == pytest.approx(field * PARAMS.piezo_layer_thickness_m, rel=1e-15)
    e = 1.3e6
    forward = piezo.tip_displacement_m(e, force_n, PARAMS)
    assert piezo.field_for_displacement_v_per_m(forward, force_n, PARAMS) == pytest.approx(e)


@pytest.mark.parametrize(
    "call, argument",
    [
        (lambda: piezo.taper_factor(0.0), "wr"),
        (lambda: piezo.taper_factor(2.0), "wr"),
        (lambda: piezo.taper_factor(float("nan")), "wr"),
        (lambda: piezo.width_ratios(-1e-3, 2e-3), "root_width_m"),
        (lambda: piezo.tip_displacement_m(1e6, float("nan"), PARAMS), "force_n"),
        (lambda: piezo.field_for_displacement_v_per_m(math.inf, 0.0, PARAMS), "displacement_m"),
        (lambda: piezo.free_displacement_m(float("nan"), PARAMS), "field_v_per_m"),
    ],
)
def test_bad_inputs_name_the_argument(call, argument):
    with pytest.raises(ValueError, match=argument):
        call()


def test_params_refuse_bad_fields():
    with pytest.raises(ParameterError, match="piezo.length_m"):
        load(PiezoParams, {"length_m": -0.01})
    with pytest.raises(ParameterError, match="piezo.shim_thickness_m"):
        load(PiezoParams, {"shim_thickness_m": -1e-6})
    with pytest.raises(ParameterError, match="piezo.d31_m_per_v"):
        load(PiezoParams, {"d31_m_per_v": float("nan")})
