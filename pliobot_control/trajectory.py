"""Foot trajectories in the leg frame (paper Section 2.3.1, Eqs. 44-46; docs/design.md 5.5).

Both trajectories are returned as an offset from the neutral foot point, centred on it:
`dx = x_paper(t; S) - S/2`, `dy = y_paper(t) - H`. Swing is phase [0, 1/2) (t in [0, tf)), stance
[1/2, 1) with dy = 0 and dx running from +S/2 to -S/2. Phase is t/T of the gait cycle; values
outside [0, 1) are wrapped (phase 1.0 is phase 0.0 of the next cycle).

x is linear in S (the retraction S1 = retraction_ratio * S scales with it), so a negative step is
the mirrored trajectory (dx -> -dx, stepping backwards) with the same lift; S = 0 lifts in place.

Beyond the paper, `swing_fraction` sigma = tf / T (the paper's 1/2, the default) sets how much of
the cycle a foot is in the air: every swing instant scales with it (t1 = sigma T / 4,
t2 = 3 sigma T / 4, tw = sigma T / 2, tf = sigma T) and stance is [sigma, 1), at the mean speed
S / ((1 - sigma) T). With sigma < 1/2 a gait's two pairs overlap in stance for (1/2 - sigma) T
twice a cycle: four feet down at every exchange, which the paper's trajectories never give.

Every piece has the form `a + b * shape((phase - p0) / (p1 - p0))` with shape the quintic
`q(s) = 10 s^3 - 15 s^4 + 6 s^5` or the cycloid `c(s) = s - sin(2 pi s) / (2 pi)`, so time
derivatives are exact: `d^n/dt^n = b * shape^(n)(s) / ((p1 - p0) T)^n`.
"""

from __future__ import annotations

import math

import numpy as np

KINDS = ("quintic", "cycloid")
SWING_END_PHASE = 0.5
"""The paper's tf / T for both trajectories: stance is phase [0.5, 1) (the swing_fraction default)."""

_TWO_PI = 2.0 * math.pi


def _q(s, order):
    """Quintic blend q(s) = 10 s^3 - 15 s^4 + 6 s^5 and its first two derivatives."""
    if order == 0:
        return s * s * s * (10.0 + s * (-15.0 + 6.0 * s))
    if order == 1:
        return 30.0 * s * s * (1.0 - s) * (1.0 - s)
    if order == 2:
        return 60.0 * s * (1.0 - s) * (1.0 - 2.0 * s)
    raise ValueError(f"derivative order {order} not provided (0, 1 or 2)")


def _c_np(s, order):
    """Cycloid c(s) = s - sin(2 pi s)/(2 pi) and its first two derivatives (numpy)."""
    if order == 0:
        return s - np.sin(_TWO_PI * s) / _TWO_PI
    if order == 1:
        return 1.0 - np.cos(_TWO_PI * s)
    if order == 2:
        return _TWO_PI * np.sin(_TWO_PI * s)
    raise ValueError(f"derivative order {order} not provided (0, 1 or 2)")


def _segments(kind: str, retraction_ratio: float, swing_fraction: float = SWING_END_PHASE):
    """Pieces (p0, p1, a, b) of x/S (uncentred) and y/h over phase; value a + b*shape(s).
    Written for the paper's tf = T/2, then the swing pieces are scaled to [0, swing_fraction)
    and the stance piece set to [swing_fraction, 1)."""
    if kind == "quintic":  # Eqs. 45-46, t1 = T/8, t2 = 3T/8, tf = T/2, tw = T/4
        r = retraction_ratio
        x = ((0.0, 0.125, 0.0, -r),             # retraction back to -S1
             (0.125, 0.375, -r, 1.0 + 2.0 * r),  # stepping to S + S1
             (0.375, 0.5, 1.0 + r, -r),          # retraction to S
             (0.5, 1.0, 1.0, -1.0))              # stance, S -> 0
    elif kind == "cycloid":  # Eq. 44
        x = ((0.0, 0.5, 0.0, 1.0),
             (0.5, 1.0, 1.0, -1.0))
    else:
        raise ValueError(f"trajectory kind {kind!r} is not one of {KINDS}")
    y = ((0.0, 0.25, 0.0, 1.0),    # lift to h at tw = T/4
         (0.25, 0.5, 1.0, -1.0),   # touch down at tf = T/2
         (0.5, 1.0, 0.0, 0.0))     # stance at H
    if swing_fraction == SWING_END_PHASE:
        return x, y
    scale = swing_fraction / SWING_END_PHASE

    def rescaled(pieces):
        return tuple((p0 * scale, p1 * scale, a, b) if p1 <= SWING_END_PHASE else
                     (swing_fraction, 1.0, a, b) for p0, p1, a, b in pieces)
    return rescaled(x), rescaled(y)


def _piecewise(phase, segments, shape, order, centre):
    out = np.zeros_like(phase)
    for p0, p1, a, b in segments:
        width = p1 - p0
        mask = (phase >= p0) & (phase < p1)
        s = (phase[mask] - p0) / width
        value = b * shape(s, order) / width**order
        if order == 0:
            value = value + a - centre
        out[mask] = value
    return out


def _check(kind, retraction_ratio, swing_fraction=SWING_END_PHASE):
    if kind not in KINDS:
        raise ValueError(f"trajectory kind {kind!r} is not one of {KINDS}")
    if not (0.0 <= retraction_ratio <= 1.0):
        raise ValueError(f"retraction_ratio = {retraction_ratio!r} is outside [0, 1]")
    if not (0.0 < swing_fraction < 1.0):  # also refuses NaN
        raise ValueError(f"swing_fraction = {swing_fraction!r} is outside (0, 1)")


