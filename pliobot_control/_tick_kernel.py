"""The control law's compiled functions (numba): the tick, the trajectory's shape, the limits.

`tick(t_s, steps, current, k, out)` is the controller's one tick path
(`pliobot_control.controller.LocomotionController`): the gait phases at t + Ts (Python's float
`%`, which numba's is bit for bit, negative and zero arguments included), the foot trajectory's
shape (`unit_shape`) once per group of legs that share a phase offset, the foot targets around
the neutral foot point (`foot_points`), the leg's inverse kinematics (`_ik`, from
`LegKinematics.ik_constants()`) once per distinct foot point of a group, then the amplitude and
rate limits with their counts (`limit_rates`). Any four phase offsets go through it (every gait
of `pliobot_control.gait.GAIT_OFFSETS`): `pack` orders the legs by group.

`unit_shape` is the foot trajectory's one implementation (Eqs. 44-46; its constants, offsets T_*
below, from `pliobot_control.trajectory.constants`) and `limit_rates` the limits' one: Python
reaches them through `trajectory` (`UnitTrajectory.shape`, `foot_offset` and its derivatives,
over arrays through the compiled loop `unit_shapes`) and `driving` (`DrivingSignals.limit`).
They live in this file, beside the kernel that calls them, because numba checks a cached
function against its own file only: a formula in another file could change under a stale
cached kernel.

Compiled IEEE-strict (no fastmath, no FMA contraction; acos, atan2, sin, cos from libm as in
CPython's math module), so the values are the plain-Python oracle's to the last bit
(test/control/reference_controller.py; test/control/test_tick_kernel.py,
test/control/test_controller.py, test_trajectory.py, test_driving.py). The controller enters
the tick through `pliobot_sim.model.compiled.entry_point`.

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

from pliobot_sim.model._leg_kernels import OK as IK_OK
from pliobot_sim.model._leg_kernels import foot_to_actuators
from pliobot_sim.model.kinematics import SCALAR_IK_CONSTANTS

_TWO_PI = 2.0 * math.pi

# A trajectory's constants (`trajectory.constants`): the blend, then per axis its pieces
# (p1, p0, 1 / width, a, b), walked in order (the first with phase < p1), x's a centred (a - 1/2)
T_QUINTIC = 0  # 1.0 quintic blend, 0.0 cycloid
T_X_COUNT = 1  # number of x pieces
T_Y_COUNT = 2  # number of y pieces
PIECE_SIZE = 5
MAX_PIECES = 4
T_X = 3  # x pieces, PIECE_SIZE each, MAX_PIECES at most
T_Y = T_X + PIECE_SIZE * MAX_PIECES
T_SIZE = T_Y + PIECE_SIZE * MAX_PIECES


# k offsets
K_FREQUENCY = 0  # gait frequency f (Hz)
K_TS = 1  # control period Ts (s)
K_OFFSET = 2  # each leg's phase offset (4)
K_ORDER = 6  # the legs (0-based) in evaluation order, grouped by phase offset (4)
K_FIRST = 10  # each leg's group's first leg in that order (4)
K_NEUTRAL = 14  # neutral foot x, y (m) (2)
K_LIFT = 16  # lift h (m)
K_STROKE = 17  # amplitude limit (m)
K_MAX_STEP = 18  # rate limit x Ts: the most one tick moves (m)
K_INV_TS = 19  # 1 / Ts
K_IK = 20  # LegKinematics.ik_constants() (IK_SIZE), named by SCALAR_IK_CONSTANTS
IK_SIZE = len(SCALAR_IK_CONSTANTS)
K_TRAJECTORY = K_IK + IK_SIZE  # the trajectory's constants (T_SIZE)
K_SIZE = K_TRAJECTORY + T_SIZE


# out offsets
O_PHASES = 0  # (4,) leg phases at t + Ts
O_XS = 4  # (4,) foot target x (m)
O_YS = 8  # (4,) foot target y (m)
O_TARGETS = 12  # (8,) IK displacements before limiting (m)
O_RATES = 20  # (8,) limited rates (m/s)
O_COMMANDED = 28  # (8,) current + limited rate x Ts (m)
OUT_SIZE = 36


def groups(offsets) -> tuple[tuple[int, ...], tuple[int, ...]]:
    """(order, first) for four legs' phase offsets: the legs (0-based) grouped by offset, the
    groups in the order their offsets first appear; each leg's group's first leg."""
    distinct = sorted(set(offsets), key=list(offsets).index)
    order = tuple(i for o in distinct for i in range(4) if offsets[i] == o)
    first = tuple(order[[offsets[j] for j in order].index(offsets[i])] for i in range(4))
    return order, first


def pack(
    frequency_hz,
    ts,
    offsets,
    neutral_x,
    neutral_y,
    lift,
    stroke,
    max_step,
    inv_ts,
    trajectory_constants,
    ik_constants,
) -> np.ndarray:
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
    k[K_OFFSET : K_OFFSET + 4] = offsets
    k[K_ORDER : K_ORDER + 4] = order
    k[K_FIRST : K_FIRST + 4] = first
    k[K_NEUTRAL], k[K_NEUTRAL + 1], k[K_LIFT] = neutral_x, neutral_y, lift
    k[K_STROKE], k[K_MAX_STEP], k[K_INV_TS] = stroke, max_step, inv_ts
    k[K_IK : K_IK + IK_SIZE] = ik_constants
    k[K_TRAJECTORY : K_TRAJECTORY + T_SIZE] = trajectory_constants
    return k


@njit(cache=True, inline="always")
def _blend(s, order, quintic):
    """The quintic q(s) or the cycloid c(s), or its first or second derivative in s."""
    if quintic:
        if order == 0:
            return s * s * s * (10.0 + s * (-15.0 + 6.0 * s))
        if order == 1:
            return 30.0 * s * s * (1.0 - s) * (1.0 - s)
        return 60.0 * s * (1.0 - s) * (1.0 - 2.0 * s)
    if order == 0:
        return s - math.sin(_TWO_PI * s) / _TWO_PI
    if order == 1:
        return 1.0 - math.cos(_TWO_PI * s)
    return _TWO_PI * math.sin(_TWO_PI * s)


@njit(cache=True, inline="always")
def _axis(phase, order, k, base, count, quintic):
    """One axis: the first piece with phase < p1, `a + b blend(s)` (a flat piece, b == 0, gives
    a) or its derivative `b blend^(order)(s) / width^order`; 0.0 past the last piece."""
    for j in range(count):
        o = base + PIECE_SIZE * j
        if phase < k[o]:
            b = k[o + 4]
            if not b:
                return k[o + 3] if order == 0 else 0.0
            inv = k[o + 2]
            s = (phase - k[o + 1]) * inv
            if order == 0:
                return k[o + 3] + b * _blend(s, 0, quintic)
            if order == 1:
                return b * _blend(s, 1, quintic) * inv
            return b * _blend(s, 2, quintic) * inv * inv
    return 0.0


@njit(cache=True, inline="always")
def unit_shape(phase, order, k, o):
    """(fx, fy) at `phase` (wrapped into [0, 1) by Python's float %) for the trajectory whose
    constants start at k[o]: the centred offset per unit step and unit lift (`order` 0), or its
    first or second derivative in time per unit period (`order` 1, 2)."""
    phase = phase % 1.0
    quintic = k[o + T_QUINTIC] != 0.0
    fx = _axis(phase, order, k, o + T_X, int(k[o + T_X_COUNT]), quintic)
    fy = _axis(phase, order, k, o + T_Y, int(k[o + T_Y_COUNT]), quintic)
    return fx, fy


@njit(cache=True)
def unit_shapes(phases, order, k, fx, fy):
    """`unit_shape` over a 1-d array of phases, into the arrays fx, fy of its length."""
    for i in range(phases.shape[0]):
        fx[i], fy[i] = unit_shape(phases[i], order, k, 0)


@njit(cache=True, inline="always")
def limit_rates(targets, t, current, stroke, max_step, inv_ts, out, r, c):
    """For each actuator m of `current` (its position): its target targets[t + m] clamped to
    +-stroke, then the step to it clamped to +-max_step (the rate limit times Ts); the rate
    (step / Ts, as step * inv_ts) into out[r + m], the position it reaches (current + step) into
    out[c + m]. Returns (amplitude-limited count, rate-limited count)."""
    n_amplitude = 0
    n_rate = 0
    for m in range(len(current)):
        target = targets[t + m]
        if target > stroke:
            target = stroke
            n_amplitude += 1
        elif target < -stroke:
            target = -stroke
            n_amplitude += 1
        position = current[m]
        delta = target - position
        if delta > max_step:
            delta = max_step
            n_rate += 1
        elif delta < -max_step:
            delta = -max_step
            n_rate += 1
        out[r + m] = delta * inv_ts
        out[c + m] = position + delta
    return n_amplitude, n_rate


@njit(cache=True)
def _ik(x, y, k, out, o):
    """The leg's inverse kinematics (pliobot_sim.model._leg_kernels.foot_to_actuators, over the
    constants at K_IK) at (x, y) into out[o], out[o + 1]; False if out of reach."""
    return foot_to_actuators(x, y, k, K_IK, out, o) == IK_OK


@njit(cache=True, inline="always")
def foot_points(t, steps, k, out):
    """The four legs' phases at time t and foot targets for step amplitudes `steps` (4,) into
    out[O_PHASES], out[O_XS], out[O_YS]; the trajectory evaluated once per group."""
    base = k[K_FREQUENCY] * t
    nx, ny, lift = k[K_NEUTRAL], k[K_NEUTRAL + 1], k[K_LIFT]
    phase = fx = y = 0.0
    for j in range(4):
        i = int(k[K_ORDER + j])
        if int(k[K_FIRST + i]) == i:  # a group's first leg: its phase and shape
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
        if first != i and x == out[O_XS + first]:  # the group's memo: an equal point,
            out[O_TARGETS + 2 * i] = out[O_TARGETS + 2 * first]  # the same
            out[O_TARGETS + 2 * i + 1] = out[O_TARGETS + 2 * first + 1]  # displacements
        elif not _ik(x, out[O_YS + i], k, out, O_TARGETS + 2 * i):
            return -1 - i, 0
    return limit_rates(
        out, O_TARGETS, current, k[K_STROKE], k[K_MAX_STEP], k[K_INV_TS], out, O_RATES, O_COMMANDED
    )
