"""The controller core's tick, compiled (numba): phases, trajectory, foot targets, IK, limits.

`tick(t_s, steps, current, k, out)` is the controller's one tick path
(`pliobot_control.controller.LocomotionController`): the gait phases at t + Ts (Python's float
`%`, which numba's is bit for bit, negative and zero arguments included), the foot trajectory's
shape once per group of legs that share a phase offset (`pliobot_control.trajectory.unit_shape`,
the trajectory's one implementation), the foot targets around the neutral foot point, the leg's
inverse kinematics (`_ik`, from `LegKinematics.ik_constants()`) once per distinct foot point of
a group, then the amplitude and rate limits with their counts
(`pliobot_control.driving.limit_rates`, the limits' one implementation). Any gait of
`pliobot_control.gait.GAIT_OFFSETS` goes through it: `pack` orders the legs by group. Compiled
IEEE-strict (no fastmath, no FMA contraction; acos, atan2, sin, cos from libm as in CPython's
math module), so its values are the plain-Python oracle's to the last bit
(test/control/reference_controller.py; test/control/test_tick_kernel.py,
test/control/test_controller.py). The controller enters it through
`pliobot_sim.model.compiled.entry_point`.

A foot point out of the leg's reach: `tick` returns (-1 - i, 0) for the first leg i (0-based,
in evaluation order) whose point is out of reach, with that point in out[O_XS + i],
out[O_YS + i]; the controller names it through the leg's own IK (`actuators_from_foot`).

Arrays (float64): `k` (K_SIZE,) the constants, offsets K_* below, packed once per configuration
by `pack`; `out` (OUT_SIZE,) the tick's values, offsets O_* below, per leg 1..4 in leg order.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from pliobot_sim.model.kinematics import SCALAR_IK_CONSTANTS

from pliobot_control.driving import limit_rates
from pliobot_control.trajectory import T_SIZE, unit_shape

# k offsets
K_FREQUENCY = 0      # gait frequency f (Hz)
K_TS = 1             # control period Ts (s)
K_OFFSET = 2         # each leg's phase offset (4)
K_ORDER = 6          # the legs (0-based) in evaluation order, grouped by phase offset (4)
K_FIRST = 10         # each leg's group's first leg in that order (4)
K_NEUTRAL = 14       # neutral foot x, y (m) (2)
K_LIFT = 16          # lift h (m)
K_STROKE = 17        # amplitude limit (m)
K_MAX_STEP = 18      # rate limit x Ts: the most one tick moves (m)
K_INV_TS = 19        # 1 / Ts
K_IK = 20            # LegKinematics.ik_constants() (IK_SIZE), named by SCALAR_IK_CONSTANTS
IK_SIZE = len(SCALAR_IK_CONSTANTS)
K_TRAJECTORY = K_IK + IK_SIZE  # the trajectory's constants (trajectory.T_SIZE)
K_SIZE = K_TRAJECTORY + T_SIZE


def _ik_at(name: str) -> int:
    """Where `ik_constants()`'s value `name` sits in `k`."""
    return K_IK + SCALAR_IK_CONSTANTS.index(name)


IK_L1 = _ik_at("l1")
IK_L_LEG = _ik_at("l_leg")
IK_LM = _ik_at("lm")
IK_L1_SQ = _ik_at("l1_sq")
IK_L_LEG_SQ = _ik_at("l_leg_sq")
IK_TWO_L1_L_LEG = _ik_at("two_l1_l_leg")
IK_LN_SQ = _ik_at("ln_sq")
IK_NEG_L_LEG = _ik_at("neg_l_leg")
IK_ELBOW = _ik_at("elbow")
IK_ROOT1 = _ik_at("root1")
IK_ROOT2 = _ik_at("root2")
IK_BETA1 = _ik_at("beta1")
IK_BETA2 = _ik_at("beta2")
IK_U1X = _ik_at("u1x")
IK_U1Y = _ik_at("u1y")
IK_U2X = _ik_at("u2x")
IK_U2Y = _ik_at("u2y")
IK_E1X = _ik_at("e1x")
IK_E1Y = _ik_at("e1y")
IK_E2X = _ik_at("e2x")
IK_E2Y = _ik_at("e2y")

# out offsets
O_PHASES = 0         # (4,) leg phases at t + Ts
O_XS = 4             # (4,) foot target x (m)
O_YS = 8             # (4,) foot target y (m)
O_TARGETS = 12       # (8,) IK displacements before limiting (m)
O_RATES = 20         # (8,) limited rates (m/s)
O_COMMANDED = 28     # (8,) current + limited rate x Ts (m)
OUT_SIZE = 36


def groups(offsets) -> tuple[tuple[int, ...], tuple[int, ...]]:
    """(order, first) for four legs' phase offsets: the legs (0-based) grouped by offset, the
    groups in the order their offsets first appear; each leg's group's first leg."""
    distinct = sorted(set(offsets), key=list(offsets).index)
    order = tuple(i for o in distinct for i in range(4) if offsets[i] == o)
    first = tuple(order[[offsets[j] for j in order].index(offsets[i])] for i in range(4))
    return order, first


