"""The leg's inverse and forward kinematics, compiled (numba): the one implementation of each.

`foot_to_actuators` is the inverse kinematics of one foot point (the five-bar's elbow, then each
actuator's root of its quadratic), `leg_pose` the forward kinematics of one pair of actuator
displacements (each crank's circle-circle intersection, then the nine LEG_POINTS and the cosines
and sines the simulator's Jacobians take). pliobot_sim.model.kinematics.LegKinematics calls them
for Python (scalars directly, arrays through `foot_to_actuators_many` / `leg_poses`), the
controller's compiled tick (pliobot_control/_tick_kernel.py) calls `foot_to_actuators` and the
simulator's legs (pliobot_sim/legs/_motion_kernels.py) `leg_pose`. Compiled IEEE-strict (no
fastmath, no FMA contraction; acos, atan2, sin, cos from libm as in CPython's math module), so
a value is the same to the last bit wherever it is computed; float division by zero gives inf
or NaN (numba's "numpy" error model), which the reach checks refuse.

Constants: `k` (float64) holds the leg's constants at offsets `base + X` with X the offsets
below, named in order by LEG_CONSTANTS (`LegKinematics.leg_constants()`); the inverse
kinematics reads only the first IK_SIZE of them (`LegKinematics.ik_constants()`), so a kernel
can carry those alone inside its own constants array and pass where they start as `base`.

Status codes (returned, 0 for success; LegKinematics words the ValueError): OK;
OUTSIDE_ANNULUS, the foot point not within |l1 - l_leg| <= |OD| <= l1 + l_leg;
ACTUATOR1_OUT_OF_REACH, ACTUATOR2_OUT_OF_REACH, no displacement along actuator i's line gives
the crank angle; LINK1_OPEN, LINK2_OPEN, connecting link i cannot reach its crank arm.
"""

from __future__ import annotations

import math

from numba import njit

# Constants' offsets. The inverse kinematics': link lengths (m), products taken once (l1^2,
# l_leg^2, 2 l1 l_leg, ln^2 = ln * ln, -l_leg), the elbow's and the actuator roots' branch signs,
# the crank arms' offsets beta_i (rad), the actuator directions u_i and neutral points e_i.
L1, L_LEG, LM, L1_SQ, L_LEG_SQ, TWO_L1_L_LEG, LN_SQ, NEG_L_LEG = 0, 1, 2, 3, 4, 5, 6, 7
ELBOW, ROOT1, ROOT2, BETA1, BETA2 = 8, 9, 10, 11, 12
U1X, U1Y, U2X, U2Y, E1X, E1Y, E2X, E2Y = 13, 14, 15, 16, 17, 18, 19, 20
IK_SIZE = 21
# The forward kinematics' others: lm ** 2 and ln ** 2 (libm's pow, which may differ from lm * lm
# in the last bit), the connecting links' branch signs, the cranks' neutral angles (rad) and
# l4 = |OA2| = |A1P| (the parallelogram's l2 = l4).
LM_POW2, LN_POW2, SIDE1, SIDE2, THETA1_0, THETA2_0, L4 = 21, 22, 23, 24, 25, 26, 27
LEG_SIZE = 28

LEG_CONSTANTS = (
    "l1",
    "l_leg",
    "lm",
    "l1_sq",
    "l_leg_sq",
    "two_l1_l_leg",
    "ln_sq",
    "neg_l_leg",
    "elbow",
    "root1",
    "root2",
    "beta1",
    "beta2",
    "u1x",
    "u1y",
    "u2x",
    "u2y",
    "e1x",
    "e1y",
    "e2x",
    "e2y",
    "lm_pow2",
    "ln_pow2",
    "side1",
    "side2",
    "theta1_0",
    "theta2_0",
    "l4",
)
"""The names of the constants at offsets 0 .. LEG_SIZE - 1, in order."""

OK = 0
OUTSIDE_ANNULUS = 1
ACTUATOR1_OUT_OF_REACH = 2  # ACTUATOR1_OUT_OF_REACH + i for actuator i + 1
ACTUATOR2_OUT_OF_REACH = 3
LINK1_OPEN = 4  # LINK1_OPEN + i for connecting link i + 1
LINK2_OPEN = 5

