"""The oracles of the compiled leg kernels (pliobot_sim/legs/_contact_kernel.py, _motion_kernels.py,
_rigid_kernel.py).

`ReferenceLegMotion` is legs.motion.LegMotion and `ReferenceCompliantLegs` legs.compliant's
sub-step in plain Python floats, the same operations in the same order as the kernels;
test_sim_kernel.py runs a Simulator with them (`Simulator(config, leg_model=...)`) beside one with
the kernels and asserts every state equal to the last bit. `NumpyRigidLegs` is the rigid legs'
contact in numpy, as it ran before the compiled kernel: equal to its kernel to rounding only (the
BLAS and LAPACK sum in their own order), compared over whole runs within stated tolerances. Not
production paths: they are ~4x (Python floats) and ~20x (numpy) slower.

The contact law in them is their own (Python floats) or test/contact_oracle.py's numpy forms,
never pliobot_sim.model.contact's entry points, which call the compiled law under test.
"""

from __future__ import annotations

import math

import contact_oracle
import numpy as np
import pybullet as pb

from pliobot_sim.config import SimConfig
from pliobot_sim.legs import _contact_kernel as kn
from pliobot_sim.legs.base import LegModel
from pliobot_sim.legs.compliant import CompliantLegs
from pliobot_sim.legs.motion import LegMotion, hinge_spring_rows, neutral_link_angles, points_body_m
from pliobot_sim.legs.rigid import RigidLegs
from pliobot_sim.model.body import LEG_POINTS
from pliobot_sim.robot_build import RobotHandles


