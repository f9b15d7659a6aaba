"""Foot-ground contact law (paper Section 2.2.4, Eqs. 24-36; Table 5), vectorised over corners.

Normal force (Eq. 31, in the Adams IMPACT form of docs/design.md 4.4):
    Fn = k delta^e + STEP(delta, 0, 0, d, cmax) * ddelta/dt,   Fn = 0 for delta <= 0, Fn >= 0
so damping ramps in over the first d of penetration and is zero at first touch. Tangential force
Ft = -mu(|v|) Fn v/|v| with mu blended by STEP from 0 (v = 0) to mu_s (vs) to mu_k (vt).

The simulator applies the law at the four corners of each rectangular foot (Eqs. 24-25), each
corner carrying `corner_fraction` of k and cmax. With the default 1/4 (tributary area), a flat foot
reproduces the surface contact of Eq. 36, F = k delta0^e. A two-corner line contact then gives
k delta^e / 2, whereas Eq. 35 gives kbar b^2 delta^e = k (b/a) delta^e: the paper's line law
treats the edge as a strip as wide as the foot, which no corner weighting can match together
with Eq. 36. Eqs. 33-36 are provided as closed forms for reference and testing.

The law itself is compiled once, in pliobot_sim.model._contact_kernels, which the simulator's
contact kernels call per corner; `step`, `normal_force_n`, `corner_normal_forces_n`,
`friction_coefficient` and `friction_force_n` here take arrays of any shape and call the same
kernels in a compiled loop, so what they return is what the simulator computes, to the bit.

Frames: REP 103 (x forward, y left, z up, ground at z = 0). The paper's pitch alpha (> 0 lifts the
front edge) and roll beta (> 0 lifts the right edge) are alpha = -pitch, beta = -roll here.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from pliobot_msgs_py.params import (
    ParameterError,
    config_files,
    declared_in,
    from_params,
    load_params,
    param,
    require_positive,
    require_range,
)
from pliobot_sim.model import _contact_kernels as kn

_CM = 0.01  # m per cm

CORNER_SIGNS = np.array([[-1.0, 1.0], [1.0, 1.0], [1.0, -1.0], [-1.0, -1.0]])
"""(x, y) signs of the corners P1 rear-left, P2 front-left, P3 front-right, P4 rear-right
(Eq. 24)."""


def _finite_array(name: str, value) -> np.ndarray:
    array = np.asarray(value, dtype=float)
    if not np.isfinite(array).all():
        raise ParameterError(f"argument '{name}' must be finite, got {value!r}")
    return array


def _flat(*arrays) -> tuple[tuple[int, ...], list[np.ndarray]]:
    """The broadcast shape of `arrays` and each, broadcast to it,
    as a flat contiguous float array."""
    full = np.broadcast_arrays(*(np.asarray(a, dtype=float) for a in arrays))
    return full[0].shape, [np.ascontiguousarray(a).ravel() for a in full]


@dataclass(frozen=True)
@declared_in("contact", "contact")
class ContactParams:
    """Table 5 in the paper's units, plus the assumed foot size; SI values derived on creation."""

    stiffness_n_per_cm_pow_e: float = param(
        "The contact stiffness k of Eq. 31, in the paper's units.", 0.0, low_open=True
    )
    force_exponent: float = param(
        "The force exponent e of Eq. 31 (at least 1, so that Fn' = 0 at first touch).", 1.0
    )
    damping_max_n_s_per_cm: float = param(
        "The largest contact damping cmax, reached at the penetration d.", 0.0, low_open=True
    )
    damping_depth_cm: float = param(
        "The penetration d over which the damping ramps in from zero to cmax.", 0.0, low_open=True
    )
    static_friction: float = param("The static friction coefficient mu_s.", 0.0, low_open=True)
    kinetic_friction: float = param("The kinetic friction coefficient mu_k, at most mu_s.", 0.0)
    stiction_velocity_cm_per_s: float = param(
        "The slip speed vs at which friction reaches mu_s.", 0.0, low_open=True
    )
    friction_velocity_cm_per_s: float = param(
        "The slip speed vt, above vs, beyond which friction is mu_k.", 0.0, low_open=True
    )
    foot_length_m: float = param("The foot pad's length a, along x.", 0.0, low_open=True)
    foot_width_m: float = param("The foot pad's width b, along y.", 0.0, low_open=True)
    corner_fraction: float = param(
        "The share of k and cmax that each of a foot's four corners carries.",
        0.0,
        1.0,
        low_open=True,
    )
    stiffness_si: float = field(init=False)  # N / m^e
    damping_max_n_s_per_m: float = field(init=False)
    damping_depth_m: float = field(init=False)
    stiction_velocity_m_per_s: float = field(init=False)
    friction_velocity_m_per_s: float = field(init=False)

    def __post_init__(self):
        require_range("contact.kinetic_friction", self.kinetic_friction, 0.0, self.static_friction)
        require_range(
            "contact.friction_velocity_cm_per_s",
            self.friction_velocity_cm_per_s,
            self.stiction_velocity_cm_per_s,
            low_open=True,
        )
        si = {
            "stiffness_si": self.stiffness_n_per_cm_pow_e / _CM**self.force_exponent,
            "damping_max_n_s_per_m": self.damping_max_n_s_per_cm / _CM,
            "damping_depth_m": self.damping_depth_cm * _CM,
            "stiction_velocity_m_per_s": self.stiction_velocity_cm_per_s * _CM,
            "friction_velocity_m_per_s": self.friction_velocity_cm_per_s * _CM,
        }
        for name, value in si.items():
            object.__setattr__(self, name, value)

    @property
    def stiffness_per_area_si(self) -> float:
        """kbar = k / (a b), N / m^(e+2) (Eq. 34)."""
        return self.stiffness_si / (self.foot_length_m * self.foot_width_m)


