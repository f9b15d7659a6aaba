"""The foot-ground contact law (pliobot_sim.model.contact), compiled (numba): one function a
formula.

Both leg models' contact sub-steps (pliobot_sim/legs/_contact_kernel.py, the compliant legs;
_rigid_kernel.py, the rigid legs) and contact.py's entry points call these, so the normal law,
the friction coefficient and the frame plate's contact exist once:

- `step`: Adams STEP, the blend both laws ramp by.
- `ground_law(depth, k, e, d, cmax)` -> (k depth^e, STEP(depth, 0, 0, d, cmax), its slope) and
  `normal_force(spring, damping, rate)`: Eq. 31's normal force, never pulling. The law comes in
  these two parts because the rigid legs take the damping implicitly between them.
- `friction_coefficient`: mu(|v|), STEP 0 -> mu_s on [0, vs], mu_s -> mu_k on [vs, vt];
  `sliding_friction_coefficient` the same, at least mu_k (a corner that slides);
  `friction_force`: the regularised Coulomb force -mu(|v|) Fn v / |v|.
- `frame_plate_wrench`: the frame plate's corners on the ground (Eq. 31, its damping bounded,
  kinetic friction), added to a wrench.
- `rotate`, `add_wrench`, `py_hypot` (CPython's math.hypot, to the bit): the arithmetic the
  kernels share.
- `steps`, `normal_forces`, `friction_coefficients`, `friction_forces`: loops over flat arrays
  that contact.py's array entry points call.

All compiled IEEE-strict (no fastmath: no reassociation, no FMA contraction), so a kernel that
calls them computes what a Python oracle in the same operations computes, to the last bit
(test/sim/test_sim_kernel.py; test/contact_oracle.py is the numpy form contact.py had).

The ground's constants, as both leg kernels read them from their `prm` array (indices P_*;
legs.base.ground_constants fills them): per-corner stiffness and damping (the foot's k and cmax
times contact.corner_fraction), the exponent, the damping depth, mu_s, mu_k, vs, vt, and the
stick anchor's spring and damper. The first call compiles (seconds, once: `cache=True` keeps the
machine code in the git-ignored __pycache__ next to this file).
"""

from __future__ import annotations

import math

from numba import njit

# prm[0:GROUND_SIZE] indices
P_KF = 0  # corner normal stiffness, corner_fraction * k (N / m^e), Eq. 31
P_EX = 1  # force exponent e
P_DD = 2  # damping depth d (m)
P_CM = 3  # corner damping cmax, corner_fraction * cmax (N s / m)
P_MU_S = 4  # static friction coefficient
P_MU_K = 5  # kinetic friction coefficient
P_VS = 6  # stiction velocity (m/s)
P_VT = 7  # friction transition velocity (m/s)
P_KS = 8  # ground stick spring per corner (N/m)
P_CS = 9  # ground stick damper per corner (N s/m)
GROUND_SIZE = 10
"""The ground's constants fill prm[0:GROUND_SIZE] in both leg kernels
(legs.base.ground_constants)."""

SPEED_FLOOR_M_PER_S = 1e-12
"""The least slip speed `friction_force` divides by: below it the force's direction is v / 1e-12
(its size, mu(|v|) Fn |v| / 1e-12, then vanishes with |v|)."""


@njit(cache=True)
def _dl_mul(x, y):
    """x * y as hi + lo exactly (Dekker's product; numba does not contract, so it is exact)."""
    z = x * y
    c = 134217729.0 * x
    hx = c - (c - x)
    tx = x - hx
    c = 134217729.0 * y
    hy = c - (c - y)
    ty = y - hy
    zz = ((hx * hy - z) + hx * ty + tx * hy) + tx * ty
    return z, zz