# A pose (`leg_pose`'s output, POSE_SIZE values from its offset): the crank angles theta1,
# theta2 (rad, wrapped to within pi of the neutral ones), the nine LEG_POINTS (x, y) in the leg
# frame in their order O, A1, A2, P, D, E, F, G, H, then cos and sin of theta2, of the arm angle
# theta1 + beta1 and of theta2 + beta2.
POSE_THETA = 0
POSE_POINTS = 2
POSE_COS2, POSE_SIN2, POSE_COS_F, POSE_SIN_F, POSE_COS_H, POSE_SIN_H = 20, 21, 22, 23, 24, 25
POSE_SIZE = 26
POINT_NAMES = ("O", "A1", "A2", "P", "D", "E", "F", "G", "H")
"""The pose's points in order (pliobot_sim.model.body.LEG_POINTS')."""

_PI = math.pi
_TWO_PI = 2.0 * math.pi


@njit(cache=True, error_model="numpy")
def actuator_at_crank_angle(theta, i, k, base, out, o) -> bool:
    """Actuator i's (0, 1) displacement for crank angle `theta` into out[o]: the root (branch
    k[ROOT1 + i]) of |E0 + P u - F(theta)| = ln, F the arm end at theta + beta. False, writing
    nothing, if no real root."""
    lm = k[base + LM]
    alpha = theta + k[base + BETA1 + i]
    wx = k[base + E1X + 2 * i] - lm * math.cos(alpha)
    wy = k[base + E1Y + 2 * i] - lm * math.sin(alpha)
    b = wx * k[base + U1X + 2 * i] + wy * k[base + U1Y + 2 * i]
    disc = b * b - (wx * wx + wy * wy - k[base + LN_SQ])
    if not disc >= 0.0:
        return False
    out[o] = -b + k[base + ROOT1 + i] * math.sqrt(disc)
    return True


@njit(cache=True, error_model="numpy")
def foot_to_actuators(x, y, k, base, out, o) -> int:
    """The inverse kinematics: P1, P2 (m) placing the foot at (x, y) (leg frame) into out[o],
    out[o + 1]; returns OK or the reason it cannot (out[o:o + 2] then unspecified). The elbow
    delta = elbow acos(c) of the two-link arm, theta1 = atan2(y, x) - atan2(-l_leg sin delta,
    l1 + l_leg cos delta), theta2 = theta1 - delta (not wrapped: only their cosines and sines
    are used), then `actuator_at_crank_angle` for each."""
    c = (x * x + y * y - k[base + L1_SQ] - k[base + L_LEG_SQ]) / k[base + TWO_L1_L_LEG]
    if not -1.0 <= c <= 1.0:
        return OUTSIDE_ANNULUS
    delta = k[base + ELBOW] * math.acos(c)
    theta1 = math.atan2(y, x) - math.atan2(
        k[base + NEG_L_LEG] * math.sin(delta), k[base + L1] + k[base + L_LEG] * math.cos(delta)
    )
    if not actuator_at_crank_angle(theta1, 0, k, base, out, o):
        return ACTUATOR1_OUT_OF_REACH
    if not actuator_at_crank_angle(theta1 - delta, 1, k, base, out, o + 1):
        return ACTUATOR2_OUT_OF_REACH
    return OK


@njit(cache=True, error_model="numpy")
def crank_angle_at_actuator(p, i, k, base, out, o) -> bool:
    """Crank i's (0, 1) angle for actuator displacement `p` into out[o + i], and the actuator
    tip E0 + p u (E or G) into its place in the pose at `o`: the arm end lies on the circles of
    radius lm about O and ln about the tip, the arm's angle is the tip's direction plus side x
    acos((lm^2 + |tip|^2 - ln^2) / (2 lm |tip|)). False if that cosine is not within [-1, 1]
    (the angle then unwritten)."""
    lm = k[base + LM]
    ex = k[base + E1X + 2 * i] + p * k[base + U1X + 2 * i]
    ey = k[base + E1Y + 2 * i] + p * k[base + U1Y + 2 * i]
    tip = o + POSE_POINTS + 10 + 4 * i  # LEG_POINTS' E (5) or G (7)
    out[tip] = ex
    out[tip + 1] = ey
    d2 = ex * ex + ey * ey
    c = (k[base + LM_POW2] + d2 - k[base + LN_POW2]) / (2.0 * lm * math.sqrt(d2))
    if not abs(c) <= 1.0:
        return False
    alpha = math.atan2(ey, ex) + k[base + SIDE1 + i] * math.acos(c)
    theta0 = k[base + THETA1_0 + i]
    out[o + POSE_THETA + i] = theta0 + (
        (alpha - k[base + BETA1 + i] - theta0 + _PI) % _TWO_PI - _PI
    )
    return True


