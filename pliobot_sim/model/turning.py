"""Differential-stride turning (paper Section 2.2.5, Eqs. 37-43; Table 2).

REP 103: y left, yaw counter-clockwise positive. The paper draws y to the right, but its
conclusions carry over unchanged: S_r > S_l gives omega > 0 (counter-clockwise), a left turn,
with the centre of rotation at +R on the robot's left (R > 0). Step lengths are signed
(negative: stepping backwards); L is the distance between the left and right legs.
"""

from __future__ import annotations

import math
from enum import Enum

from pliobot_msgs_py.params import ParameterError, require_finite, require_positive, require_range


class Turn(str, Enum):  # noqa: UP042 -- str() of a StrEnum member is its value, not "Turn.LEFT"
    """The four rows of Table 2."""

    LEFT = "left turn"
    RIGHT = "right turn"
    IN_PLACE = "in-place turn"
    STRAIGHT = "straight-line locomotion"


PAPER_STANCE_FRACTION = 0.5
"""The paper's stance time over the period, (T - tf) / T with tf = T/2."""


def side_velocity_m_per_s(
    step_length_m: float, period_s: float, stance_fraction: float = PAPER_STANCE_FRACTION
) -> float:
    """v = 2 S / T, a side's mean foot speed relative to the body (Eqs. 37-38): the stance pushes
    S back in T/2. Beyond the paper, a stance of stance_fraction T gives S / (stance_fraction T)."""
    require_range("stance_fraction", stance_fraction, 0.0, 1.0, low_open=True)
    return require_finite("step_length_m", step_length_m) / (
        stance_fraction * require_positive("period_s", period_s)
    )


def yaw_rate_rad_per_s(
    left_step_m: float,
    right_step_m: float,
    period_s: float,
    track_width_m: float,
    stance_fraction: float = PAPER_STANCE_FRACTION,
) -> float:
    """omega = (v_r - v_l) / L (Eq. 39); > 0 is counter-clockwise."""
    v_l = side_velocity_m_per_s(left_step_m, period_s, stance_fraction)
    v_r = side_velocity_m_per_s(right_step_m, period_s, stance_fraction)
    return (v_r - v_l) / require_positive("track_width_m", track_width_m)


def skid_efficiency(track_width_m: float, wheelbase_m: float) -> float:
    """eta = L^2 / (L^2 + W^2): the fraction of Eq. 39's yaw rate a trot achieves when its stance
    feet slide (W: distance between the front and rear feet along x).

    Eq. 39 is the kinematics of wheels that cannot slip sideways. A trot stands on a diagonal
    pair, feet a (front) and b (rear) with d = r_a - r_b = (W, -+L); each foot moves only along
    body x relative to the body (the legs are planar), so a yaw rate needs the feet to slide
    sideways. With equal loads (the centre of mass over the pair's midpoint) and Coulomb friction on
    both sliding feet, zero net force makes the two slip directions opposite, and zero yaw moment
    puts them along d. The slip difference s_a - s_b = (-omega d_y - (v_a - v_b), omega d_x) must
    then be parallel to d, which gives
    omega = -(v_a - v_b) d_y / |d|^2 = (v_r - v_l) L / (L^2 + W^2)
    for either diagonal. W -> 0 recovers Eq. 39. A same-side pair (pace, d_y = 0) gives omega = 0:
    sliding on one side cannot yaw the body, only its dynamics can. All four feet sliding with
    equal loads (double support, e.g. a pace with swing_fraction < 1/2) turn at the same rate:
    the twist that balances either diagonal balances both. Feet that stick (small
    differentials, static friction) turn less than this; tested against an independent
    regularised-friction solution (test_turning) and the simulator (test_sim_walking).
    """
    l2 = require_positive("track_width_m", track_width_m) ** 2
    w = require_finite("wheelbase_m", wheelbase_m)
    require_range("wheelbase_m", w, 0.0)
    return l2 / (l2 + w * w)


def skid_yaw_rate_rad_per_s(
    left_step_m: float,
    right_step_m: float,
    period_s: float,
    track_width_m: float,
    wheelbase_m: float,
    stance_fraction: float = PAPER_STANCE_FRACTION,
) -> float:
    """Eq. 39's omega times skid_efficiency: a trot's yaw rate with its stance feet sliding."""
    return yaw_rate_rad_per_s(
        left_step_m, right_step_m, period_s, track_width_m, stance_fraction
    ) * skid_efficiency(track_width_m, wheelbase_m)


def body_speed_m_per_s(
    left_step_m: float,
    right_step_m: float,
    period_s: float,
    stance_fraction: float = PAPER_STANCE_FRACTION,
) -> float:
    """v_G = (v_l + v_r) / 2 (Eq. 40)."""
    return 0.5 * (
        side_velocity_m_per_s(left_step_m, period_s, stance_fraction)
        + side_velocity_m_per_s(right_step_m, period_s, stance_fraction)
    )


def turning_radius_m(left_step_m: float, right_step_m: float, track_width_m: float) -> float:
    """R = L/2 (S_r + S_l) / (S_r - S_l) (Eq. 42); > 0 turns left, 0 in place.

    Equal steps give math.inf signed as the travel direction (+inf when standing still).
    """
    s_l, s_r = (
        require_finite("left_step_m", left_step_m),
        require_finite("right_step_m", right_step_m),
    )
    half = require_positive("track_width_m", track_width_m) / 2.0
    if s_r == s_l:
        return math.copysign(math.inf, s_r + s_l) if s_r + s_l else math.inf
    return half * (s_r + s_l) / (s_r - s_l)


def step_ratio(left_step_m: float, right_step_m: float) -> float:
    """k_S = S_r / S_l (Eq. 43); 1 for equal steps, signed inf when only S_l is zero."""
    s_l, s_r = (
        require_finite("left_step_m", left_step_m),
        require_finite("right_step_m", right_step_m),
    )
    if s_l == s_r:
        return 1.0
    return s_r / s_l if s_l else math.copysign(math.inf, s_r)


def turning_radius_from_ratio_m(k_s: float, track_width_m: float) -> float:
    """R = L/2 (k_S + 1) / (k_S - 1) (Eq. 43); k_S = 1 gives +inf, k_S = +-inf gives L/2."""
    k_s = float(k_s)
    if math.isnan(k_s):
        raise ParameterError(f"argument 'k_s' must not be NaN, got {k_s!r}")
    half = require_positive("track_width_m", track_width_m) / 2.0
    if math.isinf(k_s):
        return half
    if k_s == 1.0:
        return math.inf
    return half * (k_s + 1.0) / (k_s - 1.0)


def classify_turn(left_step_m: float, right_step_m: float, tolerance_m: float = 0.0) -> Turn:
    """Table 2: equal steps straight, opposite steps in place, else left (S_r > S_l) or right.

    Steps closer than `tolerance_m` count as equal (or opposite).
    """
    s_l, s_r = (
        require_finite("left_step_m", left_step_m),
        require_finite("right_step_m", right_step_m),
    )
    tolerance = require_finite("tolerance_m", tolerance_m)
    require_range("tolerance_m", tolerance, 0.0)
    if abs(s_r - s_l) <= tolerance:
        return Turn.STRAIGHT
    if abs(s_r + s_l) <= tolerance:
        return Turn.IN_PLACE
    return Turn.LEFT if s_r > s_l else Turn.RIGHT