@njit(cache=True)
def py_hypot(a, b):
    """CPython 3.11's math.hypot(a, b) to the last bit (vector_norm: lossless scaling and
    squaring, one differential correction), for finite or non-finite a, b."""
    x0, x1 = abs(a), abs(b)
    mx = 0.0
    nan = False
    if x0 != x0:
        nan = True
    elif x0 > mx:
        mx = x0
    if x1 != x1:
        nan = True
    elif x1 > mx:
        mx = x1
    if math.isinf(mx):
        return mx
    if nan:
        return math.nan
    if mx == 0.0:
        return mx
    outer = 1.0
    max_e = math.frexp(mx)[1]
    if max_e < -1023:  # subnormals: scaled up to normals first (CPython recurses once)
        dbl_min = 2.2250738585072014e-308
        x0, x1, mx, outer = x0 / dbl_min, x1 / dbl_min, mx / dbl_min, dbl_min
        max_e = math.frexp(mx)[1]
    scale = math.ldexp(1.0, -max_e)
    csum, frac1, frac2 = 1.0, 0.0, 0.0
    for x in (x0 * scale, x1 * scale):
        hi, lo = _dl_mul(x, x)
        s = csum + hi  # dl_fast_sum(csum, hi)
        frac2 += hi - (s - csum)
        csum = s
        frac1 += lo
    h = math.sqrt(csum - 1.0 + (frac1 + frac2))
    hi, lo = _dl_mul(-h, h)
    s = csum + hi
    frac2 += hi - (s - csum)
    csum = s
    frac1 += lo
    x = csum - 1.0 + (frac1 + frac2)
    h += x / (2.0 * h)
    return outer * (h / scale)


@njit(cache=True)
def step(x, x0, h0, x1, h1):
    """Adams STEP: h0 + (h1 - h0) D^2 (3 - 2 D), D = (x - x0) / (x1 - x0) clamped to [0, 1]."""
    d = min(max((x - x0) / (x1 - x0), 0.0), 1.0)
    return h0 + (h1 - h0) * d * d * (3.0 - 2.0 * d)


@njit(cache=True)
def ground_law(depth, k, e, d, cmax):
    """Eq. 31's two terms at a penetration `depth` (m): (spring k depth^e, damping
    STEP(depth, 0, 0, d, cmax), the damping's slope d STEP / d depth), all 0 for depth <= 0.
    k (N / m^e) and cmax (N s / m) are the point's own (a corner's: the foot's times
    contact.corner_fraction)."""
    if not depth > 0.0:
        return 0.0, 0.0, 0.0
    x = depth / d
    slope = 6.0 * cmax * x * (1.0 - x) / d if x < 1.0 else 0.0
    return k * depth**e, step(depth, 0.0, 0.0, d, cmax), slope


@njit(cache=True)
def normal_force(spring, damping, rate):
    """Eq. 31's normal force from `ground_law`'s terms and the penetration rate (m/s):
    spring + damping rate, or 0 where that would pull."""
    f = spring + damping * rate
    return f if f > 0.0 else 0.0


@njit(cache=True)
def friction_coefficient(speed, vs, vt, mu_s, mu_k):
    """mu(speed) for speed >= 0 (m/s): STEP 0 -> mu_s on [0, vs], STEP mu_s -> mu_k on [vs, vt],
    mu_k beyond (to rounding: mu_s + (mu_k - mu_s))."""
    if speed < vs:
        return step(speed, 0.0, 0.0, vs, mu_s)
    return step(speed, vs, mu_s, vt, mu_k)


@njit(cache=True)
def sliding_friction_coefficient(speed, vs, vt, mu_s, mu_k):
    """The friction coefficient of a sliding corner at slip `speed`: mu(speed), at least mu_k."""
    mu = friction_coefficient(speed, vs, vt, mu_s, mu_k)
    return mu if mu > mu_k else mu_k


@njit(cache=True)
def friction_force(vx, vy, fn, vs, vt, mu_s, mu_k):
    """The regularised Coulomb force (tx, ty) = -mu(|v|) fn v / max(|v|, SPEED_FLOOR_M_PER_S) of
    a point sliding at (vx, vy) (m/s) under the normal force fn (N), |v| = sqrt(vx^2 + vy^2)."""
    speed = math.sqrt(vx * vx + vy * vy)
    scale = friction_coefficient(speed, vs, vt, mu_s, mu_k) * fn / max(speed, SPEED_FLOOR_M_PER_S)
    return -scale * vx, -scale * vy


