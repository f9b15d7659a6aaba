"""The controller core's pair tick, compiled (numba): phases, trajectory, foot targets, IK, limits.

`pair_tick` is `pliobot_control.controller._pair_tick`'s closure (the reference, kept in
Python) written over one constants array: the gait phases at t + Ts (Python's float `%`, which
numba's is bit for bit, negative and zero arguments included), `UnitTrajectory.shape`'s piece
look-up and blend (quintic or cycloid) once per pair, the foot targets, the leg's scalar inverse
kinematics (`LegKinematics.scalar_ik`, from `LegKinematics.ik_constants()`) once per distinct
foot point of a pair, then `DrivingSignals.limit`'s amplitude and rate limits with their counts.
The same operations in the same order, compiled IEEE-strict (no fastmath, no FMA contraction;
acos, atan2, sin, cos from libm as in CPython's math module), so the values are the closure's to
the last bit (test/control/test_tick_kernel.py; test/control/test_controller.py against the
plain oracle). The controller enters it through `pliobot_sim.model.compiled.entry_point`.

A foot point out of the leg's reach is not named here: the kernel returns (-1, 0) and the
controller calls the Python closure, whose `scalar_ik` raises the ValueError naming the point.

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

# k offsets
K_FREQUENCY = 0      # gait frequency f (Hz)
K_TS = 1             # control period Ts (s)
K_OFFSET = 2         # the two pairs' phase offsets (2)
K_LEGS = 4           # the legs (0-based) of pair a, then of pair b (4)
K_NEUTRAL = 8        # neutral foot x, y (m) (2)
K_LIFT = 10          # lift h (m)
K_STROKE = 11        # amplitude limit (m)
K_MAX_STEP = 12      # rate limit x Ts: the most one tick moves (m)
K_INV_TS = 13        # 1 / Ts
K_QUINTIC = 14       # 1.0 quintic blend, 0.0 cycloid
K_X_COUNT = 15       # number of x pieces
K_Y_COUNT = 16       # number of y pieces
K_IK = 17            # LegKinematics.ik_constants() (IK_SIZE), named by SCALAR_IK_CONSTANTS
IK_SIZE = len(SCALAR_IK_CONSTANTS)
K_X = K_IK + IK_SIZE  # x pieces (p1, p0, 1 / width, a, b), PIECE_SIZE each, MAX_PIECES at most
PIECE_SIZE = 5
MAX_PIECES = 4
K_Y = K_X + PIECE_SIZE * MAX_PIECES
K_SIZE = K_Y + PIECE_SIZE * MAX_PIECES


# out offsets
O_PHASES = 0         # (4,) leg phases at t + Ts
O_XS = 4             # (4,) foot target x (m)
O_YS = 8             # (4,) foot target y (m)
O_TARGETS = 12       # (8,) IK displacements before limiting (m)
O_RATES = 20         # (8,) limited rates (m/s)
O_COMMANDED = 28     # (8,) current + limited rate x Ts (m)
OUT_SIZE = 36

_TWO_PI = 2.0 * math.pi


def pack(frequency_hz, ts, offsets, legs, neutral_x, neutral_y, lift, stroke, max_step, inv_ts,
         quintic, x_pieces, y_pieces, ik_constants) -> np.ndarray:
    """The constants array `k` (K_SIZE,): the values the Python closure binds, as float64.
    `x_pieces`, `y_pieces` are UnitTrajectory's (p1, p0, 1 / width, a, b) tuples."""
    if len(ik_constants) != IK_SIZE:
        raise ValueError(f"ik_constants has {len(ik_constants)} values, the kernel reads {IK_SIZE}")
    if len(x_pieces) > MAX_PIECES or len(y_pieces) > MAX_PIECES:
        raise ValueError(f"a trajectory of more than {MAX_PIECES} pieces per axis")
    k = np.zeros(K_SIZE)
    k[K_FREQUENCY], k[K_TS] = frequency_hz, ts
    k[K_OFFSET:K_OFFSET + 2] = offsets
    k[K_LEGS:K_LEGS + 4] = legs
    k[K_NEUTRAL], k[K_NEUTRAL + 1], k[K_LIFT] = neutral_x, neutral_y, lift
    k[K_STROKE], k[K_MAX_STEP], k[K_INV_TS] = stroke, max_step, inv_ts
    k[K_QUINTIC] = 1.0 if quintic else 0.0
    k[K_X_COUNT], k[K_Y_COUNT] = len(x_pieces), len(y_pieces)
    k[K_IK:K_IK + IK_SIZE] = ik_constants
    for base, pieces in ((K_X, x_pieces), (K_Y, y_pieces)):
        for j, piece in enumerate(pieces):
            k[base + PIECE_SIZE * j:base + PIECE_SIZE * (j + 1)] = piece
    return k