class ReferenceLegMotion(LegMotion):
    """LegMotion with its constants and state as Python floats and lists."""

    def __init__(self, kinematics, layout, point_masses, mounts_m, hinge_stiffness):
        super().__init__(kinematics, layout, point_masses, mounts_m, hinge_stiffness)
        g = kinematics.geometry
        self._kc = (
            g.crank1_length_m,
            g.crank2_length_m,
            g.coupler1_length_m,
            g.lower_leg_length_m,
            g.crank_arm_length_m,
            g.connecting_link_length_m,
        )
        self._kth0 = (float(g.crank1_neutral_angle_rad), float(g.crank2_neutral_angle_rad))
        self._kbeta = (float(g.crank_arm1_offset_rad), float(g.crank_arm2_offset_rad))
        self._kside = kinematics.connecting_link_sides
        self._ku = tuple(
            tuple(float(v) for v in row)
            for row in (g.actuator1_direction_xy, g.actuator2_direction_xy)
        )
        self._ke0 = tuple(
            tuple(float(v) for v in row)
            for row in (g.actuator1_neutral_point_m, g.actuator2_neutral_point_m)
        )
        self._mnt = tuple(tuple(float(v) for v in row) for row in mounts_m)
        self._pm = tuple(float(v) for v in point_masses)
        self._n_ang_t = neutral_link_angles(layout)
        self._s_rows = hinge_spring_rows(hinge_stiffness)
        flat = points_body_m(layout, mounts_m).ravel().tolist()
        self._xh = [flat, flat]  # t_{k-1}, t_k
        o = 12 * LEG_POINTS.index("D")
        self._d0_l = [flat[o + 3 * leg : o + 3 * leg + 3] for leg in range(4)]
        self._dd_l = [[0.0] * 3 for _ in range(4)]
        self._phi0_l, self._dphi_l = [0.0] * 4, [0.0] * 4
        self._legf_l, self._legm_l = [0.0] * 3, [0.0] * 3

    def advance(self, p_end: np.ndarray, ts: float) -> None:
        """LegMotion.advance in Python floats (kernels: model._leg_kernels.leg_pose, prescribe_legs,
        advance_sole_angles)."""
        l1, l4, l2, lleg, lm, ln = self._kc
        th0, beta, u, e0 = self._kth0, self._kbeta, self._ku, self._ke0
        pl = p_end.tolist()
        exl, eyl, cl = [], [], []
        lm2, ln2 = lm**2, ln**2
        for m in range(8):
            i = m & 1
            p = pl[m]
            ex = e0[i][0] + p * u[i][0]
            ey = e0[i][1] + p * u[i][1]
            d2 = ex * ex + ey * ey
            c = (lm2 + d2 - ln2) / (2.0 * lm * math.sqrt(d2))
            if not abs(c) <= 1.0:  # raises the kinematics' own error naming the actuator
                self.kinematics.crank_angles_from_actuators(p_end[0::2], p_end[1::2])
            exl.append(ex)
            eyl.append(ey)
            cl.append(c)
        side = self._kside * 4
        alpha = [math.atan2(eyl[m], exl[m]) + side[m] * math.acos(cl[m]) for m in range(8)]
        two_pi, pi = 2.0 * math.pi, math.pi
        th = [
            th0[m & 1] + ((alpha[m] - beta[m & 1] - th0[m & 1] + pi) % two_pi - pi)
            for m in range(8)
        ]
        cos, sin = math.cos, math.sin
        mnt = self._mnt
        # x_next (9, 4, 3) flattened, LEG_POINTS order, body frame: (x, 0, y) + mount
        xn = [0.0] * 108
        lower_x, lower_y, jac, d1s = [], [], [], []
        for leg in range(4):
            t1, t2 = th[2 * leg], th[2 * leg + 1]
            p1, p2 = pl[2 * leg], pl[2 * leg + 1]
            c1, s1, c2, s2 = cos(t1), sin(t1), cos(t2), sin(t2)
            cf, sf = cos(t1 + beta[0]), sin(t1 + beta[0])
            ch, sh = cos(t2 + beta[1]), sin(t2 + beta[1])
            a1x, a1y = l1 * c1, l1 * s1
            dx, dy = a1x + lleg * c2, a1y + lleg * s2
            pts = (
                (0.0, 0.0),
                (a1x, a1y),
                (l4 * c2, l4 * s2),
                (a1x + l2 * c2, a1y + l2 * s2),
                (dx, dy),
                (e0[0][0] + p1 * u[0][0], e0[0][1] + p1 * u[0][1]),
                (lm * cf, lm * sf),
                (e0[1][0] + p2 * u[1][0], e0[1][1] + p2 * u[1][1]),
                (lm * ch, lm * sh),
            )
            mx, my, mz = mnt[leg]
            for k, (x, y) in enumerate(pts):
                o = 12 * k + 3 * leg
                xn[o], xn[o + 1], xn[o + 2] = x + mx, 0.0 + my, y + mz
            lower_x.append(dx - a1x)
            lower_y.append(dy - a1y)
            # d theta_i / d P_i (LegKinematics.crank_angle_derivatives, implicit differentiation)
            d1 = []
            for i, _t, ca, sa in ((0, t1, cf, sf), (1, t2, ch, sh)):
                p = pl[2 * leg + i]
                rx = lm * ca - (e0[i][0] + p * u[i][0])
                ry = lm * sa - (e0[i][1] + p * u[i][1])
                phi_t = 2.0 * (rx * -lm * sa + ry * lm * ca)
                phi_p = -2.0 * (rx * u[i][0] + ry * u[i][1])
                d1.append(-phi_p / phi_t)
            j1, j2 = d1
            d1s.append(d1)
            # dX_k/dP1, dX_k/dP2 (leg frame) of the LEG_POINTS
            ja1 = (-a1y * j1, a1x * j1)
            jl2 = (-lleg * s2 * j2, lleg * c2 * j2)
            jac.append(
                (
                    pts,
                    (
                        ((0.0, 0.0), (0.0, 0.0)),
                        (ja1, (0.0, 0.0)),
                        ((0.0, 0.0), (-l4 * s2 * j2, l4 * c2 * j2)),
                        (ja1, (-l2 * s2 * j2, l2 * c2 * j2)),
                        (ja1, jl2),
                        (u[0], (0.0, 0.0)),
                        ((-lm * sf * j1, lm * cf * j1), (0.0, 0.0)),
                        ((0.0, 0.0), u[1]),
                        ((0.0, 0.0), (-lm * sh * j2, lm * ch * j2)),
                    ),
                )
            )
        xp, xw = self._xh
        acc = [(xn[o] - 2.0 * xw[o] + xp[o]) / (ts * ts) for o in range(108)]
        pm = self._pm
        f0 = f1 = f2 = m0 = m1 = m2 = 0.0
        for r in range(36):
            mk = pm[r >> 2]
            o = 3 * r
            w0, w1, w2 = mk * acc[o], mk * acc[o + 1], mk * acc[o + 2]
            f0 += w0
            f1 += w1
            f2 += w2
            ax, ay, az = xw[o], xw[o + 1], xw[o + 2]
            m0 += ay * w2 - az * w1
            m1 += az * w0 - ax * w2
            m2 += ax * w1 - ay * w0
        self._legf_l = [-f0, -f1, -f2]
        self._legm_l = [-m0, -m1, -m2]
        self._acc_l = acc
        self._jac_l = jac
        self._d1_l = d1s
        self._xh = [xw, xn]
        o = 12 * LEG_POINTS.index("D")
        self._d0_l = [xw[o + 3 * leg : o + 3 * leg + 3] for leg in range(4)]
        self._dd_l = [
            [(xn[o + 3 * leg + c] - xw[o + 3 * leg + c]) / ts for c in range(3)] for leg in range(4)
        ]
        phi1 = [math.atan2(y, x) for y, x in zip(lower_y, lower_x)]
        th2_0 = self.theta2_neutral_rad
        phi0 = [a + b * ts for a, b in zip(self._phi0_l, self._dphi_l)]
        self._phi0_l = phi0
        self._dphi_l = [
            (((phi1[leg] - th2_0) + pi) % two_pi - pi - phi0[leg]) / ts for leg in range(4)
        ]
        # the public arrays, as the kernels leave them (the rigid legs read them)
        self.feet_tick[:, 0:3], self.feet_tick[:, 3:6] = self._d0_l, self._dd_l
        self.feet_tick[:, 6], self.feet_tick[:, 7] = self._phi0_l, self._dphi_l
        self.leg_wrench[:] = self._legf_l + self._legm_l
        self.points[:] = self._xh

    def actuator_forces(
        self, orn, gravity_m_s2: float, foot_wrench: np.ndarray, p_cmd: np.ndarray
    ) -> np.ndarray:
        """LegMotion.actuator_forces in Python floats (kernel: actuator_forces), with pybullet's
        rotation matrix of `orn`."""
        rot = pb.getMatrixFromQuaternion(orn)
        ff, fm = foot_wrench[:, 0:3].ravel().tolist(), foot_wrench[:, 3:6].ravel().tolist()
        g = gravity_m_s2
        gx, gz = rot[6] * -g, rot[8] * -g  # R^T (0, 0, -g), x and z
        acc, pm, n_ang, s_rows = self._acc_l, self._pm, self._n_ang_t, self._s_rows
        atan2, pi, two_pi = math.atan2, math.pi, 2.0 * math.pi
        n01, n02, nef, ngh, nlo, ncp = n_ang
        pc = p_cmd.tolist()
        out = []
        for leg in range(4):
            pts, jk = self._jac_l[leg]
            (
                _,
                (a1x, a1y),
                (a2x, a2y),
                (ppx, ppy),
                (dx, dy),
                (ex_, ey_),
                (fx_, fy_),
                (gx_, gy_),
                (hx, hy),
            ) = pts
            ja1, jp2, jd2, ja2, jf, jh = jk[1][0], jk[3][1], jk[4][1], jk[2][1], jk[6][0], jk[8][1]
            j1, j2 = self._d1_l[leg]
            u0, u1 = self._ku
            # the chain's coordinates q (leg_tree_coordinates order) and their rates dq/dP1, dq/dP2:
            # angle(v) turns at (v x dv) / |v|^2; OA1 at dtheta1, OA2 and A1D at dtheta2
            c1 = (atan2(a1y, a1x) - n01 + pi) % two_pi - pi
            c2 = (atan2(a2y, a2x) - n02 + pi) % two_pi - pi
            lo = (atan2(dy - a1y, dx - a1x) - nlo + pi) % two_pi - pi
            vx, vy = fx_ - ex_, fy_ - ey_
            ef = (atan2(vy, vx) - nef + pi) % two_pi - pi
            d_ef = (vx * (jf[1] - u0[1]) - vy * (jf[0] - u0[0])) / (vx * vx + vy * vy)
            vx, vy = hx - gx_, hy - gy_
            gh = (atan2(vy, vx) - ngh + pi) % two_pi - pi
            d_gh = (vx * (jh[1] - u1[1]) - vy * (jh[0] - u1[0])) / (vx * vx + vy * vy)
            vx, vy = ppx - a2x, ppy - a2y
            cp = (atan2(vy, vx) - ncp + pi) % two_pi - pi
            n2 = vx * vx + vy * vy
            d_cp1 = (vx * ja1[1] - vy * ja1[0]) / n2
            d_cp2 = (vx * (jp2[1] - ja2[1]) - vy * (jp2[0] - ja2[0])) / n2
            q = (pc[2 * leg], ef, pc[2 * leg + 1], gh, c1, lo - c1, c2, cp - c2)
            sq = [sum(v * q[j] for j, v in row) for row in s_rows]  # B^T K B q
            spring1 = sq[0] + d_ef * sq[1] + j1 * sq[4] - j1 * sq[5] + d_cp1 * sq[7]
            spring2 = sq[2] + d_gh * sq[3] + j2 * sq[5] + j2 * sq[6] + (d_cp2 - j2) * sq[7]
            o = 3 * leg
            rel = [(acc[12 * k + o] - gx, acc[12 * k + o + 2] - gz) for k in range(9)]
            inertial1 = (
                pm[1] * (ja1[0] * rel[1][0] + ja1[1] * rel[1][1])
                + pm[3] * (ja1[0] * rel[3][0] + ja1[1] * rel[3][1])
                + pm[4] * (ja1[0] * rel[4][0] + ja1[1] * rel[4][1])
                + pm[5] * (u0[0] * rel[5][0] + u0[1] * rel[5][1])
                + pm[6] * (jf[0] * rel[6][0] + jf[1] * rel[6][1])
            )
            inertial2 = (
                pm[2] * (ja2[0] * rel[2][0] + ja2[1] * rel[2][1])
                + pm[3] * (jp2[0] * rel[3][0] + jp2[1] * rel[3][1])
                + pm[4] * (jd2[0] * rel[4][0] + jd2[1] * rel[4][1])
                + pm[7] * (u1[0] * rel[7][0] + u1[1] * rel[7][1])
                + pm[8] * (jh[0] * rel[8][0] + jh[1] * rel[8][1])
            )
            f0, f1, f2 = ff[o], ff[o + 1], ff[o + 2]
            fbx = f0 * rot[0] + f1 * rot[3] + f2 * rot[6]  # R^T F_D
            fbz = f0 * rot[2] + f1 * rot[5] + f2 * rot[8]
            m_hinge = -(fm[o] * rot[1] + fm[o + 1] * rot[4] + fm[o + 2] * rot[7])  # about -y
            # the sole's angle phi = angle(D - A1) turns at dtheta2 (d/dP1 = 0)
            out.append(inertial1 + spring1 - (ja1[0] * fbx + ja1[1] * fbz))
            out.append(inertial2 + spring2 - (jd2[0] * fbx + jd2[1] * fbz) - j2 * m_hinge)
        return np.array(out)

    def feet_body_m(self) -> np.ndarray:
        o = 12 * LEG_POINTS.index("D")
        return np.array(self._xh[1][o : o + 12]).reshape(4, 3)


