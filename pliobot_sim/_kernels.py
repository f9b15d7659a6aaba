"""Compiled (numba) kernels of the reduced model with compliant feet (`sim.kernel: numba`).

Each is the reference (`sim.kernel: python`) written over plain arrays, with the same equations,
operations and order, so that the two agree to the last bit (test_sim_kernel):
`substep_compliant` is Simulator._substep_compliant (per sub-step: the contact); `crank_cosines`,
`prescribe_legs` and `advance_sole_angles` are Simulator._prescribe_legs (per tick: the legs'
kinematics and reaction); `actuator_forces` is Simulator._actuator_forces_prescribed. What keeps
them bit-identical:

- numba compiles IEEE-strict (no fastmath, so LLVM neither reassociates nor fuses a * b + c into
  an FMA), and its `**`, `%` (Python's floor modulo), `math.cos`, `sin`, `atan2`, `sqrt` call
  the same libm as CPython or follow CPython's algorithm;
- `math.hypot` is the exception: numba calls libm's hypot, CPython 3.11 its own correctly rounded
  `vector_norm` (they differ in the last bit for ~0.3% of arguments), so `py_hypot` below is
  CPython's algorithm (Modules/mathmodule.c, vector_norm for two coordinates);
- numpy's arctan2 and arccos (SIMD, not libm) stay numpy calls in the caller, between the kernels;
- the frame corners' mu(|v|) is contact.friction_coefficient's STEP blend written out in the
  order numpy evaluates it.

Arrays (all float64 unless said; `corner` rows are the 16 sole corners, foot-major):

- `prm` (P_SIZE,): constants, indices P_* below.
- `feet_tick` (4, 8): per foot, the sole centre D at the tick's start (body frame, 3), its velocity
  (3), the sole angle phi at the tick's start and its rate (`Simulator._prescribe_legs`).
- `leg_wrench` (6,): the legs' inertial reaction on the body, force and moment, body frame.
- `box` (8, 3): the frame plate's corners, body frame.
- state, updated in place: `corner` (16, 7) = anchor x, y | sole x, y | leg deflection q x, y |
  slip speed (world); `flags` (16, 2) bool = anchored, sliding; `foot_e` (4,) the soles' rise e.
- outputs, overwritten: `corner_fn` (16,), `corner_ft` (16, 2) world, `foot_wrench` (4, 6) per
  foot force and moment about D (world).

The first call compiles, ~4 s for all five, once: `cache=True` keeps the machine code in
__pycache__ next to this file (git-ignored), and a process that finds it there loads it in ~0.1 s
(bench_sim.py prints both).
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

# prm indices
P_KF = 0          # corner normal stiffness, corner_fraction * k (N / m^e), Eq. 27
P_EX = 1          # force exponent e
P_DD = 2          # damping depth d (m)
P_CM = 3          # corner damping cmax, corner_fraction * cmax (N s / m)
P_MU_S = 4
P_MU_K = 5
P_VS = 6          # stiction velocity (m/s)
P_VT = 7          # friction transition velocity (m/s)
P_KS = 8          # ground stick spring per corner (N/m)
P_CS = 9          # ground stick damper per corner (N s/m)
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
def substep_compliant(pos, lin, ang, rot, tau, dt, prm, feet_tick, leg_wrench, box, corner, flags, foot_e,
                      corner_fn, corner_ft, foot_wrench, pen):
    """One sub-step's contact wrench of the reduced model with compliant feet (the equations and
    their sources are in `Simulator._substep_compliant_python`'s comments and the module docstring
    of simulator.py: Eq. 27 normal law per corner, the sole's force balance by bracketed Newton,
    the stick anchor / mu(|v|) tangential law in series with the leg, the frame plate's corners).

    Args:
        pos, lin, ang: the base's centre of mass, velocity and angular velocity (world, 3-tuples).
        rot: the base's rotation matrix, row-major 9-tuple (pybullet getMatrixFromQuaternion).
        tau: time into the tick (s); dt: the sub-step (s).
        pen: the largest sole penetration so far this tick (m).
        The arrays as in the module docstring.

    Returns:
        (fx, fy, fz, mx, my, mz, pen, newton_iterations, work): the force at the base's centre of
        mass and the moment about it (world), the updated largest penetration, the most Newton
        iterations any sole took, and the power -sum f . R v_rel of the prescribed feet (W).
    """
    r00, r01, r02, r10, r11, r12, r20, r21, r22 = rot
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
    arms = np.empty((4, 3))
    d0 = np.empty(4)
    vels = np.empty((4, 5))
    rates = np.empty(4)
    live = np.empty(4, dtype=np.bool_)
    fs = np.empty(4)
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
    return fx, fy, fz, mx, my, mz, pen, newton_max, work


# -- per tick: the prescribed legs (Simulator._prescribe_legs) and their actuator forces ----------

# kin indices: link lengths (m), lm^2 and ln^2 (computed in Python: ** is libm pow), the cranks'
# neutral angles and arm offsets (rad), the actuators' directions u_i and neutral points e0_i (leg frame)
K_L1, K_L4, K_L2, K_LLEG, K_LM, K_LM2, K_LN2 = 0, 1, 2, 3, 4, 5, 6
K_TH0 = 7         # 2
K_BETA = 9        # 2
K_U = 11          # u_1 (x, y), u_2 (x, y)
K_E0 = 15         # e0_1 (x, y), e0_2 (x, y)
K_SIZE = 19

_D = 4            # LEG_POINTS.index("D")


@njit(cache=True)
def crank_cosines(p_end, kin, ex, ey, c):
    """Per actuator m (leg-major), the tip E = e0 + p u (ex, ey) and cos of the crank arm's angle
    from E's direction, (lm^2 + |E|^2 - ln^2) / (2 lm |E|) (the EF link's triangle, Eq. 11-14 as
    in LegKinematics.crank_angles_from_actuators). Returns False if some |c| > 1 (unreachable)."""
    ok = True
    lm, lm2, ln2 = kin[K_LM], kin[K_LM2], kin[K_LN2]
    for m in range(8):
        i = m & 1
        p = p_end[m]
        x = kin[K_E0 + 2 * i] + p * kin[K_U + 2 * i]
        y = kin[K_E0 + 2 * i + 1] + p * kin[K_U + 2 * i + 1]
        d2 = x * x + y * y
        cm = (lm2 + d2 - ln2) / (2.0 * lm * math.sqrt(d2))
        if not abs(cm) <= 1.0:
            ok = False
        ex[m], ey[m], c[m] = x, y, cm
    return ok


@njit(cache=True)
def prescribe_legs(alpha, p_end, kin, mounts, point_mass, ts, xh, acc, pts, jac, d1, lower, leg_wrench, feet_tick):
    """The legs' closed-chain poses at the tick's end and their reaction on the body: the per-tick
    part of Simulator._prescribe_legs (see its docstring), same operations in the same order.

    Args:
        alpha (8,): the crank arms' angles, atan2(E) + side acos(c) (numpy's, see the caller).
        p_end (8,): actuator displacements at the tick's end (m); kin (K_SIZE,) as above.
        mounts (4, 3): the legs' hinges O in the body frame; point_mass (9,): LEG_POINTS' masses.
        ts: the control period (s).
        xh (2, 108): LEG_POINTS (9, 4, 3) body frame at the tick's start and end, updated in place.
    Outputs (overwritten): acc (108,) the points' accelerations (second differences); pts (4, 9, 2)
        leg-frame points; jac (4, 6, 2) dA1/dP1, dA2/dP2, dP/dP2, dD/dP2, dF/dP1, dH/dP2; d1 (4, 2)
        dtheta_i/dP_i; lower (2, 4) D - A1, x row and y row; leg_wrench (6,) -sum m_k a_k, -sum X_k x m_k a_k (body);
        feet_tick[:, 0:6] D at the tick's start and its velocity over the tick (body frame).
    """
    l1, l4, l2, lleg, lm = kin[K_L1], kin[K_L4], kin[K_L2], kin[K_LLEG], kin[K_LM]
    two_pi, pi = 2.0 * math.pi, math.pi
    th = np.empty(8)
    for m in range(8):
        i = m & 1
        t0 = kin[K_TH0 + i]
        th[m] = t0 + ((alpha[m] - kin[K_BETA + i] - t0 + pi) % two_pi - pi)
    beta0, beta1 = kin[K_BETA], kin[K_BETA + 1]
    u0x, u0y, u1x, u1y = kin[K_U], kin[K_U + 1], kin[K_U + 2], kin[K_U + 3]
    e00, e01, e10, e11 = kin[K_E0], kin[K_E0 + 1], kin[K_E0 + 2], kin[K_E0 + 3]
    xn = np.empty(108)
    for leg in range(4):
        t1, t2 = th[2 * leg], th[2 * leg + 1]
        p1, p2 = p_end[2 * leg], p_end[2 * leg + 1]
        c1, s1, c2, s2 = math.cos(t1), math.sin(t1), math.cos(t2), math.sin(t2)
        cf, sf = math.cos(t1 + beta0), math.sin(t1 + beta0)
        ch, sh = math.cos(t2 + beta1), math.sin(t2 + beta1)
        a1x, a1y = l1 * c1, l1 * s1
        dx, dy = a1x + lleg * c2, a1y + lleg * s2
        pl = pts[leg]
        pl[0, 0], pl[0, 1] = 0.0, 0.0
        pl[1, 0], pl[1, 1] = a1x, a1y
        pl[2, 0], pl[2, 1] = l4 * c2, l4 * s2
        pl[3, 0], pl[3, 1] = a1x + l2 * c2, a1y + l2 * s2
        pl[4, 0], pl[4, 1] = dx, dy
        pl[5, 0], pl[5, 1] = e00 + p1 * u0x, e01 + p1 * u0y
        pl[6, 0], pl[6, 1] = lm * cf, lm * sf
        pl[7, 0], pl[7, 1] = e10 + p2 * u1x, e11 + p2 * u1y
        pl[8, 0], pl[8, 1] = lm * ch, lm * sh
        mx, my, mz = mounts[leg, 0], mounts[leg, 1], mounts[leg, 2]
        for k in range(9):
            o = 12 * k + 3 * leg
            xn[o], xn[o + 1], xn[o + 2] = pl[k, 0] + mx, 0.0 + my, pl[k, 1] + mz
        lower[0, leg], lower[1, leg] = dx - a1x, dy - a1y
        # d theta_i / d P_i (LegKinematics.crank_angle_derivatives, implicit differentiation)
        for i in range(2):
            ca, sa = (cf, sf) if i == 0 else (ch, sh)
            p = p_end[2 * leg + i]
            rx = lm * ca - (kin[K_E0 + 2 * i] + p * kin[K_U + 2 * i])
            ry = lm * sa - (kin[K_E0 + 2 * i + 1] + p * kin[K_U + 2 * i + 1])
            phi_t = 2.0 * (rx * -lm * sa + ry * lm * ca)
            phi_p = -2.0 * (rx * kin[K_U + 2 * i] + ry * kin[K_U + 2 * i + 1])
            d1[leg, i] = -phi_p / phi_t
        j1, j2 = d1[leg, 0], d1[leg, 1]
        jl = jac[leg]
        jl[0, 0], jl[0, 1] = -a1y * j1, a1x * j1                   # A1 / P1
        jl[1, 0], jl[1, 1] = -l4 * s2 * j2, l4 * c2 * j2           # A2 / P2
        jl[2, 0], jl[2, 1] = -l2 * s2 * j2, l2 * c2 * j2           # P / P2
        jl[3, 0], jl[3, 1] = -lleg * s2 * j2, lleg * c2 * j2       # D / P2
        jl[4, 0], jl[4, 1] = -lm * sf * j1, lm * cf * j1           # F / P1
        jl[5, 0], jl[5, 1] = -lm * sh * j2, lm * ch * j2           # H / P2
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
    / ts, phi1 = angle(D - A1) at the tick's end (numpy's atan2, see the caller); feet_tick[:, 6:8]."""
    two_pi, pi = 2.0 * math.pi, math.pi
    for leg in range(4):
        phi0 = feet_tick[leg, 6] + feet_tick[leg, 7] * ts
        feet_tick[leg, 6] = phi0
        feet_tick[leg, 7] = (((phi1[leg] - theta2_0) + pi) % two_pi - pi - phi0) / ts


