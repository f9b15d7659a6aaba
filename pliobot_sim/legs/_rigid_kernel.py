"""The rigid legs' contact sub-step, compiled (numba): the paper's prescribed legs (legs.rigid).

`substep_rigid` is one sub-step of legs.rigid: the 16 sole corners (the soles exactly where the
legs' kinematics put them), Eq. 31's normal force with its damping taken by backward Euler over
the rigid robot (`implicit_normal_velocity`: the 4 x 4 system of the push-through identity,
solved by Gaussian elimination with partial pivoting), the stick anchor / mu(|v|) tangential law,
and the frame plate's corners with kinetic friction. Its numpy form is test/sim/reference_legs.py's
NumpyRigidLegs (the production path until 2026-12-17), in the same operations; numpy's matmuls
and its 4 x 4 solve go through the BLAS and LAPACK, which sum in their own order (with FMA where
the CPU has it), so the two agree to rounding, not to the bit (test/sim/test_sim_kernel.py states
the tolerance over whole runs; docs/decisions.md#compiled-tick).

Arrays (float64 unless said; corners foot-major, 4 per foot):

- `prm` (R_SIZE,): constants, indices R_* below; `sx`, `sy` (4,) the corners' offsets in the sole.
- `feet_tick` (4, 8), `leg_wrench` (6,): the legs' motion over the tick (legs._motion_kernels).
- `box` (8, 3): the frame plate's corners, body frame.
- state, updated in place: `anchor` (16, 2) the stick anchors (world xy); `flags` (16, 2) uint8
  0 / 1 = anchored, sliding.
- outputs, overwritten: `corner_fn` (16,), `corner_ft` (16, 2) world, `foot_wrench` (4, 6) per
  foot force and moment about D (world).
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from pliobot_sim._bullet_rotation import rotation

# prm[0:GROUND_SIZE]: the ground's constants, laid out as the compliant kernel's (P_KF .. P_CS)
from pliobot_sim.legs._contact_kernel import (GROUND_SIZE, P_CM as R_CM, P_CS as R_CS,
                                              P_DD as R_DD, P_EX as R_EX, P_KF as R_KF, P_KS as R_KS,
                                              P_MU_K as R_MU_K, P_MU_S as R_MU_S, P_VS as R_VS,
                                              P_VT as R_VT)

R_MASS = GROUND_SIZE  # total mass (kg)
R_G = R_MASS + 1      # gravity (m/s^2)
R_ISM = R_G + 1       # 1 / sqrt(m), then 1 / sqrt(I_x), 1 / sqrt(I_y), 1 / sqrt(I_z): R_ISM .. R_ISM + 3
R_SIZE = R_ISM + 4


@njit(cache=True)
def _mu(speed, vs, vt, mu_s, mu_k):
    """contact.friction_coefficient: STEP 0 -> mu_s on [0, vs], STEP mu_s -> mu_k beyond."""
    if speed < vs:
        d = min(max((speed - 0.0) / (vs - 0.0), 0.0), 1.0)
        return 0.0 + (mu_s - 0.0) * d * d * (3.0 - 2.0 * d)
    d = min(max((speed - vs) / (vt - vs), 0.0), 1.0)
    return mu_s + (mu_k - mu_s) * d * d * (3.0 - 2.0 * d)


@njit(cache=True)
def implicit_normal_velocity(arm, rot, vz, spring, c, dt, prm, out):
    """Corner normal velocities v+ (16,) at the end of the sub-step, the damping taken implicitly
    (legs.rigid.RigidLegs's docstring): U_i = [1/sqrt(m), (R^T (r_i x z)) / sqrt(I)],
    b = v + dt (U U^T spring - g), (I + dt U^T C U) y = U^T C b, v+ = b - dt U y."""
    u = np.empty((16, 4))
    i0, i1, i2, i3 = prm[R_ISM], prm[R_ISM + 1], prm[R_ISM + 2], prm[R_ISM + 3]
    for k in range(16):
        ax, ay = arm[k, 0], arm[k, 1]            # r x z = (ay, -ax, 0), times R (row vector)
        u[k, 0] = i0
        u[k, 1] = (ay * rot[0] - ax * rot[3]) * i1
        u[k, 2] = (ay * rot[1] - ax * rot[4]) * i2
        u[k, 3] = (ay * rot[2] - ax * rot[5]) * i3
    uts = np.zeros(4)
    for k in range(16):
        for j in range(4):
            uts[j] += u[k, j] * spring[k]
    b = np.empty(16)
    g = prm[R_G]
    for k in range(16):
        b[k] = vz[k] + dt * ((u[k, 0] * uts[0] + u[k, 1] * uts[1] + u[k, 2] * uts[2] + u[k, 3] * uts[3]) - g)
    a = np.zeros((4, 5))                         # [I + dt U^T C U | U^T C b]
    for k in range(16):
        ck = c[k]
        if ck == 0.0:
            continue
        for i in range(4):
            cui = ck * u[k, i]
            for j in range(4):
                a[i, j] += cui * u[k, j]
            a[i, 4] += cui * b[k]
    for i in range(4):
        for j in range(4):
            a[i, j] *= dt
        a[i, i] += 1.0
    for col in range(4):                         # Gaussian elimination, partial pivoting
        p = col
        for r in range(col + 1, 4):
            if abs(a[r, col]) > abs(a[p, col]):
                p = r
        if p != col:
            for j in range(5):
                a[col, j], a[p, j] = a[p, j], a[col, j]
        for r in range(col + 1, 4):
            f = a[r, col] / a[col, col]
            for j in range(col, 5):
                a[r, j] -= f * a[col, j]
    y = np.empty(4)
    for i in range(3, -1, -1):
        s = a[i, 4]
        for j in range(i + 1, 4):
            s -= a[i, j] * y[j]
        y[i] = s / a[i, i]
    for k in range(16):
        out[k] = b[k] - dt * (u[k, 0] * y[0] + u[k, 1] * y[1] + u[k, 2] * y[2] + u[k, 3] * y[3])


@njit(cache=True)
def substep_rigid(pos, lin, ang, orn, tau, dt, prm, sx, sy, feet_tick, leg_wrench, box, anchor, flags,
                  corner_fn, corner_ft, foot_wrench, pen):
    """One sub-step's wrench on the body of the rigid legs: ((fx, fy, fz), (mx, my, mz), pen, 0,
    work), the force at the base's centre of mass and the moment about it (world), the deepest
    sole corner so far this tick (`pen` in), no Newton iterations (the soles do not deflect), and
    the actuators' power on the ground, -sum f . R v_rel (W), as substep_compliant returns them.
    Arguments as in the module docstring; `pos`, `lin`, `ang` the base's state (world 3-tuples),
    `rot` its rotation (row-major 9-tuple), `tau` the time into the tick (s)."""
    rot = rotation(orn)
    r00, r01, r02, r10, r11, r12, r20, r21, r22 = rot
    px, py, pz = pos
    vx, vy, vz = lin
    wx, wy, wz = ang
    kf, ex, dd, cm = prm[R_KF], prm[R_EX], prm[R_DD], prm[R_CM]
    mu_s, mu_k, vs, vt, ks, cs = prm[R_MU_S], prm[R_MU_K], prm[R_VS], prm[R_VT], prm[R_KS], prm[R_CS]
    arm = np.empty((16, 3))
    rel = np.empty((16, 3))                      # corner offset from D, world
    cvel = np.empty((16, 3))
    uw = np.empty((16, 3))                       # the corner's prescribed velocity on the body, world
    depth = np.empty(16)
    touching = False
    for i in range(4):
        d0x, d0y, d0z = feet_tick[i, 0], feet_tick[i, 1], feet_tick[i, 2]
        ddx, ddy, ddz = feet_tick[i, 3], feet_tick[i, 4], feet_tick[i, 5]
        dphi = feet_tick[i, 7]
        phi = feet_tick[i, 6] + dphi * tau
        cph, sph = math.cos(phi), math.sin(phi)
        for j in range(4):
            k = 4 * i + j
            s = sx[j]
            # the sole turns with the lower leg about the hinge axis (-y): x -> x cos(phi) + z sin(phi)
            rbx, rby, rbz = s * cph, sy[j], s * sph
            rrx, rrz = -s * sph * dphi, s * cph * dphi
            cbx, cby, cbz = (d0x + ddx * tau) + rbx, (d0y + ddy * tau) + rby, (d0z + ddz * tau) + rbz
            ax = cbx * r00 + cby * r01 + cbz * r02
            ay = cbx * r10 + cby * r11 + cbz * r12
            az = cbx * r20 + cby * r21 + cbz * r22
            arm[k, 0], arm[k, 1], arm[k, 2] = ax, ay, az
            rel[k, 0] = rbx * r00 + rby * r01 + rbz * r02
            rel[k, 1] = rbx * r10 + rby * r11 + rbz * r12
            rel[k, 2] = rbx * r20 + rby * r21 + rbz * r22
            ux, uy, uz = ddx + rrx, ddy + 0.0, ddz + rrz
            uw[k, 0] = ux * r00 + uy * r01 + uz * r02
            uw[k, 1] = ux * r10 + uy * r11 + uz * r12
            uw[k, 2] = ux * r20 + uy * r21 + uz * r22
            cvel[k, 0] = (vx + (wy * az - wz * ay)) + uw[k, 0]
            cvel[k, 1] = (vy + (wz * ax - wx * az)) + uw[k, 1]
            cvel[k, 2] = (vz + (wx * ay - wy * ax)) + uw[k, 2]
            depth[k] = -(az + pz)
            if depth[k] > 0.0:
                touching = True
    lf0, lf1, lf2 = leg_wrench[0], leg_wrench[1], leg_wrench[2]
    lm0, lm1, lm2 = leg_wrench[3], leg_wrench[4], leg_wrench[5]
    fx = r00 * lf0 + r01 * lf1 + r02 * lf2
    fy = r10 * lf0 + r11 * lf1 + r12 * lf2
    fz = r20 * lf0 + r21 * lf1 + r22 * lf2
    mx = r00 * lm0 + r01 * lm1 + r02 * lm2
    my = r10 * lm0 + r11 * lm1 + r12 * lm2
    mz = r20 * lm0 + r21 * lm1 + r22 * lm2
    # the frame plate's corners: Eq. 31's normal law, damping bounded (implicit-Euler), mu(|v|)
    c_bound = prm[R_MASS] / (8.0 * dt)
    for b in range(box.shape[0]):
        bx, by, bz = box[b, 0], box[b, 1], box[b, 2]
        az = bx * r20 + by * r21 + bz * r22
        if not az + pz < 0.0:
            continue
        ax = bx * r00 + by * r01 + bz * r02
        ay = bx * r10 + by * r11 + bz * r12
        bvx = vx + (wy * az - wz * ay)
        bvy = vy + (wz * ax - wx * az)
        bvz = vz + (wx * ay - wy * ax)
        dep = -(az + pz)
        x = min(dep / dd, 1.0)
        cc = min(cm * x * x * (3.0 - 2.0 * x), c_bound)
        fn = max(kf * dep ** ex - cc * bvz, 0.0)
        speed = math.sqrt(bvx * bvx + bvy * bvy)
        scale = _mu(speed, vs, vt, mu_s, mu_k) * fn / max(speed, 1e-12)
        tx, ty = -scale * bvx, -scale * bvy
        fx += tx
        fy += ty
        fz += fn
        mx += ay * fn - az * ty
        my += az * tx - ax * fn
        mz += ax * ty - ay * tx
    if not touching:
        for k in range(16):
            flags[k, 0] = False
            corner_fn[k] = 0.0
            corner_ft[k, 0] = 0.0
            corner_ft[k, 1] = 0.0
        for i in range(4):
            for c in range(6):
                foot_wrench[i, c] = 0.0
        return (fx, fy, fz), (mx, my, mz), pen, 0, 0.0
    spring = np.empty(16)
    damping = np.empty(16)
    for k in range(16):
        dpos = max(depth[k], 0.0)
        spring[k] = kf * dpos ** ex
        d = min(max(dpos / dd, 0.0), 1.0)
        damping[k] = cm * d * d * (3.0 - 2.0 * d)
    vz_next = np.empty(16)
    implicit_normal_velocity(arm, rot, cvel[:, 2], spring, damping, dt, prm, vz_next)
    for k in range(16):
        if depth[k] > pen:
            pen = depth[k]
    work = 0.0
    for i in range(4):
        sfx = sfy = sfz = smx = smy = smz = 0.0
        qmx = qmy = qmz = 0.0                    # the moment about D
        for j in range(4):
            k = 4 * i + j
            fn = max(spring[k] - damping[k] * vz_next[k], 0.0) if depth[k] > 0.0 else 0.0
            corner_fn[k] = fn
            tx = ty = 0.0
            if fn > 0.0:
                cx, cy = arm[k, 0] + px, arm[k, 1] + py
                cvx, cvy = cvel[k, 0], cvel[k, 1]
                if not flags[k, 0]:              # a new contact: anchored where it touched
                    anchor[k, 0], anchor[k, 1] = cx, cy
                    flags[k, 1] = False
                tx = -ks * (cx - anchor[k, 0]) - cs * cvx
                ty = -ks * (cy - anchor[k, 1]) - cs * cvy
                mag = math.sqrt(tx * tx + ty * ty)
                speed = math.sqrt(cvx * cvx + cvy * cvy)
                # a sliding corner keeps sliding (the paper's mu(|v|)) until |v| < vt
                if mag > mu_s * fn or (flags[k, 1] and speed >= vt):
                    mu = max(_mu(speed, vs, vt, mu_s, mu_k), mu_k)
                    if speed > 0.0:
                        dx, dy = -cvx / speed, -cvy / speed
                    else:
                        dx, dy = tx / mag, ty / mag
                    tx, ty = mu * fn * dx, mu * fn * dy
                    anchor[k, 0], anchor[k, 1] = cx + tx / ks, cy + ty / ks
                    flags[k, 1] = True
                else:
                    flags[k, 1] = False
                flags[k, 0] = True
            else:
                flags[k, 0] = False
                flags[k, 1] = False
            corner_ft[k, 0], corner_ft[k, 1] = tx, ty
            work -= tx * uw[k, 0] + ty * uw[k, 1] + fn * uw[k, 2]
            ax, ay, az = arm[k, 0], arm[k, 1], arm[k, 2]
            sfx += tx
            sfy += ty
            sfz += fn
            smx += ay * fn - az * ty
            smy += az * tx - ax * fn
            smz += ax * ty - ay * tx
            qx, qy, qz = rel[k, 0], rel[k, 1], rel[k, 2]
            qmx += qy * fn - qz * ty
            qmy += qz * tx - qx * fn
            qmz += qx * ty - qy * tx
        foot_wrench[i, 0], foot_wrench[i, 1], foot_wrench[i, 2] = sfx, sfy, sfz
        foot_wrench[i, 3], foot_wrench[i, 4], foot_wrench[i, 5] = qmx, qmy, qmz
        fx += sfx
        fy += sfy
        fz += sfz
        mx += smx
        my += smy
        mz += smz
    return (fx, fy, fz), (mx, my, mz), pen, 0, work


@njit(cache=True)
def substep_record(pos, lin, ang, orn, tau, dt, motion, legs):
    """`substep_rigid` over the records of the legs' motion (legs.motion.LegMotion) and of the
    rigid legs (legs.rigid.RigidLegs: the arrays above and the tick's `pen` and the run's `work`,
    which it updates). Returns the wrench on the base, ((fx, fy, fz), (mx, my, mz))."""
    m, w = motion[0], legs[0]
    force, torque, pen, _, work = substep_rigid(pos, lin, ang, orn, tau, dt, w.prm, w.sx, w.sy, m.feet_tick,
                                                m.leg_wrench, w.box, w.anchor, w.flags, w.corner_fn, w.corner_ft,
                                                w.foot_wrench, w.pen)
    w.pen = pen
    w.work += work * dt
    return force, torque