def pack(frequency_hz, ts, offsets, neutral_x, neutral_y, lift, stroke, max_step, inv_ts,
         trajectory_constants, ik_constants) -> np.ndarray:
    """The constants array `k` (K_SIZE,) as float64: the gait (frequency, four legs' phase
    offsets), Ts, the foot's neutral point and lift, the limits (stroke, rate limit x Ts, 1 / Ts),
    the trajectory's constants (`UnitTrajectory.constants`) and the leg's IK constants."""
    if len(ik_constants) != IK_SIZE:
        raise ValueError(f"ik_constants has {len(ik_constants)} values, the kernel reads {IK_SIZE}")
    if len(offsets) != 4:
        raise ValueError(f"the gait gives {len(offsets)} phase offsets, the kernel reads 4")
    order, first = groups(offsets)
    k = np.zeros(K_SIZE)
    k[K_FREQUENCY], k[K_TS] = frequency_hz, ts
    k[K_OFFSET:K_OFFSET + 4] = offsets
    k[K_ORDER:K_ORDER + 4] = order
    k[K_FIRST:K_FIRST + 4] = first
    k[K_NEUTRAL], k[K_NEUTRAL + 1], k[K_LIFT] = neutral_x, neutral_y, lift
    k[K_STROKE], k[K_MAX_STEP], k[K_INV_TS] = stroke, max_step, inv_ts
    k[K_IK:K_IK + IK_SIZE] = ik_constants
    k[K_TRAJECTORY:K_TRAJECTORY + T_SIZE] = trajectory_constants
    return k


@njit(cache=True)
def _actuator(alpha, ex, ey, ux, uy, lm, ln_sq, root):
    """The displacement along (ux, uy) from (ex, ey) that puts the crank arm's tip, at angle
    `alpha`, a link ln from the actuator (the quadratic's `root` branch); NaN if out of reach."""
    wx = ex - lm * math.cos(alpha)
    wy = ey - lm * math.sin(alpha)
    b = wx * ux + wy * uy
    disc = b * b - (wx * wx + wy * wy - ln_sq)
    if disc < 0.0:
        return math.nan
    return -b + root * math.sqrt(disc)


@njit(cache=True)
def _ik(x, y, k, out, o):
    """`LegKinematics.scalar_ik` at (x, y) into out[o], out[o + 1]; False if out of reach."""
    l1, ll, lm = k[IK_L1], k[IK_L_LEG], k[IK_LM]
    c = (x * x + y * y - k[IK_L1_SQ] - k[IK_L_LEG_SQ]) / k[IK_TWO_L1_L_LEG]
    if not -1.0 <= c <= 1.0:
        return False
    delta = k[IK_ELBOW] * math.acos(c)
    theta1 = math.atan2(y, x) - math.atan2(k[IK_NEG_L_LEG] * math.sin(delta), l1 + ll * math.cos(delta))
    ln_sq = k[IK_LN_SQ]
    p1 = _actuator(theta1 + k[IK_BETA1], k[IK_E1X], k[IK_E1Y], k[IK_U1X], k[IK_U1Y], lm,
                   ln_sq, k[IK_ROOT1])
    if math.isnan(p1):
        return False
    p2 = _actuator(theta1 - delta + k[IK_BETA2], k[IK_E2X], k[IK_E2Y], k[IK_U2X], k[IK_U2Y],
                   lm, ln_sq, k[IK_ROOT2])
    if math.isnan(p2):
        return False
    out[o] = p1
    out[o + 1] = p2
    return True


@njit(cache=True)
def foot_points(t, steps, k, out):
    """The four legs' phases at time t and foot targets for step amplitudes `steps` (4,) into
    out[O_PHASES], out[O_XS], out[O_YS]; the trajectory evaluated once per group."""
    base = k[K_FREQUENCY] * t
    nx, ny, lift = k[K_NEUTRAL], k[K_NEUTRAL + 1], k[K_LIFT]
    phase = fx = y = 0.0
    for j in range(4):
        i = int(k[K_ORDER + j])
        if int(k[K_FIRST + i]) == i:   # a group's first leg: its phase and shape
            phase = (base + k[K_OFFSET + i]) % 1.0
            fx, fy = unit_shape(phase, 0, k, K_TRAJECTORY)
            y = ny + lift * fy
        out[O_PHASES + i] = phase
        out[O_XS + i] = nx + steps[i] * fx
        out[O_YS + i] = y


@njit(cache=True)
def tick(t_s, steps, current, k, out):
    """One tick for step amplitudes `steps` (4,) and actuator positions `current` (8,) into `out`:
    the feet at t_s + Ts, their IK, the limited rates. Returns (amplitude-limited count,
    rate-limited count), or (-1 - i, 0) if leg i's foot point is out of reach (see above)."""
    foot_points(t_s + k[K_TS], steps, k, out)
    for j in range(4):
        i = int(k[K_ORDER + j])
        first = int(k[K_FIRST + i])
        x = out[O_XS + i]
        if first != i and x == out[O_XS + first]:   # the group's memo: an equal point,
            out[O_TARGETS + 2 * i] = out[O_TARGETS + 2 * first]           # the same
            out[O_TARGETS + 2 * i + 1] = out[O_TARGETS + 2 * first + 1]   # displacements
        elif not _ik(x, out[O_YS + i], k, out, O_TARGETS + 2 * i):
            return -1 - i, 0
    return limit_rates(out, O_TARGETS, current, k[K_STROKE], k[K_MAX_STEP], k[K_INV_TS], out,
                       O_RATES, O_COMMANDED)
