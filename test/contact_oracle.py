"""The contact law in numpy: the oracle of pliobot_sim/model/_contact_kernels.py.

The same formulas as the compiled kernels (Adams STEP, Eq. 31's normal force, mu(|v|), the
regularised Coulomb force), written over whole arrays as pliobot_sim.model.contact computed them
before the law was compiled once for the simulator and the model alike. test/model/test_contact.py
holds the kernels' entry points to them (to the bit where the operations are the same: fraction
1 or a power of two, which scales exactly); test/sim/reference_legs.py's leg oracles use them.
"""

from __future__ import annotations

import numpy as np

from pliobot_sim.model.contact import ContactParams


def power(x, e: float) -> np.ndarray:
    """x ** e element by element in Python floats, that is by the C library's pow, as the compiled
    kernels compute it; numpy's array power runs its own SIMD code, which differs from the C
    library's in the last bit for some arguments (~5 % of penetrations, measured)."""
    x = np.asarray(x, dtype=float)
    return np.array([v**e for v in x.ravel().tolist()]).reshape(x.shape)


def step(x, x0: float, h0: float, x1: float, h1: float) -> np.ndarray:
    """Adams STEP: h0 + (h1 - h0) D^2 (3 - 2 D), D = (x - x0)/(x1 - x0) clamped to [0, 1]."""
    d = np.minimum(np.maximum((np.asarray(x, dtype=float) - x0) / (x1 - x0), 0.0), 1.0)
    return h0 + (h1 - h0) * d * d * (3.0 - 2.0 * d)


def normal_force_n(
    penetration_m, penetration_rate_m_per_s, params: ContactParams, fraction: float = 1.0
):
    """Fn = fraction (k delta^e + STEP(delta, 0, 0, d, cmax) ddelta/dt), 0 if delta <= 0,
    never < 0."""
    delta = np.asarray(penetration_m, dtype=float)
    rate = np.asarray(penetration_rate_m_per_s, dtype=float)
    depth = np.maximum(delta, 0.0)
    damping = step(depth, 0.0, 0.0, params.damping_depth_m, params.damping_max_n_s_per_m)
    force = params.stiffness_si * power(depth, params.force_exponent) + damping * rate
    return fraction * np.where(delta > 0.0, np.maximum(force, 0.0), 0.0)


def friction_coefficient(speed_m_per_s, params: ContactParams) -> np.ndarray:
    """mu(|v|): STEP 0 -> mu_s on [0, vs], STEP mu_s -> mu_k on [vs, vt], mu_k beyond."""
    v = np.abs(np.asarray(speed_m_per_s, dtype=float))
    vs, vt = params.stiction_velocity_m_per_s, params.friction_velocity_m_per_s
    mu_s, mu_k = params.static_friction, params.kinetic_friction
    return np.where(v < vs, step(v, 0.0, 0.0, vs, mu_s), step(v, vs, mu_s, vt, mu_k))


def friction_force_n(
    tangential_velocity_m_per_s,
    normal_force,
    params: ContactParams,
    speed_floor_m_per_s: float = 0.0,
) -> np.ndarray:
    """-mu(|v|) Fn v / |v| (0 at v = 0); v shape (..., 2), Fn shape (...). With a floor > 0,
    v / max(|v|, floor), as the kernel divides."""
    v = np.asarray(tangential_velocity_m_per_s, dtype=float)
    fn = np.asarray(normal_force, dtype=float)
    speed = np.sqrt(v[..., 0] * v[..., 0] + v[..., 1] * v[..., 1])
    divisor = np.maximum(speed, speed_floor_m_per_s)
    scale = np.divide(
        friction_coefficient(speed, params) * fn,
        divisor,
        out=np.zeros(np.broadcast(speed, fn).shape),
        where=divisor > 0.0,
    )
    return -scale[..., None] * v
