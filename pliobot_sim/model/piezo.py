"""Tapered piezoelectric bimorph actuator (paper Section 2.2.1, Eqs. 1-6).

Tip displacement under drive field E3 and an equivalent tip load F (Eq. 4):
    delta = 1/2 P(E3) lP^2 - C44 F lP^3 R(wr) / wnom
P(E3) is the free curvature from laminate theory (Eq. 3, reduced to one dimension: the beam's
Poisson terms C42, C45 are dropped), C44 the bending compliance per unit width, and R(wr) the
taper factor of a width varying linearly from w0 at the clamp to w_lP at the tip (Eq. 5, clean
form; R = integral_0^1 (1-s)^2 / (wr + 2 (1 - wr) s) ds, which is 1/3 for a rectangle).
Positive field bends the tip towards +delta; F > 0 opposes it. The simulator treats the actuator
as a prismatic joint whose stroke limit is `free_stroke_m` and whose series spring is
`series_stiffness_n_per_m`.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from pliobot_msgs_py.params import (
    ParameterError,
    config_files,
    declared_in,
    from_params,
    load_params,
    param,
    require_finite,
    require_positive,
)

_SERIES_BRANCH = 0.05
"""Below |1 - wr| = 0.05, R(wr) uses its Taylor series:
the closed form cancels O(1) terms to O(u^2)."""


@dataclass(frozen=True)
@declared_in("piezo", "piezo")
class PiezoParams:
    """Geometry and material of one bimorph actuator (config/piezo.yaml)."""

    length_m: float = param(
        "The bimorph's length lP from the clamp to the tip.", 0.0, low_open=True
    )
    root_width_m: float = param("The bimorph's width w0 at the clamped end.", 0.0, low_open=True)
    tip_width_m: float = param("The bimorph's width w_lP at the free end.", 0.0, low_open=True)
    piezo_layer_thickness_m: float = param(
        "The thickness of each of the two PZT layers.", 0.0, low_open=True
    )
    shim_thickness_m: float = param(
        "The thickness of the passive centre layer (0: a plain bimorph).", 0.0
    )
    shim_modulus_pa: float = param(
        "The Young's modulus of the passive centre layer.", 0.0, low_open=True
    )
    d31_m_per_v: float = param(
        "The magnitude of the PZT's transverse piezoelectric coefficient d31.", 0.0, low_open=True
    )
    modulus_pa: float = param("The PZT's Young's modulus E = 1 / s11E.", 0.0, low_open=True)
    max_field_v_per_m: float = param(
        "The largest drive field E3 the PZT is driven at.", 0.0, low_open=True
    )
    density_kg_per_m3: float = param("The actuator's mean density.", 0.0, low_open=True)

    @property
    def thickness_m(self) -> float:
        return 2.0 * self.piezo_layer_thickness_m + self.shim_thickness_m


def load_piezo_params(paths=None) -> PiezoParams:
    """PiezoParams from config/piezo.yaml (or the given parameter files)."""
    return from_params(PiezoParams, load_params(paths or config_files("piezo")), "piezo")


def width_ratios(root_width_m: float, tip_width_m: float) -> tuple[float, float]:
    """(wnom, wr) = ((w0 + w_lP)/2, w0/wnom) (Eq. 3)."""
    w0, w_tip = (
        require_positive("root_width_m", root_width_m),
        require_positive("tip_width_m", tip_width_m),
    )
    wnom = 0.5 * (w0 + w_tip)
    return wnom, w0 / wnom


def taper_factor(wr: float) -> float:
    """R(wr) (Eq. 5), with its series about wr = 1 where the closed form loses precision."""
    wr = require_finite("wr", wr)
    if not 0.0 < wr < 2.0:
        raise ParameterError(f"argument 'wr' = {wr!r} is outside (0, 2)")
    u = 1.0 - wr
    if abs(u) < _SERIES_BRANCH:
        # 4 u^2 R = (1+u)^2 sum u^2n/(2n+1) - (1+2u): coefficient of u^m is
        # 1/(m-1) + 1/(m+1) for even m >= 2 and 2/m for odd m >= 3.
        total = 0.0
        for m in range(20, 1, -1):
            c = 1.0 / (m - 1) + 1.0 / (m + 1) if m % 2 == 0 else 2.0 / m
            total = total * u + c
        return total / 4.0
    return (2.0 - wr) ** 2 / (8.0 * u**3) * math.log((2.0 - wr) / wr) - (3.0 - 2.0 * wr) / (
        4.0 * u**2
    )


def _laminate(params: PiezoParams) -> tuple[float, float, tuple[float, float]]:
    """(C41, C44, (N^P, M^P) per V/m) of the layup: PZT (-), shim, PZT (+), per unit width (Eq. 3).

    The two PZT layers strain oppositely (+-d31 E3), so N^P = 0 for this symmetric layup and
    P = C44 M^P; C41 is kept so an asymmetric layup would also be right.
    """
    half, core = params.thickness_m / 2.0, params.shim_thickness_m / 2.0
    layers = [
        (-half, -core, params.modulus_pa, -params.d31_m_per_v),
        (-core, core, params.shim_modulus_pa, 0.0),
        (core, half, params.modulus_pa, params.d31_m_per_v),
    ]
    abd = np.zeros((2, 2))
    n_p = m_p = 0.0
    for z0, z1, modulus, strain_per_field in layers:
        moments = np.array([z1 - z0, (z1**2 - z0**2) / 2.0, (z1**3 - z0**3) / 3.0])
        abd += modulus * np.array([[moments[0], moments[1]], [moments[1], moments[2]]])
        n_p += modulus * strain_per_field * moments[0]
        m_p += modulus * strain_per_field * moments[1]
    compliance = np.linalg.inv(abd)
    return float(compliance[1, 0]), float(compliance[1, 1]), (n_p, m_p)


def curvature_1_per_m(field_v_per_m: float, params: PiezoParams) -> float:
    """P(E3) = C41 N^P + C44 M^P, the free bending curvature at field E3 (Eq. 3)."""
    c41, c44, (n_p, m_p) = _laminate(params)
    return (c41 * n_p + c44 * m_p) * require_finite("field_v_per_m", field_v_per_m)


def bending_compliance_per_nm(params: PiezoParams) -> float:
    """C44, the laminate's bending compliance per unit width, 1/(N m) (Eq. 4)."""
    return _laminate(params)[1]