def load_contact_params(paths=None) -> ContactParams:
    """ContactParams from config/contact.yaml (or the given parameter files)."""
    return from_params(ContactParams, load_params(paths or config_files("contact")), "contact")


def step(x, x0: float, h0: float, x1: float, h1: float) -> np.ndarray:
    """Adams STEP: h0 + (h1 - h0) D^2 (3 - 2 D), D = (x - x0)/(x1 - x0) clamped to [0, 1]."""
    shape, (flat,) = _flat(x)
    out = np.empty(flat.size)
    kn.steps(flat, float(x0), float(h0), float(x1), float(h1), out)
    return out.reshape(shape)[()]


def normal_force_n(
    penetration_m, penetration_rate_m_per_s, params: ContactParams, fraction: float = 1.0
):
    """Fn = fraction k delta^e + STEP(delta, 0, 0, d, fraction cmax) ddelta/dt, 0 if delta <= 0,
    never < 0 (Eq. 31); arrays broadcast together. `fraction` scales k and cmax (a corner's
    share: contact.corner_fraction)."""
    delta = _finite_array("penetration_m", penetration_m)
    rate = _finite_array("penetration_rate_m_per_s", penetration_rate_m_per_s)
    shape, (delta, rate) = _flat(delta, rate)
    out = np.empty(delta.size)
    kn.normal_forces(
        delta,
        rate,
        fraction * params.stiffness_si,
        params.force_exponent,
        params.damping_depth_m,
        fraction * params.damping_max_n_s_per_m,
        out,
    )
    return out.reshape(shape)[()]


def foot_corner_heights_m(zc_m, pitch_rad, roll_rad, params: ContactParams) -> np.ndarray:
    """z of corners P1..P4, shape (..., 4): zc - x_i sin(pitch) + y_i sin(roll) (Eq. 25).

    Eq. 25 keeps the paper's small-tilt form (the exact rotation multiplies the roll term by
    cos(pitch)).
    """
    zc = _finite_array("zc_m", zc_m)[..., None]
    pitch = _finite_array("pitch_rad", pitch_rad)[..., None]
    roll = _finite_array("roll_rad", roll_rad)[..., None]
    x = CORNER_SIGNS[:, 0] * params.foot_length_m / 2.0
    y = CORNER_SIGNS[:, 1] * params.foot_width_m / 2.0
    return zc - x * np.sin(pitch) + y * np.sin(roll)