class ReferenceCompliantLegs(CompliantLegs):
    """CompliantLegs with the sub-step, the legs' motion and the actuator forces in Python
    floats."""

    motion_class = ReferenceLegMotion

    def __init__(self, config, robot, client):
        super().__init__(config, robot, client)
        prm = self.prm.tolist()
        self._kf, self._ex, self._dd, self._cm = (
            prm[kn.P_KF],
            prm[kn.P_EX],
            prm[kn.P_DD],
            prm[kn.P_CM],
        )
        self._mu_s, self._mu_k = prm[kn.P_MU_S], prm[kn.P_MU_K]
        self._vs, self._vt = prm[kn.P_VS], prm[kn.P_VT]
        self._stick_ground_k, self._stick_c = prm[kn.P_KS], prm[kn.P_CS]
        self._kx_corner, self._cx_corner = prm[kn.P_KX], prm[kn.P_CX]
        self._leg_kz, self._leg_cz = prm[kn.P_KZ], prm[kn.P_CZ]
        self._sole_reach = prm[kn.P_REACH]
        self._sxl, self._syl = prm[kn.P_SX : kn.P_SX + 4], prm[kn.P_SY : kn.P_SY + 4]
        self._box_l = [tuple(float(v) for v in b) for b in self.box]
        self._anch = [[0.0, 0.0] for _ in range(16)]
        self._anch_on = [False] * 16
        self._slide_on = [False] * 16
        self._sole = [[0.0, 0.0] for _ in range(16)]
        self._slip = [0.0] * 16
        self._dlt = [
            [0.0, 0.0] for _ in range(16)
        ]  # per corner: sole minus nominal corner (leg deflection)
        self._el = [0.0] * 4
        self._fnl = [0.0] * 16
        self._ftl = [0.0] * 32
        self._fn, self._ft = [0.0] * 16, [0.0] * 32  # the last tick's, as finish_tick keeps them
        self._ffl = [0.0] * 12  # per foot force, world
        self._fml = [0.0] * 12  # per foot moment about D, world
        self._orn_l = (0.0, 0.0, 0.0, 1.0)
        self._newton_max = 0

    def substep(self, dt: float, tau: float) -> None:
        """CompliantLegs.substep in Python floats (kernel: substep_compliant)."""
        cid, bid, m = self._cid, self.body_id, self.motion
        pos, orn = pb.getBasePositionAndOrientation(bid, physicsClientId=cid)
        lin, ang = pb.getBaseVelocity(bid, physicsClientId=cid)
        rot = pb.getMatrixFromQuaternion(orn)
        r00, r01, r02, r10, r11, r12, r20, r21, r22 = rot
        px, py, pz = pos
        vx, vy, vz = lin
        wx, wy, wz = ang
        lf0, lf1, lf2 = m._legf_l
        lm0, lm1, lm2 = m._legm_l
        fx = r00 * lf0 + r01 * lf1 + r02 * lf2
        fy = r10 * lf0 + r11 * lf1 + r12 * lf2
        fz = r20 * lf0 + r21 * lf1 + r22 * lf2
        mx = r00 * lm0 + r01 * lm1 + r02 * lm2
        my = r10 * lm0 + r11 * lm1 + r12 * lm2
        mz = r20 * lm0 + r21 * lm1 + r22 * lm2
        sxl, syl, reach = self._sxl, self._syl, self._sole_reach
        anch, anch_on, el, fnl, ftl, ffl, fml = (
            self._anch,
            self._anch_on,
            self._el,
            self._fnl,
            self._ftl,
            self._ffl,
            self._fml,
        )
        slide_on, sole, slip = self._slide_on, self._sole, self._slip
        ks, cs, mu_s, mu_k, vs, vt = (
            self._stick_ground_k,
            self._stick_c,
            self._mu_s,
            self._mu_k,
            self._vs,
            self._vt,
        )
        cos, sin, hypot = math.cos, math.sin, math.hypot
        kx = self._kx_corner
        inv_dt = 1.0 / dt
        cdt = cs * inv_dt
        cxdt = self._cx_corner * inv_dt
        inv_den = 1.0 / (kx + cxdt + ks + cdt)
        inv_kxc = 1.0 / (kx + cxdt)
        dlt = self._dlt
        czdt = self._leg_cz * inv_dt
        kz = self._leg_kz
        relax = czdt / (kz + czdt)
        kf, ex, dd, cm = self._kf, self._ex, self._dd, self._cm

        def sole_off_ground(i: int, k4: int) -> None:
            """Foot i carries nothing this sub-step: its corners lose their anchors and forces."""
            for j in range(k4, k4 + 4):
                anch_on[j] = False
                fnl[j] = ftl[2 * j] = ftl[2 * j + 1] = 0.0
            ffl[3 * i : 3 * i + 3] = (0.0, 0.0, 0.0)
            fml[3 * i : 3 * i + 3] = (0.0, 0.0, 0.0)

        newton_max = self._newton_max
        pen = self.max_penetration_m
        work = 0.0
        d0s, dds, ph0, dph = m._d0_l, m._dd_l, m._phi0_l, m._dphi_l
        for i in range(4):
            k4 = 4 * i
            d0x, d0y, d0z = d0s[i]
            ddx, ddy, ddz = dds[i]
            bx, by, bz = d0x + ddx * tau, d0y + ddy * tau, d0z + ddz * tau
            dax = r00 * bx + r01 * by + r02 * bz
            day = r10 * bx + r11 * by + r12 * bz
            daz = r20 * bx + r21 * by + r22 * bz
            if pz + daz > reach:  # the whole sole is in the air (the rise e only lifts it)
                el[i] *= relax  # the massless sole relaxes on its leg's spring and damper
                sole_off_ground(i, k4)
                continue
            phi = ph0[i] + dph[i] * tau
            om = dph[i]
            cph, sph = cos(phi), sin(phi)
            arms, d0 = [], []
            for j in range(4):
                sx = sxl[j]
                cbx, cby, cbz = bx + sx * cph, by + syl[j], bz + sx * sph
                az = r20 * cbx + r21 * cby + r22 * cbz
                arms.append(
                    (r00 * cbx + r01 * cby + r02 * cbz, r10 * cbx + r11 * cby + r12 * cbz, az)
                )
                d0.append(-(pz + az))
            # The sole's normal force balance (bracketed Newton): the root e lies in
            # [e_free, max d0]; a corner with d0 <= e_free is off the ground for every iterate.
            e_prev = el[i]
            e_free = e_prev * czdt / (kz + czdt)
            hi = max(d0)
            if hi <= e_free:  # the sole is above the ground: it relaxes freely
                el[i] = e_free
                sole_off_ground(i, k4)
                continue
            vels = [None] * 4
            act = []
            rprev = e_prev * inv_dt
            for j in range(4):
                if d0[j] <= e_free:
                    continue
                sx = sxl[j]
                ax, ay, az = arms[j]
                # corner velocity: base COM + omega x r + R (prescribed foot velocity in the body)
                rvx, rvz = ddx - sx * sph * om, ddz + sx * cph * om
                ux = r00 * rvx + r01 * ddy + r02 * rvz
                uy = r10 * rvx + r11 * ddy + r12 * rvz
                uz = r20 * rvx + r21 * ddy + r22 * rvz
                vels[j] = (vx + wy * az - wz * ay + ux, vy + wz * ax - wx * az + uy, ux, uy, uz)
                act.append((j, d0[j], rprev - (vz + wx * ay - wy * ax + uz)))
            lo = e_free
            e = e_prev if lo < e_prev < hi else 0.5 * (lo + hi)
            fs = [0.0, 0.0, 0.0, 0.0]
            for it in range(60):  # noqa: B007 (read after the loop: the iterations it took)
                fsum = slope = 0.0
                for j, dj, rj in act:
                    p = dj - e
                    f = 0.0
                    if p > 0.0:
                        x = p / dd
                        if x < 1.0:
                            cc = cm * x * x * (3.0 - 2.0 * x)
                            dcc = 6.0 * cm * x * (1.0 - x) / dd
                        else:
                            cc, dcc = cm, 0.0
                        sp = kf * p**ex
                        rate = rj - e * inv_dt
                        f = sp + cc * rate
                        if f > 0.0:
                            fsum += f
                            slope += ex * sp / p + cc * inv_dt + dcc * rate
                        else:
                            f = 0.0
                    fs[j] = f
                g = kz * e + czdt * (e - e_prev) - fsum
                if -1e-10 < g < 1e-10:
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
                    break
                e = e_new
            else:
                it = 60
            if it > newton_max:
                newton_max = it
            fnl[k4 : k4 + 4] = fs
            el[i] = e
            sfx = sfy = sfz = smx = smy = smz = 0.0
            for j in range(4):
                kj = k4 + j
                fn = fnl[kj]
                depth = d0[j] - e
                if depth > pen:
                    pen = depth
                if fn <= 0.0:
                    anch_on[kj] = False
                    ftl[2 * kj] = ftl[2 * kj + 1] = 0.0
                    continue
                ax, ay, az = arms[j]
                cx, cy = px + ax, py + ay  # the nominal corner (rigid-leg sole), world
                cvx, cvy, ux, uy, uz = vels[j]
                a, sl, dl = anch[kj], sole[kj], dlt[kj]
                if not anch_on[kj]:  # touch-down: sole at the nominal corner, stuck there
                    a[0], a[1] = sl[0], sl[1] = cx, cy
                    dl[0] = dl[1] = 0.0
                    anch_on[kj] = True
                    slide_on[kj] = False
                    slip[kj] = 0.0
                # Massless sole corner s = n + q between the leg's tangential spring kx and damper
                # cx on the deflection q (to the nominal corner n) and the ground's stick spring
                # ks + damper cs (to the anchor a), backward Euler:
                # -(kx q + cx (q - q_prev)/dt) = ks (s - a) + cs (s - s_prev)/dt; the body feels
                # F = kx q + cx (q - q_prev)/dt.
                s0x, s0y = sl[0], sl[1]
                qx = (cxdt * dl[0] + ks * (a[0] - cx) + cdt * (s0x - cx)) * inv_den
                qy = (cxdt * dl[1] + ks * (a[1] - cy) + cdt * (s0y - cy)) * inv_den
                sx_, sy_ = cx + qx, cy + qy
                tx, ty = kx * qx + cxdt * (qx - dl[0]), kx * qy + cxdt * (qy - dl[1])
                mag = hypot(tx, ty)
                if (slide_on[kj] and slip[kj] >= vt) or mag > mu_s * fn:
                    # slides: mu(|v_slip|) Fn along the trial force (return mapping), the sole at
                    # n + F / kx, the anchor dragged so that re-sticking is continuous
                    speed = slip[kj]
                    if not slide_on[kj]:
                        f0 = mu_k * fn / mag
                        speed = (
                            hypot(
                                cx + (f0 * tx + cxdt * dl[0]) * inv_kxc - s0x,
                                cy + (f0 * ty + cxdt * dl[1]) * inv_kxc - s0y,
                            )
                            * inv_dt
                        )
                    if speed < vs:  # mu(|v|), at least mu_k
                        d = speed / vs
                        mu = mu_s * d * d * (3.0 - 2.0 * d)
                    else:
                        d = min((speed - vs) / (vt - vs), 1.0)
                        mu = mu_s + (mu_k - mu_s) * d * d * (3.0 - 2.0 * d)
                    if mu < mu_k:
                        mu = mu_k
                    scale = mu * fn / mag
                    tx, ty = scale * tx, scale * ty
                    qx, qy = (tx + cxdt * dl[0]) * inv_kxc, (ty + cxdt * dl[1]) * inv_kxc
                    sx_, sy_ = cx + qx, cy + qy
                    a[0], a[1] = sx_ + tx / ks, sy_ + ty / ks
                    slip[kj] = hypot(sx_ - s0x, sy_ - s0y) * inv_dt
                    slide_on[kj] = True
                else:
                    slide_on[kj] = False
                sl[0], sl[1] = sx_, sy_
                dl[0], dl[1] = qx, qy
                ftl[2 * kj], ftl[2 * kj + 1] = tx, ty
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
            ffl[3 * i : 3 * i + 3] = (sfx, sfy, sfz)
            # moment about D = sum r_j x f_j - r_D x F
            fml[3 * i : 3 * i + 3] = (
                smx - (day * sfz - daz * sfy),
                smy - (daz * sfx - dax * sfz),
                smz - (dax * sfy - day * sfx),
            )
        # the frame plate's corners: same normal law (damping bounded for implicit-Euler stability),
        # kinetic friction; a tipped robot lands on its frame instead of falling through the ground
        for bx, by, bz in self._box_l:
            az = r20 * bx + r21 * by + r22 * bz
            depth = -(pz + az)
            if depth <= 0.0:
                continue
            ax = r00 * bx + r01 * by + r02 * bz
            ay = r10 * bx + r11 * by + r12 * bz
            cvx = vx + (wy * az - wz * ay)
            cvy = vy + (wz * ax - wx * az)
            cvz = vz + (wx * ay - wy * ax)
            x = min(depth / self._dd, 1.0)
            cc = min(self._cm * x * x * (3.0 - 2.0 * x), self.robot.total_mass_kg / (8.0 * dt))
            fn = self._kf * depth**self._ex - cc * cvz
            if fn <= 0.0:
                continue
            speed = math.sqrt(cvx * cvx + cvy * cvy)
            mu = float(contact_oracle.friction_coefficient(speed, self.config.contact))
            scale = mu * fn / max(speed, 1e-12)
            tx, ty = -scale * cvx, -scale * cvy
            fx += tx
            fy += ty
            fz += fn
            mx += ay * fn - az * ty
            my += az * tx - ax * fn
            mz += ax * ty - ay * tx
        self.max_penetration_m = pen
        self._orn_l = orn
        self._newton_max = newton_max
        self.actuator_work_j += work * dt
        world = pb.WORLD_FRAME
        pb.applyExternalForce(bid, -1, (fx, fy, fz), pos, world, physicsClientId=cid)
        pb.applyExternalTorque(bid, -1, (mx, my, mz), world, physicsClientId=cid)

    substeps = LegModel.substeps  # each sub-step through `substep` above, not the kernel's loop

    def finish_tick(self) -> None:
        self._fn, self._ft = list(self._fnl), list(self._ftl)
        self.sole_rise_m = np.array(self._el)
        self.newton_iterations_max = self._newton_max

    def corner_forces(self) -> tuple[np.ndarray, np.ndarray]:
        return np.array(self._fn), np.array(self._ft).reshape(16, 2)

    def foot_forces(self) -> tuple[np.ndarray, np.ndarray]:
        fn, ft = self._fn, self._ft
        return (
            np.array([fn[k] + fn[k + 1] + fn[k + 2] + fn[k + 3] for k in range(0, 16, 4)]),
            np.array(
                [
                    [ft[k + c] + ft[k + 2 + c] + ft[k + 4 + c] + ft[k + 6 + c] for c in (0, 1)]
                    for k in range(0, 32, 8)
                ]
            ),
        )

    def actuator_forces(self, p_cmd: np.ndarray) -> np.ndarray:
        wrench = np.column_stack((np.reshape(self._ffl, (4, 3)), np.reshape(self._fml, (4, 3))))
        return self.motion.actuator_forces(
            self._orn_l, self.config.leg_dynamics.gravity_m_per_s2, wrench, p_cmd
        )


