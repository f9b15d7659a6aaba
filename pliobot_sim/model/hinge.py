"""Flexure hinge as a pseudo-rigid-body torsion spring (paper Section 2.2.2, Eqs. 7-10).

Each hinge is a thin polyimide flexure of length l, width w and thickness t between rigid links.
The PRBM places a torsion spring of stiffness k = E I / l at the flexure's centre, with two
equivalent links of length l/2 (Fig. 8).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from pliobot_msgs_py.params import (
    config_files,
    declared_in,
    from_params,
    load_params,
    param,
    require_positive,
)

HINGE_NAMES = ("E", "F", "O", "A1", "A2", "P", "H", "G")
"""The flexure hinges of one leg (Fig. 9, Table 3)."""


@dataclass(frozen=True)
@declared_in("hinges", "hinges")
class HingeParams:
    """Material and dimensions of the leg's flexure hinges (config/hinges.yaml)."""

    modulus_pa: float = param("The flexure film's Young's modulus E.", 0.0, low_open=True)
    thickness_m: float = param("The flexure film's thickness t.", 0.0, low_open=True)
    length_m: float = param(
        "The flexure's free length l between the rigid face sheets.", 0.0, low_open=True
    )
    width_e_m: float = param("The width w of hinge E.", 0.0, low_open=True)
    width_f_m: float = param("The width w of hinge F.", 0.0, low_open=True)
    width_o_m: float = param("The width w of hinge O.", 0.0, low_open=True)
    width_a1_m: float = param("The width w of hinge A1.", 0.0, low_open=True)
    width_a2_m: float = param("The width w of hinge A2.", 0.0, low_open=True)
    width_p_m: float = param("The width w of hinge P.", 0.0, low_open=True)
    width_h_m: float = param("The width w of hinge H.", 0.0, low_open=True)
    width_g_m: float = param("The width w of hinge G.", 0.0, low_open=True)

    def width_m(self, hinge: str) -> float:
        """Width of hinge `hinge` (one of HINGE_NAMES)."""
        if hinge not in HINGE_NAMES:
            raise ValueError(f"argument 'hinge' must be one of {HINGE_NAMES}, got {hinge!r}")
        return getattr(self, f"width_{hinge.lower()}_m")


def load_hinge_params(paths=None) -> HingeParams:
    """HingeParams from config/hinges.yaml (or the given parameter files)."""
    return from_params(HingeParams, load_params(paths or config_files("hinges")), "hinges")


def second_moment_m4(width_m: float, thickness_m: float) -> float:
    """I = w t^3 / 12 (Eq. 8)."""
    return (
        require_positive("width_m", width_m)
        * require_positive("thickness_m", thickness_m) ** 3
        / 12.0
    )


def torsional_stiffness_nm_per_rad(
    modulus_pa: float, width_m: float, thickness_m: float, length_m: float
) -> float:
    """k = E I / l (Eq. 9)."""
    return (
        require_positive("modulus_pa", modulus_pa)
        * second_moment_m4(width_m, thickness_m)
        / require_positive("length_m", length_m)
    )


def hinge_stiffness_nm_per_rad(params: HingeParams, hinge: str) -> float:
    """Stiffness of one named hinge from its documented dimensions (Eqs. 8-9)."""
    return torsional_stiffness_nm_per_rad(
        params.modulus_pa, params.width_m(hinge), params.thickness_m, params.length_m
    )


def hinge_stiffnesses_nm_per_rad(params: HingeParams) -> dict[str, float]:
    """{hinge name: k} for every hinge in HINGE_NAMES, the values the simulator's springs use."""
    return {name: hinge_stiffness_nm_per_rad(params, name) for name in HINGE_NAMES}


def prbm_angle_rad(
    moment_nm: float, modulus_pa: float, width_m: float, thickness_m: float, length_m: float
) -> float:
    """Pseudo-rigid-body angle thetaP = M l / (E I) = M / k under a bending moment (Eq. 7)."""
    moment_nm = float(moment_nm)
    if not math.isfinite(moment_nm):
        raise ValueError(f"argument 'moment_nm' must be finite, got {moment_nm!r}")
    return moment_nm / torsional_stiffness_nm_per_rad(modulus_pa, width_m, thickness_m, length_m)


def prbm_tip_offset_m(length_m: float, theta_rad: float) -> tuple[float, float]:
    """(lx, ly) = (l/2 (1 + cos thetaP), l/2 sin thetaP), the moving end of the hinge (Eq. 10)."""
    half = require_positive("length_m", length_m) / 2.0
    theta_rad = float(theta_rad)
    if not math.isfinite(theta_rad):
        raise ValueError(f"argument 'theta_rad' must be finite, got {theta_rad!r}")
    return half * (1.0 + math.cos(theta_rad)), half * math.sin(theta_rad)
