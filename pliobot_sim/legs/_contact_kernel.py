"""The compliant legs' contact sub-step, compiled (numba): the hot path of the default model.

`substep_compliant` is one sub-step of legs.compliant: the soles' force balance on their legs, the
corners' Eq. 31 normal and friction law, the frame plate's corners. It is the pure-Python
oracle in test/sim/reference_legs.py written over plain arrays, in the same operations and order,
compiled IEEE-strict, so the two agree to the last bit (test/sim/test_sim_kernel.py; docs/model.md
section 6 says what keeps them so). The contact law itself (Eq. 31's terms and normal force,
mu(|v|), the frame plate's corners) and `py_hypot`, CPython's math.hypot, which numba's libm call
is not, are pliobot_sim.model._contact_kernels', which the rigid legs' kernel calls too, as it
calls `leg_reaction` and `sole_off_ground` here.

Arrays (all float64 unless said; `corner` rows are the 16 sole corners, foot-major):

- `prm` (P_SIZE,): constants, indices P_* below.
- `feet_tick` (4, 8), `leg_wrench` (6,): the legs' motion over the tick (legs._motion_kernels).
- `box` (8, 3): the frame plate's corners, body frame.
- state, updated in place: `corner` (16, 7) = anchor x, y | sole x, y | leg deflection q x, y |
  slip speed (world); `flags` (16, 2) uint8 0 / 1 = anchored, sliding; `foot_e` (4,) the soles'
  rise e.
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
from pliobot_sim.model._contact_kernels import (
    GROUND_SIZE,
    P_CM,
    P_CS,
    P_DD,
    P_EX,
    P_KF,
    P_KS,
    P_MU_K,
    P_MU_S,
    P_VS,
    P_VT,
    add_wrench,
    frame_plate_wrench,
    ground_law,
    normal_force,
    py_hypot,
    rotate,
    sliding_friction_coefficient,
)

# prm indices: the ground's (P_KF .. P_CS, GROUND_SIZE) are the model's (model._contact_kernels)
P_KX = GROUND_SIZE  # leg fore-aft stiffness per corner, k_x / 4 (N/m)
P_CX = P_KX + 1  # leg fore-aft damping per corner, c_x / 4 (N s/m)
P_KZ = P_KX + 2  # leg vertical stiffness per foot (N/m)
P_CZ = P_KX + 3  # leg vertical damping per foot (N s/m)
P_REACH = P_KX + 4  # the sole's half-diagonal (m)
P_MASS = P_KX + 5  # total mass (kg), bounds the frame corners' damping
P_SX = P_KX + 6  # 4 corner x offsets in the sole (m), P_SX .. P_SX + 3
P_SY = P_SX + 4  # 4 corner y offsets
P_SIZE = P_SY + 4

_NEWTON_MAX = 60

SCRATCH_FIELDS = [
    ("arms", np.float64, (4, 3)),
    ("d0", np.float64, (4,)),
    ("vels", np.float64, (4, 5)),
    ("rates", np.float64, (4,)),
    ("live", np.uint8, (4,)),
    ("fs", np.float64, (4,)),
]
"""A sole's scratch in `substep_compliant` (its four corners' arms, depths, velocities, rates,
whether each is in the ground, and forces), fields of the leg model's record, so that a sub-step
allocates nothing."""


@njit(cache=True)
def sole_off_ground(i, flags, corner_fn, corner_ft, foot_wrench):
    """Foot i carries nothing this sub-step: its corners lose their anchors and forces."""
    for j in range(4 * i, 4 * i + 4):
        flags[j, 0] = False
        corner_fn[j] = 0.0
        corner_ft[j, 0] = 0.0
        corner_ft[j, 1] = 0.0
    for c in range(6):
        foot_wrench[i, c] = 0.0


@njit(cache=True)
def leg_reaction(rot, leg_wrench):
    """The legs' reaction on the base (legs._motion_kernels' `leg_wrench`, body frame) as a wrench
    in the world: (R f, R m), a 6-tuple."""
    fx, fy, fz = rotate(rot, leg_wrench[0], leg_wrench[1], leg_wrench[2])
    mx, my, mz = rotate(rot, leg_wrench[3], leg_wrench[4], leg_wrench[5])
    return fx, fy, fz, mx, my, mz


@njit(cache=True)
def substep_compliant(
    pos,
    lin,
    ang,
    orn,
    tau,
    dt,
    prm,
    feet_tick,
    leg_wrench,
    box,
    corner,
    flags,
    foot_e,
    corner_fn,
    corner_ft,
    foot_wrench,
    pen,
    arms,
    d0,
    vels,
    rates,
    live,
    fs,
):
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
    rot = rotation(orn)
    px, py, pz = pos
    vx, vy, vz = lin
    wx, wy, wz = ang
    w = leg_reaction(rot, leg_wrench)
    reach = prm[P_REACH]
    ks, cs, mu_s, mu_k, vs, vt = (
        prm[P_KS],
        prm[P_CS],
        prm[P_MU_S],
        prm[P_MU_K],
        prm[P_VS],
        prm[P_VT],
    )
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
        dax, day, daz = rotate(rot, bx, by, bz)
        if pz + daz > reach:  # the whole sole is in the air (the rise e only lifts it)
            foot_e[i] *= relax
            sole_off_ground(i, flags, corner_fn, corner_ft, foot_wrench)
            continue
        phi = feet_tick[i, 6] + feet_tick[i, 7] * tau
        om = feet_tick[i, 7]
        cph, sph = math.cos(phi), math.sin(phi)
        hi = -math.inf
        for j in range(4):
            sx = prm[P_SX + j]
            arms[j, 0], arms[j, 1], arms[j, 2] = rotate(
                rot, bx + sx * cph, by + prm[P_SY + j], bz + sx * sph
            )
            d0[j] = -(pz + arms[j, 2])
            if d0[j] > hi:
                hi = d0[j]
        # the sole's normal force balance (bracketed Newton) on [e_free, max d0]
        e_prev = foot_e[i]
        e_free = e_prev * czdt / (kz + czdt)
        if hi <= e_free:  # the sole is above the ground: it relaxes freely
            foot_e[i] = e_free
            sole_off_ground(i, flags, corner_fn, corner_ft, foot_wrench)
            continue
        rprev = e_prev * inv_dt
        for j in range(4):
            live[j] = d0[j] > e_free
            if not live[j]:
                continue
            sx = prm[P_SX + j]
            ax, ay, az = arms[j, 0], arms[j, 1], arms[j, 2]
            # corner velocity: base COM + omega x r + R (prescribed foot velocity in the body)
            ux, uy, uz = rotate(rot, ddx - sx * sph * om, ddy, ddz + sx * cph * om)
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
                sp, cc, dcc = ground_law(p, kf, ex, dd, cm)
                rate = rates[j] - e * inv_dt
                f = normal_force(sp, cc, rate)
                if f > 0.0:
                    fsum += f
                    slope += ex * sp / p + cc * inv_dt + dcc * rate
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
        s = (0.0, 0.0, 0.0, 0.0, 0.0, 0.0)  # the sole's force and moment about the centre of mass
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
            cx, cy = px + ax, py + ay  # the nominal corner (rigid-leg sole), world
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
                    speed = (
                        py_hypot(
                            cx + (f0 * tx + cxdt * dl0) * inv_kxc - s0x,
                            cy + (f0 * ty + cxdt * dl1) * inv_kxc - s0y,
                        )
                        * inv_dt
                    )
                scale = sliding_friction_coefficient(speed, vs, vt, mu_s, mu_k) * fn / mag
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
            s = add_wrench(s, ax, ay, az, tx, ty, fn)
        w = (w[0] + s[0], w[1] + s[1], w[2] + s[2], w[3] + s[3], w[4] + s[4], w[5] + s[5])
        foot_wrench[i, 0] = s[0]
        foot_wrench[i, 1] = s[1]
        foot_wrench[i, 2] = s[2]
        # moment about D = sum r_j x f_j - r_D x F
        foot_wrench[i, 3] = s[3] - (day * s[2] - daz * s[1])
        foot_wrench[i, 4] = s[4] - (daz * s[0] - dax * s[2])
        foot_wrench[i, 5] = s[5] - (dax * s[1] - day * s[0])
    w = frame_plate_wrench(w, rot, pz, lin, ang, box, dt, prm, prm[P_MASS])
    return (w[0], w[1], w[2]), (w[3], w[4], w[5]), pen, newton_max, work


@njit(cache=True)
def substep_record(pos, lin, ang, orn, tau, dt, motion, legs):
    """`substep_compliant` over the records of the legs' motion (legs.motion.LegMotion) and of the
    compliant legs (legs.compliant.CompliantLegs: the arrays above, `foot_e` its field `sole_rise`,
    SCRATCH_FIELDS, and the tick's `pen`, the run's `newton` and `work`, which it updates).
    Returns the wrench on the base, ((fx, fy, fz), (mx, my, mz))."""
    m, w = motion[0], legs[0]
    force, torque, pen, newton, work = substep_compliant(
        pos,
        lin,
        ang,
        orn,
        tau,
        dt,
        w.prm,
        m.feet_tick,
        m.leg_wrench,
        w.box,
        w.corner,
        w.flags,
        w.sole_rise,
        w.corner_fn,
        w.corner_ft,
        w.foot_wrench,
        w.pen,
        w.arms,
        w.d0,
        w.vels,
        w.rates,
        w.live,
        w.fs,
    )
    w.pen = pen
    if newton > w.newton:
        w.newton = newton
    w.work += work * dt
    return force, torque