@njit(cache=True)
def actuator_forces(rot, g, foot_wrench, acc, point_mass, neutral_angles, s_idx, s_val, s_cnt, p_cmd,
                    pts, jac, d1, kin, out):
    """Simulator._actuator_forces_prescribed (virtual work, cf. Eq. 18; see its docstring) over the
    arrays of `prescribe_legs`, same operations in the same order.

    Args:
        rot: the base's rotation matrix (row-major 9-tuple); g: gravity (m/s^2).
        foot_wrench (4, 6): the ground's force and moment about D on each foot (world).
        neutral_angles (6,): the neutral directions of OA1, OA2, EF, GH, A1D, A2P (rad).
        s_idx, s_val (8, n), s_cnt (8,): the rows of B^T K B, sparse (column, value), in order.
        p_cmd (8,): the commanded displacements; out (8,): the actuator forces (N).
    """
    pi, two_pi = math.pi, 2.0 * math.pi
    gx, gz = rot[6] * -g, rot[8] * -g                                          # R^T (0, 0, -g), x and z
    n01, n02, nef, ngh, nlo, ncp = (neutral_angles[0], neutral_angles[1], neutral_angles[2],
                                    neutral_angles[3], neutral_angles[4], neutral_angles[5])
    u0x, u0y, u1x, u1y = kin[K_U], kin[K_U + 1], kin[K_U + 2], kin[K_U + 3]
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
        for r in range(8):                                                   # B^T K B q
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
        inertial1 = (pm[1] * (ja1x * rel[1, 0] + ja1y * rel[1, 1])
                     + pm[3] * (ja1x * rel[3, 0] + ja1y * rel[3, 1])
                     + pm[4] * (ja1x * rel[4, 0] + ja1y * rel[4, 1])
                     + pm[5] * (u0x * rel[5, 0] + u0y * rel[5, 1])
                     + pm[6] * (jfx * rel[6, 0] + jfy * rel[6, 1]))
        inertial2 = (pm[2] * (ja2x * rel[2, 0] + ja2y * rel[2, 1])
                     + pm[3] * (jp2x * rel[3, 0] + jp2y * rel[3, 1])
                     + pm[4] * (jd2x * rel[4, 0] + jd2y * rel[4, 1])
                     + pm[7] * (u1x * rel[7, 0] + u1y * rel[7, 1])
                     + pm[8] * (jhx * rel[8, 0] + jhy * rel[8, 1]))
        f0, f1, f2 = foot_wrench[leg, 0], foot_wrench[leg, 1], foot_wrench[leg, 2]
        fbx = f0 * rot[0] + f1 * rot[3] + f2 * rot[6]                              # R^T F_D
        fbz = f0 * rot[2] + f1 * rot[5] + f2 * rot[8]
        m_hinge = -(foot_wrench[leg, 3] * rot[1] + foot_wrench[leg, 4] * rot[4] + foot_wrench[leg, 5] * rot[7])
        out[2 * leg] = inertial1 + spring1 - (ja1x * fbx + ja1y * fbz)
        out[2 * leg + 1] = inertial2 + spring2 - (jd2x * fbx + jd2y * fbz) - j2 * m_hinge
