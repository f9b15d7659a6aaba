"""The compliant legs' contact sub-step, compiled (numba): the hot path of the default model.

`substep_compliant` is one sub-step of legs.compliant: the soles' force balance on their legs, the
corners' Eq. 31 normal and friction law, the frame plate's corners. It is the pure-Python
oracle in test/sim/reference_legs.py written over plain arrays, in the same operations and order,
compiled IEEE-strict, so the two agree to the last bit (test/sim/test_sim_kernel.py; docs/model.md
section 6 says what keeps them so). `py_hypot` is CPython's math.hypot, which numba's libm call
is not.

Arrays (all float64 unless said; `corner` rows are the 16 sole corners, foot-major):

- `prm` (P_SIZE,): constants, indices P_* below.
- `feet_tick` (4, 8), `leg_wrench` (6,): the legs' motion over the tick (legs._motion_kernels).
- `box` (8, 3): the frame plate's corners, body frame.
- state, updated in place: `corner` (16, 7) = anchor x, y | sole x, y | leg deflection q x, y |
  slip speed (world); `flags` (16, 2) uint8 0 / 1 = anchored, sliding; `foot_e` (4,) the soles' rise e.
- outputs, overwritten: `corner_fn` (16,), `corner_ft` (16, 2) world, `foot_wrench` (4, 6) per
  foot force and moment about D (world).

The first call compiles (seconds, once: `cache=True` keeps the machine code in the git-ignored
__pycache__ next to this file).
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from pliobot_sim._bullet_rotation import rotation

# prm indices
P_KF = 0          # corner normal stiffness, corner_fraction * k (N / m^e), Eq. 31
P_EX = 1          # force exponent e
P_DD = 2          # damping depth d (m)
P_CM = 3          # corner damping cmax, corner_fraction * cmax (N s / m)
P_MU_S = 4
P_MU_K = 5
P_VS = 6          # stiction velocity (m/s)
P_VT = 7          # friction transition velocity (m/s)
P_KS = 8          # ground stick spring per corner (N/m)
P_CS = 9          # ground stick damper per corner (N s/m)
GROUND_SIZE = 10
"""prm[0:GROUND_SIZE]: the ground's constants, the same in the rigid legs' kernel (legs.base.ground_constants)."""
P_KX = 10         # leg fore-aft stiffness per corner, k_x / 4 (N/m)
P_CX = 11         # leg fore-aft damping per corner, c_x / 4 (N s/m)
P_KZ = 12         # leg vertical stiffness per foot (N/m)
P_CZ = 13         # leg vertical damping per foot (N s/m)
P_REACH = 14      # the sole's half-diagonal (m)
P_MASS = 15       # total mass (kg), bounds the frame corners' damping
P_SX = 16         # 4 corner x offsets in the sole (m), P_SX .. P_SX + 3
P_SY = 20         # 4 corner y offsets
P_SIZE = 24

_NEWTON_MAX = 60

SCRATCH_FIELDS = [("arms", np.float64, (4, 3)), ("d0", np.float64, (4,)), ("vels", np.float64, (4, 5)),
                  ("rates", np.float64, (4,)), ("live", np.uint8, (4,)), ("fs", np.float64, (4,))]
"""A sole's scratch in `substep_compliant` (its four corners' arms, depths, velocities, rates,
whether each is in the ground, and forces), fields of the leg model's record, so that a sub-step
allocates nothing."""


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
        s = csum + hi                     # dl_fast_sum(csum, hi)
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
def _sole_off_ground(i, flags, corner_fn, corner_ft, foot_wrench):
    """Foot i carries nothing this sub-step: its corners lose their anchors and forces."""
    for j in range(4 * i, 4 * i + 4):
        flags[j, 0] = False
        corner_fn[j] = 0.0
        corner_ft[j, 0] = 0.0
        corner_ft[j, 1] = 0.0
    for c in range(6):
        foot_wrench[i, c] = 0.0


@njit(cache=True)
def substep_compliant(pos, lin, ang, orn, tau, dt, prm, feet_tick, leg_wrench, box, corner, flags, foot_e,
                      corner_fn, corner_ft, foot_wrench, pen, arms, d0, vels, rates, live, fs):
    """One sub-step's contact wrench of the compliant legs (legs.compliant; docs/model.md): Eq. 31
    per corner, the sole's force balance by bracketed Newton, the stick anchor / mu(|v|) tangential
    law in series with the leg, the frame plate's corners.

    Args:
        pos, lin, ang: the base's centre of mass, velocity and angular velocity (world, 3-tuples).
        orn: the base's orientation (x, y, z, w), pybullet's; its rotation is Bullet's own
            (pliobot_sim._bullet_rotation, the bits of pybullet's getMatrixFromQuaternion).
        tau: time into the tick (s); dt: the sub-step (s).
        pen: the largest sole penetration so far this tick (m).
        The arrays as in the module docstring; `arms` .. `fs` scratch (SCRATCH_FIELDS).

    Returns:
        ((fx, fy, fz), (mx, my, mz), pen, newton_iterations, work): the force at the base's centre
        of mass and the moment about it (world; tuples, as pybullet takes them), the updated
        largest penetration, the most Newton iterations any sole took, and the power
        -sum f . R v_rel of the prescribed feet (W).
    """
    r00, r01, r02, r10, r11, r12, r20, r21, r22 = rotation(orn)
    px, py, pz = pos
    vx, vy, vz = lin
    wx, wy, wz = ang
    lf0, lf1, lf2 = leg_wrench[0], leg_wrench[1], leg_wrench[2]
    lm0, lm1, lm2 = leg_wrench[3], leg_wrench[4], leg_wrench[5]
    fx = r00 * lf0 + r01 * lf1 + r02 * lf2
    fy = r10 * lf0 + r11 * lf1 + r12 * lf2
    fz = r20 * lf0 + r21 * lf1 + r22 * lf2
    mx = r00 * lm0 + r01 * lm1 + r02 * lm2
    my = r10 * lm0 + r11 * lm1 + r12 * lm2
    mz = r20 * lm0 + r21 * lm1 + r22 * lm2
    reach = prm[P_REACH]
    ks, cs, mu_s, mu_k, vs, vt = prm[P_KS], prm[P_CS], prm[P_MU_S], prm[P_MU_K], prm[P_VS], prm[P_VT]
    kx = prm[P_KX]
    inv_dt = 1.0 / dt
    cdt = cs * inv_dt
    cxdt = prm[P_CX] * inv_dt
    inv_den = 1.0 / (kx + cxdt + ks + cdt)
    inv_kxc = 1.0 / (kx + cxdt)
    czdt = prm[P_CZ] * inv_dt
    kz = prm[P_KZ]
    relax = czdt / (kz + czdt)
    kf, ex, dd, cm = prm[P_KF], prm[P_EX], prm[P_DD], prm[P_CM]
    newton_max = 0
    work = 0.0
    for i in range(4):
        k4 = 4 * i
        d0x, d0y, d0z = feet_tick[i, 0], feet_tick[i, 1], feet_tick[i, 2]
        ddx, ddy, ddz = feet_tick[i, 3], feet_tick[i, 4], feet_tick[i, 5]
        bx, by, bz = d0x + ddx * tau, d0y + ddy * tau, d0z + ddz * tau
        dax = r00 * bx + r01 * by + r02 * bz
        day = r10 * bx + r11 * by + r12 * bz
        daz = r20 * bx + r21 * by + r22 * bz
        if pz + daz > reach:  # the whole sole is in the air (the rise e only lifts it)
            foot_e[i] *= relax
            _sole_off_ground(i, flags, corner_fn, corner_ft, foot_wrench)
            continue
        phi = feet_tick[i, 6] + feet_tick[i, 7] * tau
        om = feet_tick[i, 7]
        cph, sph = math.cos(phi), math.sin(phi)
        hi = -math.inf
        for j in range(4):
            sx = prm[P_SX + j]
            cbx, cby, cbz = bx + sx * cph, by + prm[P_SY + j], bz + sx * sph
            az = r20 * cbx + r21 * cby + r22 * cbz
            arms[j, 0] = r00 * cbx + r01 * cby + r02 * cbz
            arms[j, 1] = r10 * cbx + r11 * cby + r12 * cbz
            arms[j, 2] = az
            d0[j] = -(pz + az)
            if d0[j] > hi:
                hi = d0[j]
        # the sole's normal force balance (bracketed Newton) on [e_free, max d0]
        e_prev = foot_e[i]
        e_free = e_prev * czdt / (kz + czdt)
        if hi <= e_free:  # the sole is above the ground: it relaxes freely
            foot_e[i] = e_free
            _sole_off_ground(i, flags, corner_fn, corner_ft, foot_wrench)
            continue
        rprev = e_prev * inv_dt
        for j in range(4):
            live[j] = d0[j] > e_free
            if not live[j]:
                continue
            sx = prm[P_SX + j]
            ax, ay, az = arms[j, 0], arms[j, 1], arms[j, 2]
            # corner velocity: base COM + omega x r + R (prescribed foot velocity in the body)
            rvx, rvz = ddx - sx * sph * om, ddz + sx * cph * om
            ux = r00 * rvx + r01 * ddy + r02 * rvz
            uy = r10 * rvx + r11 * ddy + r12 * rvz
            uz = r20 * rvx + r21 * ddy + r22 * rvz
            vels[j, 0] = vx + wy * az - wz * ay + ux
            vels[j, 1] = vy + wz * ax - wx * az + uy
            vels[j, 2] = ux
            vels[j, 3] = uy
            vels[j, 4] = uz
            rates[j] = rprev - (vz + wx * ay - wy * ax + uz)
        lo = e_free
        e = e_prev if lo < e_prev < hi else 0.5 * (lo + hi)
        for j in range(4):
            fs[j] = 0.0
        it = _NEWTON_MAX
        for n in range(_NEWTON_MAX):
            fsum = 0.0
            slope = 0.0
            for j in range(4):
                if not live[j]:
                    continue
                p = d0[j] - e
                f = 0.0
                if p > 0.0:
                    x = p / dd
                    if x < 1.0:
                        cc = cm * x * x * (3.0 - 2.0 * x)
                        dcc = 6.0 * cm * x * (1.0 - x) / dd
                    else:
                        cc, dcc = cm, 0.0
                    sp = kf * p ** ex
                    rate = rates[j] - e * inv_dt
                    f = sp + cc * rate
                    if f > 0.0:
                        fsum += f
                        slope += ex * sp / p + cc * inv_dt + dcc * rate
                    else:
                        f = 0.0
                fs[j] = f
            g = kz * e + czdt * (e - e_prev) - fsum
            if -1e-10 < g < 1e-10:
                it = n
                break
            if g > 0.0:
                hi = e
            else:
                lo = e
            gp = kz + czdt + slope
            e_new = e - g / gp if gp > 0.0 else -1.0
            if not lo < e_new < hi:
                e_new = 0.5 * (lo + hi)
            if hi - lo < 1e-15:
                e = e_new
                it = n
                break
            e = e_new
        if it > newton_max:
            newton_max = it
        for j in range(4):
            corner_fn[k4 + j] = fs[j]
        foot_e[i] = e
        sfx = sfy = sfz = smx = smy = smz = 0.0
        for j in range(4):
            kj = k4 + j
            fn = corner_fn[kj]
            depth = d0[j] - e
            if depth > pen:
                pen = depth
            if fn <= 0.0:
                flags[kj, 0] = False
                corner_ft[kj, 0] = 0.0
                corner_ft[kj, 1] = 0.0
                continue
            ax, ay, az = arms[j, 0], arms[j, 1], arms[j, 2]
            cx, cy = px + ax, py + ay              # the nominal corner (rigid-leg sole), world
            ux, uy, uz = vels[j, 2], vels[j, 3], vels[j, 4]
            if not flags[kj, 0]:  # touch-down: sole at the nominal corner, stuck there
                corner[kj, 0] = cx
                corner[kj, 1] = cy
                corner[kj, 2] = cx
                corner[kj, 3] = cy
                corner[kj, 4] = 0.0
                corner[kj, 5] = 0.0
                flags[kj, 0] = True
                flags[kj, 1] = False
                corner[kj, 6] = 0.0
            ax0, ay0 = corner[kj, 0], corner[kj, 1]
            s0x, s0y = corner[kj, 2], corner[kj, 3]
            dl0, dl1 = corner[kj, 4], corner[kj, 5]
            # massless sole corner s = n + q between the leg (kx, cx on q) and the ground's stick
            # spring ks + damper cs (to the anchor a), backward Euler
            qx = (cxdt * dl0 + ks * (ax0 - cx) + cdt * (s0x - cx)) * inv_den
            qy = (cxdt * dl1 + ks * (ay0 - cy) + cdt * (s0y - cy)) * inv_den
            sx_, sy_ = cx + qx, cy + qy
            tx, ty = kx * qx + cxdt * (qx - dl0), kx * qy + cxdt * (qy - dl1)
            mag = py_hypot(tx, ty)
            if (flags[kj, 1] and corner[kj, 6] >= vt) or mag > mu_s * fn:
                # slides: mu(|v_slip|) Fn along the trial force (return mapping), anchor dragged
                speed = corner[kj, 6]
                if not flags[kj, 1]:
                    f0 = mu_k * fn / mag
                    speed = py_hypot(cx + (f0 * tx + cxdt * dl0) * inv_kxc - s0x,
                                     cy + (f0 * ty + cxdt * dl1) * inv_kxc - s0y) * inv_dt
                if speed < vs:
                    d = speed / vs
                    mu = mu_s * d * d * (3.0 - 2.0 * d)
                elif speed < vt:
                    d = (speed - vs) / (vt - vs)
                    mu = mu_s + (mu_k - mu_s) * d * d * (3.0 - 2.0 * d)
                else:
                    mu = mu_k
                if mu < mu_k:
                    mu = mu_k
                scale = mu * fn / mag
                tx, ty = scale * tx, scale * ty
                qx, qy = (tx + cxdt * dl0) * inv_kxc, (ty + cxdt * dl1) * inv_kxc
                sx_, sy_ = cx + qx, cy + qy
                corner[kj, 0] = sx_ + tx / ks
                corner[kj, 1] = sy_ + ty / ks
                corner[kj, 6] = py_hypot(sx_ - s0x, sy_ - s0y) * inv_dt
                flags[kj, 1] = True
            else:
                flags[kj, 1] = False
            corner[kj, 2] = sx_
            corner[kj, 3] = sy_
            corner[kj, 4] = qx
            corner[kj, 5] = qy
            corner_ft[kj, 0] = tx
            corner_ft[kj, 1] = ty
            work -= tx * ux + ty * uy + fn * uz
            sfx += tx
            sfy += ty
            sfz += fn
            smx += ay * fn - az * ty
            smy += az * tx - ax * fn
            smz += ax * ty - ay * tx
        fx += sfx
        fy += sfy
        fz += sfz
        mx += smx
        my += smy
        mz += smz
        foot_wrench[i, 0] = sfx
        foot_wrench[i, 1] = sfy
        foot_wrench[i, 2] = sfz
        # moment about D = sum r_j x f_j - r_D x F
        foot_wrench[i, 3] = smx - (day * sfz - daz * sfy)
        foot_wrench[i, 4] = smy - (daz * sfx - dax * sfz)
        foot_wrench[i, 5] = smz - (dax * sfy - day * sfx)
    # the frame plate's corners: same normal law (damping bounded for implicit-Euler stability),
    # kinetic friction mu(|v|) (contact.friction_coefficient)
    c_bound = prm[P_MASS] / (8.0 * dt)
    for b in range(box.shape[0]):
        bx, by, bz = box[b, 0], box[b, 1], box[b, 2]
        az = r20 * bx + r21 * by + r22 * bz
        depth = -(pz + az)
        if depth <= 0.0:
            continue
        ax = r00 * bx + r01 * by + r02 * bz
        ay = r10 * bx + r11 * by + r12 * bz
        cvx = vx + wy * az - wz * ay
        cvy = vy + wz * ax - wx * az
        cvz = vz + wx * ay - wy * ax
        x = min(depth / dd, 1.0)
        cc = min(cm * x * x * (3.0 - 2.0 * x), c_bound)
        fn = kf * depth ** ex - cc * cvz
        if fn <= 0.0:
            continue
        speed = py_hypot(cvx, cvy)
        if speed < vs:  # STEP(v, 0, 0, vs, mu_s)
            d = min(max(speed / vs, 0.0), 1.0)
            mu = 0.0 + mu_s * d * d * (3.0 - 2.0 * d)
        else:           # STEP(v, vs, mu_s, vt, mu_k)
            d = min(max((speed - vs) / (vt - vs), 0.0), 1.0)
            mu = mu_s + (mu_k - mu_s) * d * d * (3.0 - 2.0 * d)
        scale = mu * fn / max(speed, 1e-12)
        tx, ty = -scale * cvx, -scale * cvy
        fx += tx
        fy += ty
        fz += fn
        mx += ay * fn - az * ty
        my += az * tx - ax * fn
        mz += ax * ty - ay * tx
    return (fx, fy, fz), (mx, my, mz), pen, newton_max, work


@njit(cache=True)
def substep_record(pos, lin, ang, orn, tau, dt, motion, legs):
    """`substep_compliant` over the records of the legs' motion (legs.motion.LegMotion) and of the
    compliant legs (legs.compliant.CompliantLegs: the arrays above, `foot_e` its field `sole_rise`,
    SCRATCH_FIELDS, and the tick's `pen`, the run's `newton` and `work`, which it updates).
    Returns the wrench on the base, ((fx, fy, fz), (mx, my, mz))."""
    m, w = motion[0], legs[0]
    force, torque, pen, newton, work = substep_compliant(
        pos, lin, ang, orn, tau, dt, w.prm, m.feet_tick, m.leg_wrench, w.box, w.corner, w.flags, w.sole_rise,
        w.corner_fn, w.corner_ft, w.foot_wrench, w.pen, w.arms, w.d0, w.vels, w.rates, w.live, w.fs)
    w.pen = pen
    if newton > w.newton:
        w.newton = newton
    w.work += work * dt
    return force, torque
