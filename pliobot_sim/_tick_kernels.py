"""The simulator's per-tick arithmetic around Bullet, compiled (numba): the command and the state.

`command` clamps a tick's eight displacement rates (rate saturation, then the stroke) into the
commanded displacements and the effective rates; `state` assembles a tick's state from the
base's pose and velocity (pybullet's), the legs' end-of-tick feet and the contact forces, and
says whether it is inside the divergence limits. For the compiled leg models
(legs.base.CompiledContactLegs) the tick is fused into two calls: `tick_start` (the command, then
the legs' motion over the tick) and `tick_end` (the actuator forces, then the state), so that
per sub-step Python does only the pybullet calls and the contact kernel's
(legs/_contact_kernel.py); any other leg model goes method by method through `command` and
`state`. Each is the Python form it replaces (test/sim/reference_sim.py), in the same
operations and order, compiled IEEE-strict (no fastmath, no FMA contraction), so the trajectory is
bit-identical (test/sim/test_tick_kernels.py); the one exception is stated there.

The simulator's constants and command live in one record (pliobot_msgs_py.compiled), its
fields SIM_FIELDS; `state` writes one float64 array, STATE_SIZE long, laid out by the S_* slices
below, of which SimState's arrays are views (a fresh array per tick).
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from pliobot_sim._bullet_rotation import rotation
from pliobot_sim.legs._motion_kernels import actuator_forces_record, advance_record

SIM_FIELDS = [
    ("p_cmd", np.float64, (8,)),
    ("v", np.float64, (8,)),
    ("rate_limit", np.float64, ()),
    ("stroke", np.float64, ()),
    ("ts", np.float64, ()),
    ("gravity", np.float64, ()),
    ("speed_limit", np.float64, ()),
    ("penetration_limit", np.float64, ()),
    ("d_offset", np.int64, ()),
]
"""The simulator's record: the displacements commanded (m) and their rates over the last tick
(m/s), updated in place; the rate saturation (m/s), the stroke (m), the control period (s),
gravity (m/s^2), the divergence limits on the body's speed (m/s) and the penetration (m), and
where the sole centres D start in the legs' 108 points."""

# state layout (float64 offsets)
S_POS = slice(0, 3)
S_ORN = slice(3, 7)
S_LIN = slice(7, 10)
S_ANG = slice(10, 13)
S_YAW = 13
S_P = slice(14, 22)  # actuator displacements (m)
S_V = slice(22, 30)  # actuator rates (m/s)
S_F = slice(30, 38)  # actuator forces (N)
S_FEET = slice(38, 50)  # sole centres D, world (4, 3)
S_FN = slice(50, 54)  # per foot normal force (N)
S_FT = slice(54, 62)  # per foot tangential force, world (4, 2)
S_PEN = 62  # the deepest sole corner this tick (m)
STATE_SIZE = 63

# returned by `state`: the state is inside the limits, or which check the slow path should name
STATE_OK = 0
STATE_OUTSIDE = 1
# returned by `tick_start` in place of a rate's index: every rate was finite; some displacement is
# out of the linkage's reach (the caller names it)
COMMAND_OK = -1
COMMAND_UNREACHABLE = -2


@njit(cache=True)
def command(rates, sim):
    """The tick's command from the requested `rates` (8,) and the last displacements, in the
    record `sim` (SIM_FIELDS): p_cmd <- clip(p_cmd + clip(rates, +-rate_limit) ts, +-stroke),
    v = (the new p_cmd - the old) / ts. Returns (index of the first non-finite rate or
    COMMAND_OK, the number of actuators clamped); with a non-finite rate nothing is written."""
    r_ = sim[0]
    p_cmd, rate_out, rate_limit, stroke, ts = r_.p_cmd, r_.v, r_.rate_limit, r_.stroke, r_.ts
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
        rate_out[m] = (clipped - p_cmd[m]) / ts
        p_cmd[m] = clipped
    return COMMAND_OK, clamped


@njit(cache=True)
def state(
    pos,
    orn,
    lin,
    ang,
    points_end,
    sole_rise,
    corner_fn,
    corner_ft,
    force,
    max_penetration,
    sim,
    out,
):
    """Fill `out` (STATE_SIZE,) with a tick's state: the base's `pos`, `orn` (x, y, z, w), `lin`,
    `ang` (pybullet's tuples; the rotation as Bullet computes it, pliobot_sim._bullet_rotation),
    the yaw atan2(2(wz + xy), 1 - 2(y^2 + z^2)), the actuators' displacements and rates (the
    record `sim`'s p_cmd, v) and `force` (8,), the sole centres D in the world (the legs'
    end-of-tick points `points_end` (108,) from d_offset, turned by the rotation, moved by `pos`,
    risen by `sole_rise`), per foot the sum of its four corners' `corner_fn` (16,), `corner_ft`
    (16, 2), and `max_penetration`. Returns STATE_OK, or STATE_OUTSIDE if some value is not
    finite, the body's speed reaches 0.999 speed_limit or `max_penetration` exceeds
    penetration_limit (the caller then names it)."""
    r_ = sim[0]
    p, v, d_offset = r_.p_cmd, r_.v, r_.d_offset
    speed_limit, penetration_limit = r_.speed_limit, r_.penetration_limit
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
            out[38 + 3 * i + j] = (
                a0 * rot[3 * j] + a1 * rot[3 * j + 1] + a2 * rot[3 * j + 2]
            ) + pos[j]
        out[38 + 3 * i + 2] += sole_rise[i]
        k = 4 * i
        out[50 + i] = corner_fn[k] + corner_fn[k + 1] + corner_fn[k + 2] + corner_fn[k + 3]
        for c in range(2):
            out[54 + 2 * i + c] = (
                corner_ft[k, c] + corner_ft[k + 1, c] + corner_ft[k + 2, c] + corner_ft[k + 3, c]
            )
    out[S_PEN] = max_penetration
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


@njit(cache=True)
def tick_start(rates, sim, motion, legs):
    """A compiled leg model's tick up to its sub-steps: `command`, then the sole corners' deepest
    point reset and the legs' motion to the new displacements (legs._motion_kernels.advance over
    the record `motion`; `legs` the leg model's record). Returns (`command`'s first value, or
    COMMAND_UNREACHABLE if a displacement is out of the linkage's reach, the number clamped)."""
    bad, clamped = command(rates, sim)
    if bad != COMMAND_OK:
        return bad, clamped
    r_ = sim[0]
    legs[0].pen = 0.0
    if not advance_record(r_.p_cmd, r_.ts, motion):
        return COMMAND_UNREACHABLE, clamped
    return COMMAND_OK, clamped


@njit(cache=True)
def tick_end(pos, orn, lin, ang, orn_substep, sim, motion, legs, out):
    """A compiled leg model's tick after its sub-steps: the actuator forces along the tick's motion
    (legs._motion_kernels.actuator_forces, the last sub-step's orientation `orn_substep`), then
    `state` from the base's state now and the records. Returns `state`'s verdict."""
    r_, m, w = sim[0], motion[0], legs[0]
    actuator_forces_record(orn_substep, r_.gravity, w.foot_wrench, r_.p_cmd, motion)
    return state(
        pos, orn, lin, ang, m.xh[1], w.sole_rise, w.corner_fn, w.corner_ft, m.force, w.pen, sim, out
    )
