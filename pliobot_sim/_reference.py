"""The pure-Python reference of the default model's sub-step (compliant feet, reduced legs).

`Simulator._substep_compliant` below is what `sim.kernel: python` runs, in plain Python floats;
`sim.kernel: numba` runs the same operations compiled (`_kernels.substep_compliant`), and
test_sim_kernel holds the two states exactly equal. It lives apart from simulator.py so that the
simulator reads as the model; this file is the reference that proves the kernel. The physics it
implements is described in simulator.py's module docstring.
"""

from __future__ import annotations

import math

from pliobot_sim.model import contact as contact_law


class CompliantSubstepReference:
    """Mixin of `Simulator`: every attribute it reads is set by Simulator.reset() and
    Simulator._init_fast_contact()."""

    def _substep_compliant(self, dt: float, tau: float) -> None:
        """Reduced model, compliant feet: contact of the 16 sole corners and the 8 frame corners from
        the base state and the prescribed feet (tau s into the tick), summed with the legs' reaction
        into one force at the base's centre of mass and one moment about it, both WORLD_FRAME
        (pybullet's base frame is its inertial frame; external forces are cleared after each step,
        so this runs before every stepSimulation)."""
        pb, cid, bid = self._pb, self._cid, self._id
        pos, orn = pb.getBasePositionAndOrientation(bid, physicsClientId=cid)
        lin, ang = pb.getBaseVelocity(bid, physicsClientId=cid)
        rot = pb.getMatrixFromQuaternion(orn)
        r00, r01, r02, r10, r11, r12, r20, r21, r22 = rot
        px, py, pz = pos
        vx, vy, vz = lin
        wx, wy, wz = ang
        lf0, lf1, lf2 = self._legf_l
        lm0, lm1, lm2 = self._legm_l
        fx = r00 * lf0 + r01 * lf1 + r02 * lf2
        fy = r10 * lf0 + r11 * lf1 + r12 * lf2
        fz = r20 * lf0 + r21 * lf1 + r22 * lf2
        mx = r00 * lm0 + r01 * lm1 + r02 * lm2
        my = r10 * lm0 + r11 * lm1 + r12 * lm2
        mz = r20 * lm0 + r21 * lm1 + r22 * lm2
        sxl, syl, reach = self._sxl, self._syl, self._sole_reach
        anch, anch_on, el, fnl, ftl, ffl, fml = (self._anch, self._anch_on, self._el, self._fnl, self._ftl,
                                                 self._ffl, self._fml)
        slide_on, sole, slip = self._slide_on, self._sole, self._slip
        ks, cs, mu_s, mu_k, vs, vt = self._stick_ground_k, self._stick_c, self._mu_s, self._mu_k, self._vs, self._vt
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
            ffl[3 * i:3 * i + 3] = (0.0, 0.0, 0.0)
            fml[3 * i:3 * i + 3] = (0.0, 0.0, 0.0)

        newton_max = self._newton_max
        pen = self._pen_l
        work = 0.0
        d0s, dds, ph0, dph = self._d0_l, self._dd_l, self._phi0_l, self._dphi_l
        for i in range(4):
            k4 = 4 * i
            d0x, d0y, d0z = d0s[i]
            ddx, ddy, ddz = dds[i]
            bx, by, bz = d0x + ddx * tau, d0y + ddy * tau, d0z + ddz * tau
            dax = r00 * bx + r01 * by + r02 * bz
            day = r10 * bx + r11 * by + r12 * bz
            daz = r20 * bx + r21 * by + r22 * bz
            if pz + daz > reach:  # the whole sole is in the air (the rise e only lifts it)
                el[i] *= relax   # the massless sole relaxes on its leg's spring and damper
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
                arms.append((r00 * cbx + r01 * cby + r02 * cbz, r10 * cbx + r11 * cby + r12 * cbz, az))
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
            for it in range(60):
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
                        sp = kf * p ** ex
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
            fnl[k4:k4 + 4] = fs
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
                cx, cy = px + ax, py + ay              # the nominal corner (rigid-leg sole), world
                cvx, cvy, ux, uy, uz = vels[j]
                a, sl, dl = anch[kj], sole[kj], dlt[kj]
                if not anch_on[kj]:  # touch-down: sole at the nominal corner, stuck there
                    a[0], a[1] = sl[0], sl[1] = cx, cy
                    dl[0] = dl[1] = 0.0
                    anch_on[kj] = True
                    slide_on[kj] = False
                    slip[kj] = 0.0
                # Massless sole corner s = n + q between the leg's tangential spring kx and damper
                # cx on the deflection q (to the nominal corner n) and the ground's stick spring ks +
                # damper cs (to the anchor a), backward Euler:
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
                        speed = hypot(cx + (f0 * tx + cxdt * dl[0]) * inv_kxc - s0x,
                                      cy + (f0 * ty + cxdt * dl[1]) * inv_kxc - s0y) * inv_dt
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
            ffl[3 * i:3 * i + 3] = (sfx, sfy, sfz)
            # moment about D = sum r_j x f_j - r_D x F
            fml[3 * i:3 * i + 3] = (smx - (day * sfz - daz * sfy), smy - (daz * sfx - dax * sfz),
                                    smz - (dax * sfy - day * sfx))
        # the frame plate's corners: same normal law (damping bounded for implicit-Euler stability),
        # kinetic friction; a tipped robot lands on its frame instead of falling through the ground
        for bx, by, bz in self._box_l:
            az = r20 * bx + r21 * by + r22 * bz
            depth = -(pz + az)
            if depth <= 0.0:
                continue
            ax = r00 * bx + r01 * by + r02 * bz
            ay = r10 * bx + r11 * by + r12 * bz
            cvx = vx + wy * az - wz * ay
            cvy = vy + wz * ax - wx * az
            cvz = vz + wx * ay - wy * ax
            x = min(depth / self._dd, 1.0)
            cc = min(self._cm * x * x * (3.0 - 2.0 * x), self.robot.total_mass_kg / (8.0 * dt))
            fn = self._kf * depth ** self._ex - cc * cvz
            if fn <= 0.0:
                continue
            speed = hypot(cvx, cvy)
            mu = float(contact_law.friction_coefficient(speed, self.config.contact))
            scale = mu * fn / max(speed, 1e-12)
            tx, ty = -scale * cvx, -scale * cvy
            fx += tx
            fy += ty
            fz += fn
            mx += ay * fn - az * ty
            my += az * tx - ax * fn
            mz += ax * ty - ay * tx
        self._pen_l = pen
        self._rot_l = rot
        self._newton_max = newton_max
        self._apply_substep_wrench(pos, (fx, fy, fz), (mx, my, mz), work, dt)
