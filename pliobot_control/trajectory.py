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

Also beyond the paper, a landing segment (`landing_fraction` lambda, `landing_height_ratio` r):
the foot's descent from h ends at r h at phase (1 - lambda) sigma, at rest, and the last
lambda sigma T of the swing lowers it from r h to the ground (the same blend, so its vertical
speed vanishes at touchdown, and is at most 15/8 r h / (lambda sigma T) on the way): a body that
sinks or tilts early meets the ground while the foot is slow, not with the rest of the paper's
downstroke to come. lambda = 0 (the default) is the paper's descent; lambda < 1/2 keeps the
landing after the lift's peak at tw.

Every piece has the form `a + b * shape((phase - p0) / (p1 - p0))` with shape the quintic
`q(s) = 10 s^3 - 15 s^4 + 6 s^5` or the cycloid `c(s) = s - sin(2 pi s) / (2 pi)`, so time
derivatives are exact: `d^n/dt^n = b * shape^(n)(s) / ((p1 - p0) T)^n`.

One compiled function evaluates it: `_tick_kernel.unit_shape(phase, order, k, o)` (numba,
IEEE-strict) gives the offset per unit step and unit lift, or its `order`-th derivative per
unit period, from a trajectory's constants `k[o:o + T_SIZE]` (`constants` packs them). The
controller's tick kernel calls it with the constants inside its own array; Python calls it
through `UnitTrajectory.shape` and, for arrays, through `_tick_kernel.unit_shapes` (a compiled
loop over it) behind `foot_offset`, `foot_velocity`, `foot_acceleration` and
`foot_offset_derivative`. It lives in pliobot_control/_tick_kernel.py, beside the kernel that
calls it: numba's cache is checked against the cached function's own file only.
"""

from __future__ import annotations

import numpy as np

from pliobot_control._tick_kernel import (
    PIECE_SIZE,
    T_QUINTIC,
    T_SIZE,
    T_X,
    T_X_COUNT,
    T_Y,
    T_Y_COUNT,
    unit_shape,
    unit_shapes,
)

KINDS = ("quintic", "cycloid")
SWING_END_PHASE = 0.5
"""The paper's tf / T for both trajectories: stance is phase [0.5, 1)
(the swing_fraction default)."""
NO_LANDING = 0.0
"""`landing_fraction` of the paper's descent: no landing segment (the default)."""
MAX_LANDING_FRACTION = 0.5
"""`landing_fraction` stays below this: the landing starts after the lift's peak at tw = tf / 2."""


def _segments(
    kind: str,
    retraction_ratio: float,
    swing_fraction: float = SWING_END_PHASE,
    landing_fraction: float = NO_LANDING,
    landing_height_ratio: float = 0.0,
):
    """Pieces (p0, p1, a, b) of x/S (uncentred) and y/h over phase; value a + b*shape(s).
    Written for the paper's tf = T/2, then the swing pieces are scaled to [0, swing_fraction)
    and the stance piece set to [swing_fraction, 1); a landing segment, if any, splits the
    descent at (1 - landing_fraction) tf."""
    if kind == "quintic":  # Eqs. 45-46, t1 = T/8, t2 = 3T/8, tf = T/2, tw = T/4
        r = retraction_ratio
        x = (
            (0.0, 0.125, 0.0, -r),  # retraction back to -S1
            (0.125, 0.375, -r, 1.0 + 2.0 * r),  # stepping to S + S1
            (0.375, 0.5, 1.0 + r, -r),  # retraction to S
            (0.5, 1.0, 1.0, -1.0),
        )  # stance, S -> 0
    elif kind == "cycloid":  # Eq. 44
        x = ((0.0, 0.5, 0.0, 1.0), (0.5, 1.0, 1.0, -1.0))
    else:
        raise ValueError(f"trajectory kind {kind!r} is not one of {KINDS}")
    if landing_fraction == NO_LANDING:
        y = (
            (0.0, 0.25, 0.0, 1.0),  # lift to h at tw = T/4
            (0.25, 0.5, 1.0, -1.0),  # touch down at tf = T/2
            (0.5, 1.0, 0.0, 0.0),
        )  # stance at H
    else:
        land, r = SWING_END_PHASE * (1.0 - landing_fraction), landing_height_ratio
        y = (
            (0.0, 0.25, 0.0, 1.0),  # lift to h at tw = T/4
            (0.25, land, 1.0, r - 1.0),  # down to r h, at rest
            (land, 0.5, r, -r),  # the landing: touch down at tf = T/2
            (0.5, 1.0, 0.0, 0.0),
        )  # stance at H
    if swing_fraction == SWING_END_PHASE:
        return x, y
    scale = swing_fraction / SWING_END_PHASE

    def rescaled(pieces):
        return tuple(
            (p0 * scale, p1 * scale, a, b) if p1 <= SWING_END_PHASE else (swing_fraction, 1.0, a, b)
            for p0, p1, a, b in pieces
        )

    return rescaled(x), rescaled(y)