@njit(cache=True)
def rotate(rot, x, y, z):
    """R (x, y, z) for the row-major rotation 9-tuple `rot` (pybullet's getMatrixFromQuaternion)."""
    r00, r01, r02, r10, r11, r12, r20, r21, r22 = rot
    return r00 * x + r01 * y + r02 * z, r10 * x + r11 * y + r12 * z, r20 * x + r21 * y + r22 * z


@njit(cache=True)
def add_wrench(w, ax, ay, az, fx, fy, fz):
    """The wrench w = (force, moment) 6-tuple plus the force f applied at the arm a: (F + f,
    M + a x f)."""
    return (
        w[0] + fx,
        w[1] + fy,
        w[2] + fz,
        w[3] + (ay * fz - az * fy),
        w[4] + (az * fx - ax * fz),
        w[5] + (ax * fy - ay * fx),
    )


@njit(cache=True)
def frame_plate_wrench(w, rot, pz, lin, ang, box, dt, prm, mass):
    """The wrench w (6-tuple, world, moment about the centre of mass) plus the forces of the frame
    plate's corners in the ground, one corner after the other: Eq. 31 with each corner's damping
    at most m / (n dt) for the n corners (all n at once stop the robot's fall within the sub-step,
    never reverse it: the bound keeps the explicit sub-step stable), kinetic friction mu(|v|)
    (`friction_force`); a tipped robot rests on its frame instead of falling through the ground.

    Args: `rot` the base's rotation (row-major 9-tuple), `pz` its centre of mass height (m),
    `lin`, `ang` its velocity and angular velocity (world 3-tuples), `box` (n, 3) the corners
    (body frame, from the centre of mass), `dt` the sub-step (s), `prm` the ground's constants
    (P_*), `mass` the robot's (kg)."""
    vx, vy, vz = lin
    wx, wy, wz = ang
    kf, ex, dd, cm = prm[P_KF], prm[P_EX], prm[P_DD], prm[P_CM]
    mu_s, mu_k, vs, vt = prm[P_MU_S], prm[P_MU_K], prm[P_VS], prm[P_VT]
    n = box.shape[0]
    c_bound = mass / (float(n) * dt)
    for b in range(n):
        ax, ay, az = rotate(rot, box[b, 0], box[b, 1], box[b, 2])
        depth = -(pz + az)
        if depth <= 0.0:
            continue
        cvx = vx + (wy * az - wz * ay)  # v + omega x r
        cvy = vy + (wz * ax - wx * az)
        cvz = vz + (wx * ay - wy * ax)
        spring, damping, _ = ground_law(depth, kf, ex, dd, cm)
        fn = normal_force(spring, min(damping, c_bound), -cvz)
        if fn <= 0.0:
            continue
        tx, ty = friction_force(cvx, cvy, fn, vs, vt, mu_s, mu_k)
        w = add_wrench(w, ax, ay, az, tx, ty, fn)
    return w


@njit(cache=True)
def steps(x, x0, h0, x1, h1, out):
    """out[i] = step(x[i], x0, h0, x1, h1) over flat arrays."""
    for i in range(x.size):
        out[i] = step(x[i], x0, h0, x1, h1)


@njit(cache=True)
def normal_forces(depth, rate, k, e, d, cmax, out):
    """out[i] = Eq. 31's normal force at depth[i], rate[i] (ground_law, normal_force), flat
    arrays."""
    for i in range(depth.size):
        spring, damping, _ = ground_law(depth[i], k, e, d, cmax)
        out[i] = normal_force(spring, damping, rate[i])


@njit(cache=True)
def friction_coefficients(speed, vs, vt, mu_s, mu_k, out):
    """out[i] = friction_coefficient(speed[i], ...) over flat arrays."""
    for i in range(speed.size):
        out[i] = friction_coefficient(speed[i], vs, vt, mu_s, mu_k)


@njit(cache=True)
def friction_forces(v, fn, vs, vt, mu_s, mu_k, out):
    """out[i] = friction_force(v[i, 0], v[i, 1], fn[i], ...) for v, out (n, 2) and fn (n,)."""
    for i in range(fn.size):
        out[i, 0], out[i, 1] = friction_force(v[i, 0], v[i, 1], fn[i], vs, vt, mu_s, mu_k)
