"""The rigid legs' contact sub-step, compiled (numba): the paper's prescribed legs (legs.rigid).

`substep_rigid` is one sub-step of legs.rigid: the 16 sole corners (the soles exactly where the
legs' kinematics put them), Eq. 31's normal force with its damping taken by backward Euler over
the rigid robot (`implicit_normal_velocity`: the 4 x 4 system of the push-through identity,
solved by Gaussian elimination with partial pivoting), the stick anchor / mu(|v|) tangential law,
and the frame plate's corners with kinetic friction. The contact law itself (Eq. 31's terms and
normal force, mu(|v|), the frame plate) is pliobot_sim.model._contact_kernels', as the compliant
kernel's; the legs' reaction and a foot's lift-off are the compliant kernel's. Its numpy form is
test/sim/reference_legs.py's NumpyRigidLegs (the production path before this kernel), in the same
operations; numpy's matmuls and its 4 x 4 solve go through the BLAS and LAPACK, which sum in their
own order (with FMA where the CPU has it), so the two agree to rounding, not to the bit
(test/sim/test_sim_kernel.py states the tolerance over whole runs; docs/decisions.md#compiled-tick).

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
from pliobot_sim.legs._contact_kernel import leg_reaction, sole_off_ground

# prm[0:GROUND_SIZE]: the ground's constants, as in the compliant kernel (P_KF .. P_CS)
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
    rotate,
    sliding_friction_coefficient,
)

R_MASS = GROUND_SIZE  # total mass (kg)
R_G = R_MASS + 1  # gravity (m/s^2)
R_ISM = R_G + 1  # 1 / sqrt(m), then 1 / sqrt(I_x), 1 / sqrt(I_y), 1 / sqrt(I_z): R_ISM .. R_ISM + 3
R_SIZE = R_ISM + 4


@njit(cache=True)
def implicit_normal_velocity(arm, rot, vz, spring, c, dt, prm, out):
    """Corner normal velocities v+ (16,) at the end of the sub-step, the damping taken implicitly
    (legs.rigid.RigidLegs's docstring): U_i = [1/sqrt(m), (R^T (r_i x z)) / sqrt(I)],
    b = v + dt (U U^T spring - g), (I + dt U^T C U) y = U^T C b, v+ = b - dt U y."""
    u = np.empty((16, 4))
    i0, i1, i2, i3 = prm[R_ISM], prm[R_ISM + 1], prm[R_ISM + 2], prm[R_ISM + 3]
    for k in range(16):
        ax, ay = arm[k, 0], arm[k, 1]  # r x z = (ay, -ax, 0), times R (row vector)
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
        b[k] = vz[k] + dt * (
            (u[k, 0] * uts[0] + u[k, 1] * uts[1] + u[k, 2] * uts[2] + u[k, 3] * uts[3]) - g
        )
    a = np.zeros((4, 5))  # [I + dt U^T C U | U^T C b]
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
    for col in range(4):  # Gaussian elimination, partial pivoting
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
def substep_rigid(
    pos,
    lin,
    ang,
    orn,
    tau,
    dt,
    prm,
    sx,
    sy,
    feet_tick,
    leg_wrench,
    box,
    anchor,
    flags,
    corner_fn,
    corner_ft,
    foot_wrench,
    pen,
):
    """One sub-step's wrench on the body of the rigid legs: ((fx, fy, fz), (mx, my, mz), pen, 0,
    work), the force at the base's centre of mass and the moment about it (world), the deepest
    sole corner so far this tick (`pen` in), no Newton iterations (the soles do not deflect), and
    the actuators' power on the ground, -sum f . R v_rel (W), as substep_compliant returns them.
    Arguments as in the module docstring; `pos`, `lin`, `ang` the base's state (world 3-tuples),
    `rot` its rotation (row-major 9-tuple), `tau` the time into the tick (s)."""
    rot = rotation(orn)
    px, py, pz = pos
    vx, vy, vz = lin
    wx, wy, wz = ang
    kf, ex, dd, cm = prm[P_KF], prm[P_EX], prm[P_DD], prm[P_CM]
    mu_s, mu_k, vs, vt, ks, cs = (
        prm[P_MU_S],
        prm[P_MU_K],
        prm[P_VS],
        prm[P_VT],
        prm[P_KS],
        prm[P_CS],
    )
    arm = np.empty((16, 3))
    rel = np.empty((16, 3))  # corner offset from D, world
    cvel = np.empty((16, 3))
    uw = np.empty((16, 3))  # the corner's prescribed velocity on the body, world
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
            # the sole turns with the lower leg about the hinge axis (-y):
            # x -> x cos(phi) + z sin(phi)
            rbx, rby, rbz = s * cph, sy[j], s * sph
            rrx, rrz = -s * sph * dphi, s * cph * dphi
            cbx, cby, cbz = (
                (d0x + ddx * tau) + rbx,
                (d0y + ddy * tau) + rby,
                (d0z + ddz * tau) + rbz,
            )
            ax, ay, az = rotate(rot, cbx, cby, cbz)
            arm[k, 0], arm[k, 1], arm[k, 2] = ax, ay, az
            rel[k, 0], rel[k, 1], rel[k, 2] = rotate(rot, rbx, rby, rbz)
            uw[k, 0], uw[k, 1], uw[k, 2] = rotate(rot, ddx + rrx, ddy + 0.0, ddz + rrz)
            cvel[k, 0] = (vx + (wy * az - wz * ay)) + uw[k, 0]
            cvel[k, 1] = (vy + (wz * ax - wx * az)) + uw[k, 1]
            cvel[k, 2] = (vz + (wx * ay - wy * ax)) + uw[k, 2]
            depth[k] = -(az + pz)
            if depth[k] > 0.0:
                touching = True
    w = leg_reaction(rot, leg_wrench)
    w = frame_plate_wrench(w, rot, pz, lin, ang, box, dt, prm, prm[R_MASS])
    if not touching:
        for i in range(4):
            sole_off_ground(i, flags, corner_fn, corner_ft, foot_wrench)
        return (w[0], w[1], w[2]), (w[3], w[4], w[5]), pen, 0, 0.0
    spring = np.empty(16)
    damping = np.empty(16)
    for k in range(16):
        spring[k], damping[k], _ = ground_law(depth[k], kf, ex, dd, cm)
    vz_next = np.empty(16)
    implicit_normal_velocity(arm, rot, cvel[:, 2], spring, damping, dt, prm, vz_next)
    for k in range(16):
        if depth[k] > pen:
            pen = depth[k]
    work = 0.0
    for i in range(4):
        sw = (0.0, 0.0, 0.0, 0.0, 0.0, 0.0)  # the sole's force and moment about the centre of mass
        qw = sw  # and about D
        for j in range(4):
            k = 4 * i + j
            fn = normal_force(spring[k], damping[k], -vz_next[k])
            corner_fn[k] = fn
            tx = ty = 0.0
            if fn > 0.0:
                cx, cy = arm[k, 0] + px, arm[k, 1] + py
                cvx, cvy = cvel[k, 0], cvel[k, 1]
                if not flags[k, 0]:  # a new contact: anchored where it touched
                    anchor[k, 0], anchor[k, 1] = cx, cy
                    flags[k, 1] = False
                tx = -ks * (cx - anchor[k, 0]) - cs * cvx
                ty = -ks * (cy - anchor[k, 1]) - cs * cvy
                mag = math.sqrt(tx * tx + ty * ty)
                speed = math.sqrt(cvx * cvx + cvy * cvy)
                # a sliding corner keeps sliding (the paper's mu(|v|)) until |v| < vt
                if mag > mu_s * fn or (flags[k, 1] and speed >= vt):
                    mu = sliding_friction_coefficient(speed, vs, vt, mu_s, mu_k)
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
            sw = add_wrench(sw, arm[k, 0], arm[k, 1], arm[k, 2], tx, ty, fn)
            qw = add_wrench(qw, rel[k, 0], rel[k, 1], rel[k, 2], tx, ty, fn)
        foot_wrench[i, 0], foot_wrench[i, 1], foot_wrench[i, 2] = sw[0], sw[1], sw[2]
        foot_wrench[i, 3], foot_wrench[i, 4], foot_wrench[i, 5] = qw[3], qw[4], qw[5]
        w = (w[0] + sw[0], w[1] + sw[1], w[2] + sw[2], w[3] + sw[3], w[4] + sw[4], w[5] + sw[5])
    return (w[0], w[1], w[2]), (w[3], w[4], w[5]), pen, 0, work


@njit(cache=True)
def substep_record(pos, lin, ang, orn, tau, dt, motion, legs):
    """`substep_rigid` over the records of the legs' motion (legs.motion.LegMotion) and of the
    rigid legs (legs.rigid.RigidLegs: the arrays above and the tick's `pen` and the run's `work`,
    which it updates). Returns the wrench on the base, ((fx, fy, fz), (mx, my, mz))."""
    m, w = motion[0], legs[0]
    force, torque, pen, _, work = substep_rigid(
        pos,
        lin,
        ang,
        orn,
        tau,
        dt,
        w.prm,
        w.sx,
        w.sy,
        m.feet_tick,
        m.leg_wrench,
        w.box,
        w.anchor,
        w.flags,
        w.corner_fn,
        w.corner_ft,
        w.foot_wrench,
        w.pen,
    )
    w.pen = pen
    w.work += work * dt
    return force, torque