def constants(
    kind="quintic",
    retraction_ratio=0.275,
    swing_fraction=SWING_END_PHASE,
    landing_fraction=NO_LANDING,
    landing_height_ratio=0.0,
) -> np.ndarray:
    """The constants (T_SIZE,) float64 that `unit_shape` reads for a trajectory: the blend, then
    per axis its pieces (p1, p0, 1 / width, a, b), x's a centred (a - 1/2)."""
    _check(kind, retraction_ratio, swing_fraction, landing_fraction, landing_height_ratio)
    x, y = _segments(kind, retraction_ratio, swing_fraction, landing_fraction, landing_height_ratio)
    k = np.zeros(T_SIZE)
    k[T_QUINTIC] = 1.0 if kind == "quintic" else 0.0
    k[T_X_COUNT], k[T_Y_COUNT] = len(x), len(y)
    for base, pieces, centre in ((T_X, x, 0.5), (T_Y, y, 0.0)):
        for j, (p0, p1, a, b) in enumerate(pieces):
            k[base + PIECE_SIZE * j : base + PIECE_SIZE * (j + 1)] = (
                p1,
                p0,
                1.0 / (p1 - p0),
                a - centre,
                b,
            )
    return k


def _check(
    kind,
    retraction_ratio,
    swing_fraction=SWING_END_PHASE,
    landing_fraction=NO_LANDING,
    landing_height_ratio=0.0,
):
    if kind not in KINDS:
        raise ValueError(f"trajectory kind {kind!r} is not one of {KINDS}")
    if not (0.0 <= retraction_ratio <= 1.0):
        raise ValueError(f"retraction_ratio = {retraction_ratio!r} is outside [0, 1]")
    if not (0.0 < swing_fraction < 1.0):  # also refuses NaN
        raise ValueError(f"swing_fraction = {swing_fraction!r} is outside (0, 1)")
    if not (0.0 <= landing_fraction < MAX_LANDING_FRACTION):
        raise ValueError(
            f"landing_fraction = {landing_fraction!r} is outside [0, {MAX_LANDING_FRACTION})"
        )
    if not (0.0 <= landing_height_ratio <= 1.0):
        raise ValueError(f"landing_height_ratio = {landing_height_ratio!r} is outside [0, 1]")