@njit(cache=True, error_model="numpy")
def pose_at_crank_angles(k, base, out, o) -> None:
    """The pose at `o` from its crank angles out[o], out[o + 1]: every LEG_POINT but the actuator
    tips E and G, and the cosines and sines. A1 = l1 e(theta1), A2 = l4 e(theta2), P = A1 + l4
    e(theta2), the foot D = A1 + l_leg e(theta2), F = lm e(theta1 + beta1), H = lm e(theta2 +
    beta2), e(a) = (cos a, sin a)."""
    l1, l4, ll, lm = k[base + L1], k[base + L4], k[base + L_LEG], k[base + LM]
    t1, t2 = out[o + POSE_THETA], out[o + POSE_THETA + 1]
    c1, s1, c2, s2 = math.cos(t1), math.sin(t1), math.cos(t2), math.sin(t2)
    a = t1 + k[base + BETA1]
    cf, sf = math.cos(a), math.sin(a)
    a = t2 + k[base + BETA2]
    ch, sh = math.cos(a), math.sin(a)
    a1x, a1y = l1 * c1, l1 * s1
    q = o + POSE_POINTS
    out[q], out[q + 1] = 0.0, 0.0  # O
    out[q + 2], out[q + 3] = a1x, a1y  # A1
    out[q + 4], out[q + 5] = l4 * c2, l4 * s2  # A2
    out[q + 6], out[q + 7] = a1x + l4 * c2, a1y + l4 * s2  # P
    out[q + 8], out[q + 9] = a1x + ll * c2, a1y + ll * s2  # D
    out[q + 12], out[q + 13] = lm * cf, lm * sf  # F
    out[q + 16], out[q + 17] = lm * ch, lm * sh  # H
    out[o + POSE_COS2], out[o + POSE_SIN2] = c2, s2
    out[o + POSE_COS_F], out[o + POSE_SIN_F] = cf, sf
    out[o + POSE_COS_H], out[o + POSE_SIN_H] = ch, sh


@njit(cache=True, error_model="numpy")
def leg_pose(p1, p2, k, base, out, o) -> int:
    """The forward kinematics: the pose (POSE_SIZE values at out[o]) for actuator displacements
    P1, P2 (m); returns OK or the connecting link that cannot be assembled (the pose then
    unspecified)."""
    if not crank_angle_at_actuator(p1, 0, k, base, out, o):
        return LINK1_OPEN
    if not crank_angle_at_actuator(p2, 1, k, base, out, o):
        return LINK2_OPEN
    pose_at_crank_angles(k, base, out, o)
    return OK


@njit(cache=True, error_model="numpy")
def foot_to_actuators_many(x, y, k, out):
    """`foot_to_actuators` for each point of x, y (n,) into out (2 n,): returns (-1, OK), or the
    index of the first point out of reach and its status (out from there unspecified)."""
    for j in range(x.shape[0]):
        status = foot_to_actuators(x[j], y[j], k, 0, out, 2 * j)
        if status != OK:
            return j, status
    return -1, OK


@njit(cache=True, error_model="numpy")
def leg_poses(p1, p2, k, out):
    """`leg_pose` for each pair of p1, p2 (n,) into out (n POSE_SIZE,): returns (-1, OK), or the
    index of the first pair that cannot be assembled and its status."""
    for j in range(p1.shape[0]):
        status = leg_pose(p1[j], p2[j], k, 0, out, POSE_SIZE * j)
        if status != OK:
            return j, status
    return -1, OK


@njit(cache=True, error_model="numpy")
def poses_at_crank_angles(theta1, theta2, k, out) -> None:
    """`pose_at_crank_angles` for each pair of theta1, theta2 (n,) into out (n POSE_SIZE,); the
    actuator tips are left as they were."""
    for j in range(theta1.shape[0]):
        o = POSE_SIZE * j
        out[o + POSE_THETA] = theta1[j]
        out[o + POSE_THETA + 1] = theta2[j]
        pose_at_crank_angles(k, 0, out, o)
