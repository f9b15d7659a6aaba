"""The legs' prescribed motion and its actuator forces, compiled (numba): once per tick.

`advance` is one tick of legs.motion (the closed-chain poses at the tick's end, the feet's path
over it, the legs' reaction on the body): the leg's forward kinematics per leg
(pliobot_sim.model._leg_kernels.leg_pose, the one the model's LegKinematics runs), then
`prescribe_legs` and `advance_sole_angles`; `actuator_forces` the actuator forces along that
motion by virtual work (cf. Eq. 19). Each is the pure-Python oracle in test/sim/reference_legs.py
written over plain arrays, in the same operations and order, so the two agree to the last bit
(test/sim/test_sim_kernel.py).

Arrays (float64): `kin` (LEG_SIZE,) the leg's constants (`LegKinematics.leg_constants()`,
offsets as in model._leg_kernels); `pose` (4 POSE_SIZE,) the four legs' poses at the tick's end
(model._leg_kernels' layout); `xh` (2, 108) the nine LEG_POINTS of the four legs (9, 4, 3, body
frame) at the tick's start and end; `feet_tick` (4, 8) per foot the sole centre D at the tick's
start (body frame, 3), its velocity (3), the sole angle phi at the tick's start and its rate;
`leg_wrench` (6,) the legs' inertial reaction on the body, force and moment, body frame.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from pliobot_sim._bullet_rotation import rotation
from pliobot_sim.model import _leg_kernels as lk

_D = 4  # LEG_POINTS.index("D")


@njit(cache=True)
def prescribe_legs(
    pose, p_end, kin, mounts, point_mass, ts, xh, acc, pts, jac, d1, lower, leg_wrench, feet_tick
):
    """The legs' closed-chain poses at the tick's end (`pose`, from model._leg_kernels.leg_pose)
    and their reaction on the body, -sum m_k a_k and -sum X_k x m_k a_k of the lumped points
    (second differences over the tick).

    Args:
        pose (4 POSE_SIZE,): the legs' poses for `p_end`.
        p_end (8,): actuator displacements at the tick's end (m); kin (LEG_SIZE,) as above.
        mounts (4, 3): the legs' hinges O in the body frame; point_mass (9,): LEG_POINTS' masses.
        ts: the control period (s).
        xh (2, 108): LEG_POINTS (9, 4, 3) body frame at the tick's start and end, updated in place.
    Outputs (overwritten): acc (108,) the points' accelerations (second differences); pts (4, 9, 2)
        leg-frame points; jac (4, 6, 2) dA1/dP1, dA2/dP2, dP/dP2, dD/dP2, dF/dP1, dH/dP2; d1 (4, 2)
        dtheta_i/dP_i; lower (2, 4) D - A1, x row and y row; leg_wrench (6,) -sum m_k a_k, -sum X_k
        x m_k a_k (body); feet_tick[:, 0:6] D at the tick's start and its velocity over the tick
        (body frame).
    """
    l4, lleg, lm = kin[lk.L4], kin[lk.L_LEG], kin[lk.LM]
    xn = np.empty(108)
    for leg in range(4):
        po = lk.POSE_SIZE * leg
        q = po + lk.POSE_POINTS
        c2, s2 = pose[po + lk.POSE_COS2], pose[po + lk.POSE_SIN2]
        cf, sf = pose[po + lk.POSE_COS_F], pose[po + lk.POSE_SIN_F]
        ch, sh = pose[po + lk.POSE_COS_H], pose[po + lk.POSE_SIN_H]
        pl = pts[leg]
        for k in range(9):
            pl[k, 0], pl[k, 1] = pose[q + 2 * k], pose[q + 2 * k + 1]
        a1x, a1y = pl[1, 0], pl[1, 1]
        dx, dy = pl[4, 0], pl[4, 1]
        mx, my, mz = mounts[leg, 0], mounts[leg, 1], mounts[leg, 2]
        for k in range(9):
            o = 12 * k + 3 * leg
            xn[o], xn[o + 1], xn[o + 2] = pl[k, 0] + mx, 0.0 + my, pl[k, 1] + mz
        lower[0, leg], lower[1, leg] = dx - a1x, dy - a1y
        # d theta_i / d P_i (LegKinematics.crank_angle_derivatives, implicit differentiation)
        for i in range(2):
            ca, sa = (cf, sf) if i == 0 else (ch, sh)
            tip = 5 + 2 * i  # E or G
            rx = lm * ca - pl[tip, 0]
            ry = lm * sa - pl[tip, 1]
            ux, uy = kin[lk.U1X + 2 * i], kin[lk.U1Y + 2 * i]
            phi_t = 2.0 * (rx * -lm * sa + ry * lm * ca)
            phi_p = -2.0 * (rx * ux + ry * uy)
            d1[leg, i] = -phi_p / phi_t
        j1, j2 = d1[leg, 0], d1[leg, 1]
        jl = jac[leg]
        jl[0, 0], jl[0, 1] = -a1y * j1, a1x * j1  # A1 / P1
        jl[1, 0], jl[1, 1] = -l4 * s2 * j2, l4 * c2 * j2  # A2 / P2
        jl[2, 0], jl[2, 1] = -l4 * s2 * j2, l4 * c2 * j2  # P / P2 (|A1P| = l4)
        jl[3, 0], jl[3, 1] = -lleg * s2 * j2, lleg * c2 * j2  # D / P2
        jl[4, 0], jl[4, 1] = -lm * sf * j1, lm * cf * j1  # F / P1
        jl[5, 0], jl[5, 1] = -lm * sh * j2, lm * ch * j2  # H / P2
    tss = ts * ts
    for o in range(108):
        acc[o] = (xn[o] - 2.0 * xh[1, o] + xh[0, o]) / tss
    f0 = f1 = f2 = m0 = m1 = m2 = 0.0
    for r in range(36):
        mk = point_mass[r >> 2]
        o = 3 * r
        w0, w1, w2 = mk * acc[o], mk * acc[o + 1], mk * acc[o + 2]
        f0 += w0
        f1 += w1
        f2 += w2
        ax, ay, az = xh[1, o], xh[1, o + 1], xh[1, o + 2]
        m0 += ay * w2 - az * w1
        m1 += az * w0 - ax * w2
        m2 += ax * w1 - ay * w0
    leg_wrench[0], leg_wrench[1], leg_wrench[2] = -f0, -f1, -f2
    leg_wrench[3], leg_wrench[4], leg_wrench[5] = -m0, -m1, -m2
    o = 12 * _D
    for leg in range(4):
        for c in range(3):
            feet_tick[leg, c] = xh[1, o + 3 * leg + c]
            feet_tick[leg, 3 + c] = (xn[o + 3 * leg + c] - xh[1, o + 3 * leg + c]) / ts
    for o in range(108):
        xh[0, o] = xh[1, o]
        xh[1, o] = xn[o]


@njit(cache=True)
def advance_sole_angles(phi1, theta2_0, ts, feet_tick):
    """The sole angle phi over the next tick: phi0 += dphi ts, dphi = (wrap(phi1 - theta2_0) - phi0)
    / ts, phi1 = angle(D - A1) at the tick's end; feet_tick[:, 6:8]."""
    two_pi, pi = 2.0 * math.pi, math.pi
    for leg in range(4):
        phi0 = feet_tick[leg, 6] + feet_tick[leg, 7] * ts
        feet_tick[leg, 6] = phi0
        feet_tick[leg, 7] = (((phi1[leg] - theta2_0) + pi) % two_pi - pi - phi0) / ts