def cross_rows(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Row-wise cross product of (n, 3) arrays (np.cross costs ~5x more for small n)."""
    ax, ay, az = a[:, 0], a[:, 1], a[:, 2]
    bx, by, bz = b[:, 0], b[:, 1], b[:, 2]
    return np.column_stack((ay * bz - az * by, az * bx - ax * bz, ax * by - ay * bx))


class NumpyRigidLegs(LegModel):
    """legs.rigid.RigidLegs in numpy, as it ran before the compiled kernel: the oracle of
    legs/_rigid_kernel.py (equal to rounding: numpy's matmuls and solve go through the BLAS and
    LAPACK)."""

    def __init__(self, config: SimConfig, robot: RobotHandles, client):
        super().__init__(config, robot, client)
        self._sx = np.tile(self.sole_corners_m[:, 0], 4)  # (16,) corner offsets in the sole
        self._sy = np.tile(self.sole_corners_m[:, 1], 4)
        self._anchor = np.zeros((16, 2))
        self._anchored = np.zeros(16, dtype=bool)
        self._sliding = np.zeros(16, dtype=bool)
        self._u = np.empty((16, 4))
        mass = robot.total_mass_kg
        self._inv_sqrt_m = np.array(
            [1.0 / math.sqrt(mass), *(1.0 / np.sqrt(robot.base_inertia_kg_m2))]
        )
        self._eye4 = np.eye(4)
        self._orn = (0.0, 0.0, 0.0, 1.0)
        self._fn = np.zeros(16)
        self._ft = np.zeros((16, 2))
        self._foot_force_w = np.zeros((4, 3))
        self._foot_moment_w = np.zeros((4, 3))

    def start_tick(self, p_end: np.ndarray, ts: float) -> None:
        super().start_tick(p_end, ts)
        ft, lw = self.motion.feet_tick, self.motion.leg_wrench
        self._foot_d0, self._foot_dd = ft[:, 0:3].copy(), ft[:, 3:6].copy()
        self._phi0, self._dphi = ft[:, 6].copy(), ft[:, 7].copy()
        self._leg_force_b, self._leg_moment_b = lw[0:3].copy(), lw[3:6].copy()

    def substep(self, dt: float, tau: float) -> None:
        """Corners from the base state and the prescribed feet (tau s into the tick); the summed
        wrench of the 16 corners, the frame's corners and the legs' reaction on the centre of
        mass."""
        cl, bid = self.client, self.body_id
        pos, orn = cl.getBasePositionAndOrientation(bid)
        lin, ang = cl.getBaseVelocity(bid)
        rot = np.array(cl.getMatrixFromQuaternion(orn)).reshape(3, 3)
        phi = np.repeat(self._phi0 + self._dphi * tau, 4)
        dphi = np.repeat(self._dphi, 4)
        cos, sin, sx = np.cos(phi), np.sin(phi), self._sx
        # The sole turns with the lower leg about the hinge axis (-y): x -> x cos(phi) + z sin(phi).
        rel_b = np.column_stack((sx * cos, self._sy, sx * sin))
        rel_rate_b = np.column_stack((-sx * sin * dphi, np.zeros(16), sx * cos * dphi))
        corner_b = np.repeat(self._foot_d0 + self._foot_dd * tau, 4, axis=0) + rel_b
        arm = corner_b @ rot.T  # base COM -> corner, world
        corners = arm + pos
        vel = (
            np.asarray(lin)
            + cross_rows(np.broadcast_to(ang, (16, 3)), arm)
            + (np.repeat(self._foot_dd, 4, axis=0) + rel_rate_b) @ rot.T
        )
        force = self._corner_forces(corners, vel, arm, rot, dt)
        total = rot @ self._leg_force_b
        moment = rot @ self._leg_moment_b
        box = self.robot.frame_corners_m @ rot.T  # frame plate corners
        low = box[:, 2] + pos[2] < 0.0
        if low.any():  # a tipped robot rests on its frame: Eq. 31, kinetic friction
            cp = self.config.contact
            arm_b = box[low]
            v_b = np.asarray(lin) + cross_rows(np.broadcast_to(ang, arm_b.shape), arm_b)
            depth = -(arm_b[:, 2] + pos[2])
            x = np.minimum(depth / cp.damping_depth_m, 1.0)
            c = cp.corner_fraction * cp.damping_max_n_s_per_m * x * x * (3.0 - 2.0 * x)
            c = np.minimum(c, self.robot.total_mass_kg / (8.0 * dt))  # implicit-Euler bound
            fn_b = np.maximum(
                cp.corner_fraction * cp.stiffness_si * depth**cp.force_exponent - c * v_b[:, 2], 0.0
            )
            speed = np.sqrt(v_b[:, 0] ** 2 + v_b[:, 1] ** 2)
            mu = contact_oracle.friction_coefficient(speed, cp)
            scale = mu * fn_b / np.maximum(speed, 1e-12)
            f_b = np.column_stack((-scale * v_b[:, 0], -scale * v_b[:, 1], fn_b))
            total = total + f_b.sum(axis=0)
            moment = moment + cross_rows(arm_b, f_b).sum(axis=0)
        if force is not None:
            total = total + force.sum(axis=0)
            moment = moment + cross_rows(arm, force).sum(axis=0)
            self._foot_force_w = force.reshape(4, 4, 3).sum(axis=1)
            self._foot_moment_w = cross_rows(rel_b @ rot.T, force).reshape(4, 4, 3).sum(axis=1)
        else:
            self._foot_force_w[:] = 0.0
            self._foot_moment_w[:] = 0.0
        self._orn = orn
        world = pb.WORLD_FRAME
        cl.applyExternalForce(bid, -1, total.tolist(), pos, world)
        cl.applyExternalTorque(bid, -1, moment.tolist(), world)

    def _corner_forces(self, corners, vel, arm, rot, dt: float):
        """Corner forces (16, 3), world, of Eq. 31 (normal) and the stick anchor / mu(|v|) law
        (tangential), or None if no corner touches; updates the anchors and the penetration."""
        cp, s = self.config.contact, self.config.sim
        depth = -corners[:, 2]
        touching = depth > 0.0
        if not touching.any():
            self._anchored[:] = False
            self._fn = np.zeros(16)
            self._ft = np.zeros((16, 2))
            return None
        frac = cp.corner_fraction
        dpos = np.maximum(depth, 0.0)
        spring = frac * cp.stiffness_si * dpos**cp.force_exponent  # Eq. 31, k delta^e
        c = frac * contact_oracle.step(dpos, 0.0, 0.0, cp.damping_depth_m, cp.damping_max_n_s_per_m)
        vz = self.implicit_normal_velocity(arm, rot, vel[:, 2], spring, c, dt)
        fn = np.maximum(spring - c * vz, 0.0) * touching  # ddelta/dt = -vz
        pen = float(depth.max())
        if pen > self.max_penetration_m:
            self.max_penetration_m = pen
        on = fn > 0.0
        new = on & ~self._anchored
        self._anchor[new] = corners[new, :2]
        self._sliding[new] = False
        self._anchored = on
        ft = np.zeros((16, 2))
        idx = np.nonzero(on)[0]
        stick_k = s.stick_stiffness_n_per_m
        if idx.size:
            xy, vxy = corners[idx, :2], vel[idx, :2]
            tang = -stick_k * (xy - self._anchor[idx]) - s.stick_damping_n_s_per_m * vxy
            cap = cp.static_friction * fn[idx]
            mag = np.sqrt(np.einsum("ij,ij->i", tang, tang))
            # a sliding corner keeps sliding (the paper's mu(|v|)) until |v| < vt
            keep = self._sliding[idx] & (
                np.sqrt(np.einsum("ij,ij->i", vxy, vxy)) >= cp.friction_velocity_m_per_s
            )
            slide = (mag > cap) | keep
            self._sliding[:] = False
            self._sliding[idx] = slide
            if slide.any():
                speed = np.sqrt(np.einsum("ij,ij->i", vxy[slide], vxy[slide]))
                mu = np.maximum(contact_oracle.friction_coefficient(speed, cp), cp.kinetic_friction)
                direction = np.where(
                    speed[:, None] > 0.0,
                    -vxy[slide] / np.maximum(speed, 1e-300)[:, None],
                    tang[slide] / mag[slide, None],
                )
                f_slide = (mu * fn[idx][slide])[:, None] * direction
                tang[slide] = f_slide
                self._anchor[idx[slide]] = xy[slide] + f_slide / stick_k
            ft[idx] = tang
        self._fn = fn
        self._ft = ft
        return np.column_stack((ft, fn))

    def implicit_normal_velocity(self, arm, rot, vz, spring, c, dt):
        """Corner normal velocities v+ at the end of the sub-step with the damping taken implicitly.

        The vertical velocities of the rigid robot respond to vertical corner forces f through
        A = U U^T, U_i = [1/sqrt(m), (R^T (r_i x z)) / sqrt(I)] (m total mass, I the base's
        principal moments, r_i from the centre of mass). Backward Euler on the damping,
        f = spring - C v+, gives (1 + dt A C) v+ = v + dt (A spring - g), solved with the
        push-through identity through
        a 4 x 4 system: as C dt grows every damped mode is stopped in one sub-step, never reversed.
        """
        u = self._u
        u[:, 0] = self._inv_sqrt_m[0]
        ang = np.column_stack((arm[:, 1], -arm[:, 0], np.zeros(16)))  # r x z
        u[:, 1:] = (ang @ rot) * self._inv_sqrt_m[1:]
        b = vz + dt * (u @ (u.T @ spring) - self.config.leg_dynamics.gravity_m_per_s2)
        cu = c[:, None] * u
        y = np.linalg.solve(self._eye4 + dt * (u.T @ cu), cu.T @ b)
        return b - dt * (u @ y)

    def finish_tick(self) -> None:
        pass

    def actuator_forces(self, p_cmd: np.ndarray) -> np.ndarray:
        wrench = np.hstack((self._foot_force_w, self._foot_moment_w))
        return self.motion.actuator_forces(
            self._orn, self.config.leg_dynamics.gravity_m_per_s2, wrench, p_cmd
        )

    def corner_forces(self) -> tuple[np.ndarray, np.ndarray]:
        return self._fn, self._ft

    def foot_forces(self) -> tuple[np.ndarray, np.ndarray]:
        return self._fn.reshape(4, 4).sum(axis=1), self._ft.reshape(4, 4, 2).sum(axis=1)


class ReferenceRigidLegs(RigidLegs):
    """RigidLegs with the legs' motion and the actuator forces in Python floats."""

    motion_class = ReferenceLegMotion