def foot_offset_derivative(
    phase,
    step_m,
    order=0,
    period_s=1.0,
    kind="quintic",
    lift_m=1e-3,
    retraction_ratio=0.275,
    swing_fraction=SWING_END_PHASE,
    **landing,
):
    """d^order/dt^order of the centred foot offset (dx_m, dy_m), vectorised over phase and step.

    Args:
        phase: t/T, array-like; wrapped into [0, 1).
        step_m: step amplitude S (m), broadcast against phase; negative steps backwards.
        order: 0 position (m), 1 velocity (m/s), 2 acceleration (m/s^2).
        period_s: gait period T = 1/f; only scales derivatives.
        swing_fraction: tf / T (the paper: 1/2); see the module docstring.
        landing: `landing_fraction`, `landing_height_ratio` (the landing segment; none if
            not given), keywords only.
    Returns:
        (dx, dy) arrays of the broadcast shape (0-d arrays for scalar inputs).
    """
    if order not in (0, 1, 2):
        raise ValueError(f"derivative order {order} not provided (0, 1 or 2)")
    k = constants(kind, retraction_ratio, swing_fraction, **landing)
    phase, step = np.broadcast_arrays(
        np.asarray(phase, dtype=float), np.asarray(step_m, dtype=float)
    )
    flat = np.ascontiguousarray(phase).reshape(-1)
    fx, fy = np.empty_like(flat), np.empty_like(flat)
    unit_shapes(flat, order, k, fx, fy)
    scale = 1.0 / period_s**order
    return step * fx.reshape(phase.shape) * scale, lift_m * fy.reshape(phase.shape) * scale


def foot_offset(
    phase,
    step_m,
    kind="quintic",
    lift_m=1e-3,
    retraction_ratio=0.275,
    swing_fraction=SWING_END_PHASE,
    **landing,
):
    """Centred foot offset (dx_m, dy_m) from the neutral foot point; see the module docstring."""
    return foot_offset_derivative(
        phase, step_m, 0, 1.0, kind, lift_m, retraction_ratio, swing_fraction, **landing
    )


def foot_velocity(
    phase,
    step_m,
    period_s,
    kind="quintic",
    lift_m=1e-3,
    retraction_ratio=0.275,
    swing_fraction=SWING_END_PHASE,
    **landing,
):
    """Time derivative (m/s) of `foot_offset` for gait period `period_s`."""
    return foot_offset_derivative(
        phase, step_m, 1, period_s, kind, lift_m, retraction_ratio, swing_fraction, **landing
    )


def foot_acceleration(
    phase,
    step_m,
    period_s,
    kind="quintic",
    lift_m=1e-3,
    retraction_ratio=0.275,
    swing_fraction=SWING_END_PHASE,
    **landing,
):
    """Second time derivative (m/s^2) of `foot_offset` for gait period `period_s`."""
    return foot_offset_derivative(
        phase, step_m, 2, period_s, kind, lift_m, retraction_ratio, swing_fraction, **landing
    )


def swing_instants(
    swing_fraction=SWING_END_PHASE, landing_fraction=NO_LANDING
) -> tuple[float, ...]:
    """Phases t1, tw, t2, tf of Eqs. 45-46 (the quintic's joins and the lift's peak) for a
    swing_fraction: (1/8, 1/4, 3/8, 1/2) scaled by swing_fraction / (1/2); with a landing
    segment also its start, (1 - landing_fraction) tf."""
    instants = tuple(swing_fraction * k / 4.0 for k in (1, 2, 3, 4))
    if landing_fraction == NO_LANDING:
        return instants
    return (*instants, swing_fraction * (1.0 - landing_fraction))


class UnitTrajectory:
    """A trajectory's offset per unit step and unit lift at one phase, as plain floats.

    `shape(phase) -> (fx, fy)` with `dx = S * fx`, `dy = h * fy` (x is linear in S):
    `unit_shape` on this trajectory's `constants` (T_SIZE,), which the controller's tick
    kernel copies into its own constants array.
    """

    __slots__ = ("kind", "constants")

    def __init__(
        self, kind="quintic", retraction_ratio=0.275, swing_fraction=SWING_END_PHASE, **landing
    ):
        self.kind = kind
        self.constants = constants(kind, retraction_ratio, swing_fraction, **landing)

    def shape(self, phase: float) -> tuple[float, float]:
        """(fx, fy) at phase (wrapped into [0, 1))."""
        return unit_shape(float(phase), 0, self.constants, 0)