def corner_normal_forces_n(
    corner_z_m, corner_vz_m_per_s, params: ContactParams, ground_z_m: float = 0.0
):
    """Normal force at each corner from its height and vertical velocity (arrays of any shape)."""
    delta = ground_z_m - _finite_array("corner_z_m", corner_z_m)
    rate = -_finite_array("corner_vz_m_per_s", corner_vz_m_per_s)
    return normal_force_n(delta, rate, params, params.corner_fraction)


def friction_coefficient(speed_m_per_s, params: ContactParams) -> np.ndarray:
    """mu(|v|): STEP 0 -> mu_s on [0, vs], STEP mu_s -> mu_k on [vs, vt], mu_k beyond."""
    shape, (v,) = _flat(np.abs(_finite_array("speed_m_per_s", speed_m_per_s)))
    out = np.empty(v.size)
    kn.friction_coefficients(
        v,
        params.stiction_velocity_m_per_s,
        params.friction_velocity_m_per_s,
        params.static_friction,
        params.kinetic_friction,
        out,
    )
    return out.reshape(shape)[()]


def friction_force_n(
    tangential_velocity_m_per_s, normal_force, params: ContactParams
) -> np.ndarray:
    """Regularised Coulomb friction, -mu(|v|) Fn v / max(|v|, floor) (Eq. 31; the
    floor is _contact_kernels.SPEED_FLOOR_M_PER_S); v shape (..., 2), Fn shape (...) (broadcast with
    v's leading axes); the result has v's shape."""
    v = _finite_array("tangential_velocity_m_per_s", tangential_velocity_m_per_s)
    fn = _finite_array("normal_force", normal_force)
    if v.ndim == 0 or v.shape[-1] != 2:
        raise ParameterError(
            f"argument 'tangential_velocity_m_per_s' must have a last axis of 2 "
            f"(x, y), got shape {v.shape}"
        )
    shape, (vx, vy, fn) = _flat(v[..., 0], v[..., 1], fn)
    out = np.empty((fn.size, 2))
    kn.friction_forces(
        np.column_stack((vx, vy)),
        fn,
        params.stiction_velocity_m_per_s,
        params.friction_velocity_m_per_s,
        params.static_friction,
        params.kinetic_friction,
        out,
    )
    return out.reshape(shape + (2,))


def static_penetration_m(load_n: float, params: ContactParams) -> float:
    """Resting depth of a flat foot under `load_n`: k delta^e = F, delta = (F/k)^(1/e) (Eq. 36)."""
    load_n = float(_finite_array("load_n", load_n))
    require_range("load_n", load_n, 0.0)
    return (load_n / params.stiffness_si) ** (1.0 / params.force_exponent)


def line_contact_depth_m(tilt_rad: float, foot_length_m: float) -> float:
    """delta_max = a/2 |sin alpha|, the depth of the edge in line contact (Eq. 33)."""
    tilt = float(_finite_array("tilt_rad", tilt_rad))
    return require_positive("foot_length_m", foot_length_m) / 2.0 * abs(math.sin(tilt))


def line_contact_force_n(depth_m: float, edge_length_m: float, params: ContactParams) -> float:
    """Fn = delta_max^e kbar L^2 for an edge of length L at uniform depth (Eq. 35, L = b).

    Eq. 35's extracted text reads "kbar b 2": the integral of Eq. 34, kbar b delta^e over b, gives
    b^2 (kbar in N/cm^(e+2) times cm^e cm^2 is newtons; "b/2" would not be a force).
    """
    depth = max(float(_finite_array("depth_m", depth_m)), 0.0)
    length = require_positive("edge_length_m", edge_length_m)
    return depth**params.force_exponent * params.stiffness_per_area_si * length**2


def surface_contact_force_n(depth_m: float, params: ContactParams) -> float:
    """Fn = kbar delta0^e a b for the whole sole at uniform depth (Eq. 36)."""
    depth = max(float(_finite_array("depth_m", depth_m)), 0.0)
    return (
        params.stiffness_per_area_si
        * depth**params.force_exponent
        * params.foot_length_m
        * params.foot_width_m
    )