def free_displacement_m(field_v_per_m: float, params: PiezoParams) -> float:
    """delta = 1/2 P(E3) lP^2 with no load (Eq. 6)."""
    return 0.5 * curvature_1_per_m(field_v_per_m, params) * params.length_m**2


def series_compliance_m_per_n(params: PiezoParams) -> float:
    """C44 lP^3 R(wr) / wnom, tip displacement lost per newton of load (Eq. 4)."""
    wnom, wr = width_ratios(params.root_width_m, params.tip_width_m)
    return bending_compliance_per_nm(params) * params.length_m**3 * taper_factor(wr) / wnom


def series_stiffness_n_per_m(params: PiezoParams) -> float:
    """Tip force per tip displacement at constant field: the actuator's series spring."""
    return 1.0 / series_compliance_m_per_n(params)


def tip_displacement_m(field_v_per_m: float, force_n: float, params: PiezoParams) -> float:
    """Loaded tip displacement (Eq. 4); `force_n` > 0 opposes positive displacement."""
    return free_displacement_m(field_v_per_m, params) - series_compliance_m_per_n(
        params
    ) * require_finite("force_n", force_n)


def free_stroke_m(params: PiezoParams) -> float:
    """Free tip displacement at the maximum drive field: the actuator's stroke limit (+-)."""
    return free_displacement_m(params.max_field_v_per_m, params)


def blocked_force_n(params: PiezoParams, field_v_per_m: float | None = None) -> float:
    """Tip force that holds the tip at zero displacement (default: at the maximum field)."""
    field = params.max_field_v_per_m if field_v_per_m is None else field_v_per_m
    return free_displacement_m(field, params) * series_stiffness_n_per_m(params)


def field_for_displacement_v_per_m(
    displacement_m: float, force_n: float, params: PiezoParams
) -> float:
    """The drive field E3 that gives `displacement_m` under `force_n` (Eq. 4 inverted).

    Not clipped: compare |E3| with `params.max_field_v_per_m` to see whether it is reachable.
    """
    load = series_compliance_m_per_n(params) * require_finite("force_n", force_n)
    target = require_finite("displacement_m", displacement_m) + load
    return target / free_displacement_m(1.0, params)


def voltage_for_displacement_v(displacement_m: float, force_n: float, params: PiezoParams) -> float:
    """Drive voltage across one PZT layer (parallel-wired bimorph: E3 = V / t_layer)."""
    return (
        field_for_displacement_v_per_m(displacement_m, force_n, params)
        * params.piezo_layer_thickness_m
    )


def volume_m3(params: PiezoParams) -> float:
    """lP x wnom x total thickness (Table 4 gives 21.6 mm^3)."""
    return (
        params.length_m
        * width_ratios(params.root_width_m, params.tip_width_m)[0]
        * params.thickness_m
    )


def mass_kg(params: PiezoParams) -> float:
    """Volume x density (Table 4 gives 108 mg)."""
    return volume_m3(params) * params.density_kg_per_m3