@njit(cache=True)
def _blend(phase, k, base, count, quintic, flat_pieces):
    """`_unit_shape`'s look-up on one axis: the first piece with phase < p1, a + b blend(s);
    0.0 if none (phase 1.0). With `flat_pieces` (the y axis) a piece with b == 0 gives a."""
    for j in range(count):
        o = base + PIECE_SIZE * j
        if phase < k[o]:
            a, b = k[o + 3], k[o + 4]
            if flat_pieces and not b:
                return a
            s = (phase - k[o + 1]) * k[o + 2]
            if quintic:
                return a + b * (s * s * s * (10.0 + s * (-15.0 + 6.0 * s)))
            return a + b * (s - math.sin(_TWO_PI * s) / _TWO_PI)
    return 0.0


@njit(cache=True)
def _ik(x, y, k, out, o):
    """The leg's inverse kinematics (pliobot_sim.model._leg_kernels.foot_to_actuators, over the
    constants at K_IK) at (x, y) into out[o], out[o + 1]; False if out of reach."""
    return foot_to_actuators(x, y, k, K_IK, out, o) == IK_OK


@njit(cache=True)
def pair_tick(t_s, steps, current, k, out):
    """One tick for step amplitudes `steps` (4,) and actuator positions `current` (8,) into `out`.
    Returns (amplitude-limited count, rate-limited count), or (-1, 0) if a foot point is out of
    reach (`out` then partly written)."""
    base = k[K_FREQUENCY] * (t_s + k[K_TS])
    nx, ny, lift = k[K_NEUTRAL], k[K_NEUTRAL + 1], k[K_LIFT]
    quintic = k[K_QUINTIC] != 0.0
    x_count, y_count = int(k[K_X_COUNT]), int(k[K_Y_COUNT])
    for pair in range(2):
        phase = (base + k[K_OFFSET + pair]) % 1.0
        wrapped = phase % 1.0   # shape wraps again: a phase of 1.0 (from -1e-20 % 1.0) is 0.0
        fx = _blend(wrapped, k, K_X, x_count, quintic, False)
        fy = _blend(wrapped, k, K_Y, y_count, quintic, True)
        y = ny + lift * fy
        i0, i1 = int(k[K_LEGS + 2 * pair]), int(k[K_LEGS + 2 * pair + 1])
        x0 = nx + steps[i0] * fx
        x1 = nx + steps[i1] * fx
        if not _ik(x0, y, k, out, O_TARGETS + 2 * i0):
            return -1, 0
        if x1 == x0:   # the pair's memo: an equal point, the same displacements
            out[O_TARGETS + 2 * i1] = out[O_TARGETS + 2 * i0]
            out[O_TARGETS + 2 * i1 + 1] = out[O_TARGETS + 2 * i0 + 1]
        elif not _ik(x1, y, k, out, O_TARGETS + 2 * i1):
            return -1, 0
        out[O_PHASES + i0] = phase
        out[O_PHASES + i1] = phase
        out[O_XS + i0] = x0
        out[O_XS + i1] = x1
        out[O_YS + i0] = y
        out[O_YS + i1] = y
    stroke, max_step, inv_ts = k[K_STROKE], k[K_MAX_STEP], k[K_INV_TS]
    n_amplitude = 0
    n_rate = 0
    for m in range(8):
        target = out[O_TARGETS + m]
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
        out[O_RATES + m] = delta * inv_ts
        out[O_COMMANDED + m] = position + delta
    return n_amplitude, n_rate