def foot_offset_derivative(phase, step_m, order=0, period_s=1.0, kind="quintic", lift_m=1e-3,
                           retraction_ratio=0.275, swing_fraction=SWING_END_PHASE):
    """d^order/dt^order of the centred foot offset (dx_m, dy_m), vectorised over phase and step.

    Args:
        phase: t/T, array-like; wrapped into [0, 1).
        step_m: step amplitude S (m), broadcast against phase; negative steps backwards.
        order: 0 position (m), 1 velocity (m/s), 2 acceleration (m/s^2).
        period_s: gait period T = 1/f; only scales derivatives.
        swing_fraction: tf / T (the paper: 1/2); see the module docstring.
    Returns:
        (dx, dy) arrays of the broadcast shape (0-d arrays for scalar inputs).
    """
    _check(kind, retraction_ratio, swing_fraction)
    phase = np.mod(np.asarray(phase, dtype=float), 1.0)
    step = np.asarray(step_m, dtype=float)
    phase, step = np.broadcast_arrays(phase, step)
    x_seg, y_seg = _segments(kind, retraction_ratio, swing_fraction)
    shape = _q if kind == "quintic" else _c_np
    flat = phase.reshape(-1)
    fx = _piecewise(flat, x_seg, shape, order, 0.5).reshape(phase.shape)
    fy = _piecewise(flat, y_seg, shape, order, 0.0).reshape(phase.shape)
    scale = 1.0 / period_s**order
    return step * fx * scale, lift_m * fy * scale


def foot_offset(phase, step_m, kind="quintic", lift_m=1e-3, retraction_ratio=0.275,
                swing_fraction=SWING_END_PHASE):
    """Centred foot offset (dx_m, dy_m) from the neutral foot point; see the module docstring."""
    return foot_offset_derivative(phase, step_m, 0, 1.0, kind, lift_m, retraction_ratio,
                                  swing_fraction)


def foot_velocity(phase, step_m, period_s, kind="quintic", lift_m=1e-3, retraction_ratio=0.275,
                  swing_fraction=SWING_END_PHASE):
    """Time derivative (m/s) of `foot_offset` for gait period `period_s`."""
    return foot_offset_derivative(phase, step_m, 1, period_s, kind, lift_m, retraction_ratio,
                                  swing_fraction)


def foot_acceleration(phase, step_m, period_s, kind="quintic", lift_m=1e-3,
                      retraction_ratio=0.275, swing_fraction=SWING_END_PHASE):
    """Second time derivative (m/s^2) of `foot_offset` for gait period `period_s`."""
    return foot_offset_derivative(phase, step_m, 2, period_s, kind, lift_m, retraction_ratio,
                                  swing_fraction)


def swing_instants(swing_fraction=SWING_END_PHASE) -> tuple[float, ...]:
    """Phases t1, tw, t2, tf of Eqs. 45-46 (the quintic's joins and the lift's peak) for a
    swing_fraction: (1/8, 1/4, 3/8, 1/2) scaled by swing_fraction / (1/2)."""
    return tuple(swing_fraction * k / 4.0 for k in (1, 2, 3, 4))


class UnitTrajectory:
    """Scalar fast path: the offset per unit step and unit lift, with plain floats.

    `shape(phase) -> (fx, fy)` with `dx = S * fx`, `dy = h * fy` (x is linear in S). Used by the
    controller, whose 4-leg tick is cheaper in `math` than in small numpy arrays. `shape` is a
    closure over the pieces with the blend (quintic or cycloid) written inline: the same
    operations, in the same order, as `_q(s, 0)` and `_c_np(s, 0)` on each piece (with `math.sin`).
    """

    __slots__ = ("kind", "_x", "_y", "shape")

    def __init__(self, kind="quintic", retraction_ratio=0.275, swing_fraction=SWING_END_PHASE):
        _check(kind, retraction_ratio, swing_fraction)
        self.kind = kind
        x, y = _segments(kind, retraction_ratio, swing_fraction)
        # store (p1, p0, 1/width, a, b); the lookup walks pieces in order, ending at phase 1
        self._x = tuple((p1, p0, 1.0 / (p1 - p0), a - 0.5, b) for p0, p1, a, b in x)
        self._y = tuple((p1, p0, 1.0 / (p1 - p0), a, b) for p0, p1, a, b in y)
        self.shape = _unit_shape(kind == "quintic", self._x, self._y)

    @property
    def pieces(self) -> tuple[tuple, tuple]:
        """The x and y pieces `shape` walks, each (p1, p0, 1 / width, a, b) (x's a centred),
        for a compiled copy of it (pliobot_control/_tick_kernel.py)."""
        return self._x, self._y


def _unit_shape(quintic: bool, x_pieces, y_pieces):
    """`shape(phase) -> (fx, fy)` at phase (wrapped into [0, 1)) for pieces (p1, p0, 1/width, a, b)."""
    sin, two_pi = math.sin, _TWO_PI

    def shape(phase: float) -> tuple[float, float]:
        """(fx, fy) at phase (wrapped into [0, 1))."""
        phase = phase % 1.0
        fx = fy = 0.0
        for p1, p0, inv, a, b in x_pieces:
            if phase < p1:
                s = (phase - p0) * inv
                if quintic:
                    fx = a + b * (s * s * s * (10.0 + s * (-15.0 + 6.0 * s)))
                else:
                    fx = a + b * (s - sin(two_pi * s) / two_pi)
                break
        for p1, p0, inv, a, b in y_pieces:
            if phase < p1:
                if not b:
                    fy = a
                else:
                    s = (phase - p0) * inv
                    if quintic:
                        fy = a + b * (s * s * s * (10.0 + s * (-15.0 + 6.0 * s)))
                    else:
                        fy = a + b * (s - sin(two_pi * s) / two_pi)
                break
        return fx, fy

    return shape