@njit(cache=True)
def advance(
    p_end,
    kin,
    mounts,
    point_mass,
    ts,
    xh,
    acc,
    pts,
    jac,
    d1,
    lower,
    leg_wrench,
    feet_tick,
    pose,
    phi1,
):
    """One tick to the displacements `p_end`: each leg's `leg_pose` into `pose`, `prescribe_legs`,
    phi1 = atan2(D - A1), `advance_sole_angles` (arrays as there; phi1 (4,) is scratch). Returns
    False, changing nothing but `pose`, if an actuator's displacement is out of the linkage's
    reach (the caller names it)."""
    for leg in range(4):
        if (
            lk.leg_pose(p_end[2 * leg], p_end[2 * leg + 1], kin, 0, pose, lk.POSE_SIZE * leg)
            != lk.OK
        ):
            return False
    prescribe_legs(
        pose,
        p_end,
        kin,
        mounts,
        point_mass,
        ts,
        xh,
        acc,
        pts,
        jac,
        d1,
        lower,
        leg_wrench,
        feet_tick,
    )
    for leg in range(4):
        phi1[leg] = math.atan2(lower[1, leg], lower[0, leg])
    advance_sole_angles(phi1, kin[lk.THETA2_0], ts, feet_tick)
    return True


@njit(cache=True)
def actuator_forces(
    orn,
    g,
    foot_wrench,
    acc,
    point_mass,
    neutral_angles,
    s_idx,
    s_val,
    s_cnt,
    p_cmd,
    pts,
    jac,
    d1,
    kin,
    out,
):
    """The actuator forces along the prescribed motion by virtual work (cf. Eq. 19),

        tau = sum_k m_k J_k^T (a_k - g) + K(p) - J_D^T F_D - (d phi / dp) M_D

    over the lumped points (J_k = dX_k/dp analytic, a_k their accelerations, g in the body frame),
    the hinge springs K(p) = B^T K B q through the chain's coordinates q, and the ground's force
    F_D and moment M_D (about the hinge axis) on the foot, all in the leg plane; over the arrays
    of `prescribe_legs`.

    Args:
        orn: the base's orientation (x, y, z, w; its rotation as Bullet computes it,
            pliobot_sim._bullet_rotation); g: gravity (m/s^2).
        foot_wrench (4, 6): the ground's force and moment about D on each foot (world).
        neutral_angles (6,): the neutral directions of OA1, OA2, EF, GH, A1D, A2P (rad).
        s_idx, s_val (8, n), s_cnt (8,): the rows of B^T K B, sparse (column, value), in order.
        p_cmd (8,): the commanded displacements; out (8,): the actuator forces (N).
    """
    pi, two_pi = math.pi, 2.0 * math.pi
    rot = rotation(orn)
    gx, gz = rot[6] * -g, rot[8] * -g  # R^T (0, 0, -g), x and z
    n01, n02, nef, ngh, nlo, ncp = (
        neutral_angles[0],
        neutral_angles[1],
        neutral_angles[2],
        neutral_angles[3],
        neutral_angles[4],
        neutral_angles[5],
    )
    u0x, u0y, u1x, u1y = kin[lk.U1X], kin[lk.U1Y], kin[lk.U2X], kin[lk.U2Y]
    pm = point_mass
    q = np.empty(8)
    sq = np.empty(8)
    rel = np.empty((9, 2))
    for leg in range(4):
        pl, jl = pts[leg], jac[leg]
        a1x, a1y, a2x, a2y = pl[1, 0], pl[1, 1], pl[2, 0], pl[2, 1]
        ppx, ppy, dx, dy = pl[3, 0], pl[3, 1], pl[4, 0], pl[4, 1]
        ex_, ey_, fx_, fy_ = pl[5, 0], pl[5, 1], pl[6, 0], pl[6, 1]
        gx_, gy_, hx, hy = pl[7, 0], pl[7, 1], pl[8, 0], pl[8, 1]
        ja1x, ja1y, ja2x, ja2y = jl[0, 0], jl[0, 1], jl[1, 0], jl[1, 1]
        jp2x, jp2y, jd2x, jd2y = jl[2, 0], jl[2, 1], jl[3, 0], jl[3, 1]
        jfx, jfy, jhx, jhy = jl[4, 0], jl[4, 1], jl[5, 0], jl[5, 1]
        j1, j2 = d1[leg, 0], d1[leg, 1]
        # the chain's coordinates q (leg_tree_coordinates order) and their rates dq/dP1, dq/dP2
        c1 = (math.atan2(a1y, a1x) - n01 + pi) % two_pi - pi
        c2 = (math.atan2(a2y, a2x) - n02 + pi) % two_pi - pi
        lo = (math.atan2(dy - a1y, dx - a1x) - nlo + pi) % two_pi - pi
        vx, vy = fx_ - ex_, fy_ - ey_
        ef = (math.atan2(vy, vx) - nef + pi) % two_pi - pi
        d_ef = (vx * (jfy - u0y) - vy * (jfx - u0x)) / (vx * vx + vy * vy)
        vx, vy = hx - gx_, hy - gy_
        gh = (math.atan2(vy, vx) - ngh + pi) % two_pi - pi
        d_gh = (vx * (jhy - u1y) - vy * (jhx - u1x)) / (vx * vx + vy * vy)
        vx, vy = ppx - a2x, ppy - a2y
        cp = (math.atan2(vy, vx) - ncp + pi) % two_pi - pi
        n2 = vx * vx + vy * vy
        d_cp1 = (vx * ja1y - vy * ja1x) / n2
        d_cp2 = (vx * (jp2y - ja2y) - vy * (jp2x - ja2x)) / n2
        q[0], q[1], q[2], q[3] = p_cmd[2 * leg], ef, p_cmd[2 * leg + 1], gh
        q[4], q[5], q[6], q[7] = c1, lo - c1, c2, cp - c2
        for r in range(8):  # B^T K B q
            acc_r = 0.0
            for n in range(s_cnt[r]):
                acc_r += s_val[r, n] * q[s_idx[r, n]]
            sq[r] = acc_r
        spring1 = sq[0] + d_ef * sq[1] + j1 * sq[4] - j1 * sq[5] + d_cp1 * sq[7]
        spring2 = sq[2] + d_gh * sq[3] + j2 * sq[5] + j2 * sq[6] + (d_cp2 - j2) * sq[7]
        o = 3 * leg
        for k in range(9):
            rel[k, 0] = acc[12 * k + o] - gx
            rel[k, 1] = acc[12 * k + o + 2] - gz
        inertial1 = (
            pm[1] * (ja1x * rel[1, 0] + ja1y * rel[1, 1])
            + pm[3] * (ja1x * rel[3, 0] + ja1y * rel[3, 1])
            + pm[4] * (ja1x * rel[4, 0] + ja1y * rel[4, 1])
            + pm[5] * (u0x * rel[5, 0] + u0y * rel[5, 1])
            + pm[6] * (jfx * rel[6, 0] + jfy * rel[6, 1])
        )
        inertial2 = (
            pm[2] * (ja2x * rel[2, 0] + ja2y * rel[2, 1])
            + pm[3] * (jp2x * rel[3, 0] + jp2y * rel[3, 1])
            + pm[4] * (jd2x * rel[4, 0] + jd2y * rel[4, 1])
            + pm[7] * (u1x * rel[7, 0] + u1y * rel[7, 1])
            + pm[8] * (jhx * rel[8, 0] + jhy * rel[8, 1])
        )
        f0, f1, f2 = foot_wrench[leg, 0], foot_wrench[leg, 1], foot_wrench[leg, 2]
        fbx = f0 * rot[0] + f1 * rot[3] + f2 * rot[6]  # R^T F_D
        fbz = f0 * rot[2] + f1 * rot[5] + f2 * rot[8]
        m_hinge = -(
            foot_wrench[leg, 3] * rot[1]
            + foot_wrench[leg, 4] * rot[4]
            + foot_wrench[leg, 5] * rot[7]
        )
        out[2 * leg] = inertial1 + spring1 - (ja1x * fbx + ja1y * fbz)
        out[2 * leg + 1] = inertial2 + spring2 - (jd2x * fbx + jd2y * fbz) - j2 * m_hinge


@njit(cache=True)
def advance_record(p_end, ts, motion):
    """`advance` over the fields of legs.motion.LegMotion's record `motion` (its one argument in
    place of fifteen: pliobot_msgs_py.compiled)."""
    m = motion[0]
    return advance(
        p_end,
        m.kin,
        m.mounts,
        m.point_mass,
        ts,
        m.xh,
        m.acc,
        m.pts,
        m.jac,
        m.d1,
        m.lower,
        m.leg_wrench,
        m.feet_tick,
        m.pose,
        m.phi1,
    )


@njit(cache=True)
def actuator_forces_record(orn, g, foot_wrench, p_cmd, motion):
    """`actuator_forces` over the fields of the record `motion`, into its `force`."""
    m = motion[0]
    actuator_forces(
        orn,
        g,
        foot_wrench,
        m.acc,
        m.point_mass,
        m.neutral_angles,
        m.s_idx,
        m.s_val,
        m.s_cnt,
        p_cmd,
        m.pts,
        m.jac,
        m.d1,
        m.kin,
        m.force,
    )
