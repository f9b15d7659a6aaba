"""The simulator's per-tick arithmetic around Bullet, compiled (numba): the command and the state.

`command` clamps a tick's eight displacement rates (rate saturation, then the stroke) and gives
the clamped displacements and the effective rates; `state` assembles a tick's state from the
base's pose and velocity (pybullet's), the legs' end-of-tick feet and the contact forces, and
says whether it is inside the divergence limits. `Simulator.step` calls each once per tick; per
sub-step Python then does only the pybullet calls and the leg model's contact kernel
(legs/_contact_kernel.py). Each is the Python form it replaces (test/sim/reference_sim.py), in
the same operations and order, compiled IEEE-strict (no fastmath, no FMA contraction), so the
trajectory is bit-identical (test/sim/test_tick_kernels.py); the one exception is stated there.

`state` writes one float64 array, STATE_SIZE long, laid out by the S_* slices below; SimState's
arrays are views into it (a fresh array per tick).
"""

from __future__ import annotations

import math

from numba import njit

from pliobot_sim._bullet_rotation import rotation

# state layout (float64 offsets)
S_POS = slice(0, 3)
S_ORN = slice(3, 7)
S_LIN = slice(7, 10)
S_ANG = slice(10, 13)
S_YAW = 13
S_P = slice(14, 22)            # actuator displacements (m)
S_V = slice(22, 30)            # actuator rates (m/s)
S_F = slice(30, 38)            # actuator forces (N)
S_FEET = slice(38, 50)         # sole centres D, world (4, 3)
S_FN = slice(50, 54)           # per foot normal force (N)
S_FT = slice(54, 62)           # per foot tangential force, world (4, 2)
STATE_SIZE = 62

# returned by `state`: the state is inside the limits, or which check the slow path should name
STATE_OK = 0
STATE_OUTSIDE = 1


@njit(cache=True)
def command(rates, p_cmd, rate_limit, stroke, ts, p_out, rate_out):
    """The tick's command from the requested `rates` (8,) and the last displacements `p_cmd`:
    p_out = clip(p_cmd + clip(rates, +-rate_limit) ts, +-stroke), rate_out = (p_out - p_cmd) / ts.
    Returns (index of the first non-finite rate or -1, the number of actuators clamped); with a
    non-finite rate nothing is written."""
    for m in range(8):
        if not math.isfinite(rates[m]):
            return m, 0
    clamped = 0
    for m in range(8):
        r = rates[m]
        limited = min(max(r, -rate_limit), rate_limit)
        target = p_cmd[m] + limited * ts
        clipped = min(max(target, -stroke), stroke)
        if limited != r or clipped != target:
            clamped += 1
        p_out[m] = clipped
        rate_out[m] = (clipped - p_cmd[m]) / ts
    return -1, clamped


@njit(cache=True)
def state(pos, orn, lin, ang, points_end, d_offset, sole_rise, corner_fn, corner_ft, p, v, force,
          max_penetration, speed_limit, penetration_limit, out):
    """Fill `out` (STATE_SIZE,) with a tick's state: the base's `pos`, `orn` (x, y, z, w), `lin`,
    `ang` (pybullet's tuples; the rotation as Bullet computes it, pliobot_sim._bullet_rotation), the yaw atan2(2(wz + xy), 1 - 2(y^2 +
    z^2)), the actuators' `p`, `v`, `force` (8,), the sole centres D in the world (the legs'
    end-of-tick points `points_end` (108,) from `d_offset`, turned by the rotation, moved by `pos`, risen
    by `sole_rise`) and per foot the sum of its four corners' `corner_fn` (16,), `corner_ft`
    (16, 2). Returns STATE_OK, or STATE_OUTSIDE if some value is not finite, the body's speed
    reaches 0.999 `speed_limit` or `max_penetration` exceeds `penetration_limit` (the caller then
    names it)."""
    rot = rotation(orn)
    for j in range(3):
        out[j] = pos[j]
        out[7 + j] = lin[j]
        out[10 + j] = ang[j]
    for j in range(4):
        out[3 + j] = orn[j]
    x, y, z, w = orn[0], orn[1], orn[2], orn[3]
    out[S_YAW] = math.atan2(2.0 * (w * z + x * y), 1.0 - 2.0 * (y * y + z * z))
    for m in range(8):
        out[14 + m] = p[m]
        out[22 + m] = v[m]
        out[30 + m] = force[m]
    for i in range(4):
        o = d_offset + 3 * i
        a0, a1, a2 = points_end[o], points_end[o + 1], points_end[o + 2]
        for j in range(3):
            out[38 + 3 * i + j] = (a0 * rot[3 * j] + a1 * rot[3 * j + 1] + a2 * rot[3 * j + 2]) + pos[j]
        out[38 + 3 * i + 2] += sole_rise[i]
        k = 4 * i
        out[50 + i] = corner_fn[k] + corner_fn[k + 1] + corner_fn[k + 2] + corner_fn[k + 3]
        for c in range(2):
            out[54 + 2 * i + c] = (corner_ft[k, c] + corner_ft[k + 1, c] + corner_ft[k + 2, c]
                                   + corner_ft[k + 3, c])
    for j in range(7):
        if not math.isfinite(out[j]):
            return STATE_OUTSIDE
    for m in range(8):
        if not math.isfinite(p[m]):
            return STATE_OUTSIDE
    speed2 = lin[0] * lin[0] + lin[1] * lin[1] + lin[2] * lin[2]
    bound = 0.999 * speed_limit
    if not (speed2 < bound * bound) or not max_penetration <= penetration_limit:
        return STATE_OUTSIDE
    return STATE_OK
