"""Path guidance core (beyond the paper, docs/design.md 5.8): line-of-sight setpoints, segment
switching, slowdown, stop.

Closed forms: on a segment with heading h, cross-track e (+ = left) and lookahead L, the setpoint
is h + atan2(-e, L); near and past the final point it is the line of sight to that point. Single
geometry evaluations are compared at 1e-12 (a few roundings of O(1) numbers).
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from pliobot_control.guidance import DUPLICATE_TOLERANCE_M, GuidanceConfig, PathGuidance
from pliobot_msgs_py.params import ParameterError, config_files, from_params, load_params

CFG = GuidanceConfig(
    lookahead_m=0.016,
    arrival_tolerance_m=0.001,
    slowdown_distance_m=0.02,
    min_step_scale=0.25,
    max_heading_error_rad=math.pi,
)  # geometry: no bound
EXACT = 1e-12


def wrap(angle):
    return (angle + math.pi) % (2.0 * math.pi) - math.pi


def angle_close(a, b, tol=EXACT):
    return abs(wrap(a - b)) <= tol


# ---------------------------------------------------------------- config


def test_config_is_the_files_values():
    from_file = GuidanceConfig.from_config()
    with pytest.raises(ParameterError, match=r"^parameter 'guidance\.lookahead_m' has no value"):
        GuidanceConfig()
    assert from_file == from_params(
        GuidanceConfig, load_params(config_files("guidance")), "guidance"
    )
    assert GuidanceConfig.from_config(lookahead_m=0.02).lookahead_m == 0.02


@pytest.mark.parametrize(
    "name, value",
    [
        ("lookahead_m", 0.0),
        ("lookahead_m", -0.01),
        ("lookahead_m", math.nan),
        ("arrival_tolerance_m", 0.0),
        ("slowdown_distance_m", -1e-3),
        ("min_step_scale", 0.0),
        ("min_step_scale", 1.5),
        ("max_heading_error_rad", 0.0),
        ("max_heading_error_rad", 4.0),
        ("max_heading_error_rad", math.nan),
    ],
)
def test_config_range_checks_name_the_parameter(name, value):
    with pytest.raises(ParameterError, match=name):
        GuidanceConfig.from_config(**{name: value})


def test_config_unknown_key_refused():
    with pytest.raises(ParameterError, match="guidance.lookahead"):
        from_params(GuidanceConfig, {"guidance.lookahead": 0.01}, "guidance")


# ---------------------------------------------------------------- one segment, closed forms

A, B = (0.1, 0.2), (0.5, 0.5)  # a 0.5 m segment at heading atan2(0.3, 0.4)
HEADING = math.atan2(0.3, 0.4)
T = np.array([0.8, 0.6])  # unit tangent
N = np.array([-0.6, 0.8])  # left normal


def pose_on(s, e):
    x, y = np.array(A) + s * T + e * N
    return float(x), float(y)


def test_on_the_line_heading_straight():
    g = PathGuidance([A, B], CFG)
    for s in (0.0, 0.1, 0.3):
        out = g.update(*pose_on(s, 0.0), HEADING)
        assert angle_close(out.yaw_setpoint_rad, HEADING)
        assert abs(out.cross_track_error_m) <= EXACT
        assert out.along_track_m == pytest.approx(s, abs=EXACT)
        assert out.progress_m == pytest.approx(s, abs=EXACT)
        assert out.remaining_m == pytest.approx(0.5 - s, abs=EXACT)
        assert out.step_scale == 1.0 and not out.done and out.segment_index == 0


@pytest.mark.parametrize("e", [0.005, -0.005, 0.03, -0.2])
def test_offset_turns_back_toward_the_line(e):
    g = PathGuidance([A, B], CFG)
    out = g.update(*pose_on(0.2, e), HEADING)
    assert out.cross_track_error_m == pytest.approx(e, abs=EXACT)
    assert angle_close(out.yaw_setpoint_rad, HEADING + math.atan2(-e, CFG.lookahead_m))
    # Left of the path (e > 0) -> setpoint clockwise of the heading (turn right), and vice versa.
    assert math.copysign(1.0, wrap(out.yaw_setpoint_rad - HEADING)) == -math.copysign(1.0, e)


def test_behind_the_start_uses_the_extended_line():
    g = PathGuidance([A, B, (0.5, 1.0)], CFG)
    out = g.update(*pose_on(-0.1, 0.01), 0.0)
    assert out.along_track_m == pytest.approx(-0.1, abs=EXACT) and out.progress_m == 0.0
    assert angle_close(out.yaw_setpoint_rad, HEADING + math.atan2(-0.01, CFG.lookahead_m))


def test_setpoint_is_wrapped():
    # Heading pi (path towards -x): the setpoint stays in [-pi, pi) on both sides of the line.
    g = PathGuidance([(0.0, 0.0), (-1.0, 0.0)], CFG)
    for y in (-0.01, 0.0, 0.01):
        sp = g.update(-0.3, y, math.pi).yaw_setpoint_rad
        assert -math.pi <= sp < math.pi
        # Heading pi, left normal (0, -1): e = -y, setpoint pi + atan2(y, L).
        assert angle_close(sp, math.pi + math.atan2(y, CFG.lookahead_m))


# ---------------------------------------------------------------- switching, end of path


def test_past_the_end_of_a_segment_switches_to_the_next():
    path = [(0.0, 0.0), (0.1, 0.0), (0.1, 0.1)]
    g = PathGuidance(path, CFG)
    assert g.update(0.05, 0.003, 0.0).segment_index == 0
    out = g.update(0.102, 0.004, 0.0)  # projection 2 mm past the end of segment 0
    assert out.segment_index == 1
    # Segment 1 heading pi/2, left normal (-1, 0): e = -(x - 0.1) = -0.002, along = 0.004.
    assert out.cross_track_error_m == pytest.approx(-0.002, abs=EXACT)
    assert out.along_track_m == pytest.approx(0.004, abs=EXACT)
    assert out.progress_m == pytest.approx(0.104, abs=EXACT)
    assert angle_close(out.yaw_setpoint_rad, math.pi / 2 + math.atan2(0.002, CFG.lookahead_m))
    # Switching never goes back.
    assert g.update(0.05, 0.0, 0.0).segment_index == 1


def test_within_tolerance_of_a_segment_end_switches():
    g = PathGuidance([(0.0, 0.0), (0.1, 0.0), (0.1, 0.1)], CFG)
    assert g.update(0.1 - 0.0009, 0.0, 0.0).segment_index == 1  # 0.9 mm short, inside 1 mm
    g.reset()
    assert g.update(0.1 - 0.0011, 0.0, 0.0).segment_index == 0  # 1.1 mm short, outside


def test_several_short_segments_are_passed_in_one_update():
    g = PathGuidance([(0.0, 0.0), (0.1, 0.0), (0.1005, 0.0), (0.101, 0.0), (0.2, 0.0)], CFG)
    assert g.update(0.1006, 0.0, 0.0).segment_index == 3


def test_past_the_end_of_the_path_heads_back_then_done():
    g = PathGuidance([(0.0, 0.0), (0.2, 0.0)], CFG)
    out = g.update(0.25, 0.01, 0.0)  # 5 cm past the final point, 1 cm left
    assert not out.done and out.segment_index == 0
    assert angle_close(out.yaw_setpoint_rad, math.atan2(-0.01, -0.05))  # line of sight back
    assert out.remaining_m == pytest.approx(math.hypot(0.05, 0.01), abs=EXACT)
    assert out.progress_m == pytest.approx(0.2, abs=EXACT)
    # Within L of the end the carrot is the final point itself: line of sight to it.
    out = g.update(0.19, 0.003, 0.0)
    assert angle_close(out.yaw_setpoint_rad, math.atan2(-0.003, 0.01))
    out = g.update(0.2005, 0.0005, 0.3)  # 0.71 mm from the final point: arrived
    assert out.done and out.step_scale == 0.0
    assert out.yaw_setpoint_rad == pytest.approx(0.3, abs=EXACT)  # holds the yaw at arrival
    out = g.update(0.3, 0.1, -1.0)  # latched: moved away, still done, still holding 0.3
    assert out.done and out.step_scale == 0.0
    assert out.yaw_setpoint_rad == pytest.approx(0.3, abs=EXACT)
    g.reset()
    assert not g.update(0.3, 0.1, -1.0).done


def test_180_degree_turn_back_flips_the_setpoint():
    g = PathGuidance([(0.0, 0.0), (0.2, 0.0), (0.0, 0.0)], CFG)
    far = g.update(0.15, 0.0003, 0.0)  # more than L before the turn point
    assert far.segment_index == 0
    assert angle_close(far.yaw_setpoint_rad, math.atan2(-0.0003, CFG.lookahead_m))
    near = g.update(0.1985, 0.0003, 0.0)  # 1.5 mm before it: the carrot is on the way back
    assert near.segment_index == 0
    carrot_x = 0.2 - (0.1985 + CFG.lookahead_m - 0.2)  # arc length past the turn point, walked back
    assert angle_close(near.yaw_setpoint_rad, math.atan2(-0.0003, carrot_x - 0.1985))
    after = g.update(0.2003, 0.0003, 0.0)  # projection past the turn point
    assert after.segment_index == 1
    # Segment 1 heading pi, left normal (0, -1): e = -0.0003, along = -0.0003.
    assert after.cross_track_error_m == pytest.approx(-0.0003, abs=EXACT)
    assert angle_close(after.yaw_setpoint_rad, math.pi + math.atan2(0.0003, CFG.lookahead_m))
    flip = wrap(after.yaw_setpoint_rad - far.yaw_setpoint_rad)
    # Flips by pi up to the two pure-pursuit angles, |atan2(3e-4, 0.016)| = 1.1 deg each.
    assert abs(abs(flip) - math.pi) <= 2 * math.atan2(0.0003, CFG.lookahead_m) + EXACT


@pytest.mark.parametrize("before_m", [0.016, 0.010, 0.004, 0.0015])
def test_the_carrot_follows_the_path_round_a_corner(before_m):
    """A square's corner: within L of it the carrot is on the next side, L - d past the corner."""
    g = PathGuidance([(0.0, 0.0), (0.1, 0.0), (0.1, 0.1)], CFG)
    out = g.update(0.1 - before_m, 0.0, 0.0)
    assert out.segment_index == 0
    past = CFG.lookahead_m - before_m  # arc length of the carrot past the corner
    assert angle_close(out.yaw_setpoint_rad, math.atan2(past, before_m))


def test_the_setpoint_is_continuous_across_a_segment_switch():
    """On the path either side of the switch at a 90 deg corner (the robot comes within the
    arrival tolerance of the corner): the setpoint moves by the small geometric change only,
    not by the corner angle."""
    g = PathGuidance([(0.0, 0.0), (0.1, 0.0), (0.1, 0.1)], CFG)
    d = CFG.arrival_tolerance_m
    before = g.update(0.1 - 1.01 * d, 0.0, 0.0)
    after = g.update(0.1 - 0.99 * d, 0.0, 0.0)
    assert (before.segment_index, after.segment_index) == (0, 1)
    # before: carrot L - 1.01 d past the corner; after: segment 1 from the corner, along = 0
    # (the robot is level with its start), carrot L up it.
    assert angle_close(before.yaw_setpoint_rad, math.atan2(CFG.lookahead_m - 1.01 * d, 1.01 * d))
    assert angle_close(after.yaw_setpoint_rad, math.atan2(CFG.lookahead_m, 0.99 * d))
    assert abs(wrap(after.yaw_setpoint_rad - before.yaw_setpoint_rad)) < math.radians(0.5)


# ---------------------------------------------------------------- heading-error bound

BOUNDED = GuidanceConfig(
    lookahead_m=0.016,
    arrival_tolerance_m=0.001,
    slowdown_distance_m=0.02,
    min_step_scale=0.25,
    max_heading_error_rad=math.radians(6.0),
)


@pytest.mark.parametrize(
    "yaw_deg, expected_deg",
    [
        (0.0, 6.0),  # line of sight 90 deg left of the yaw: bounded to 6 deg left
        (87.0, 90.0),  # within 6 deg: the line of sight itself
        (93.0, 90.0),
        (170.0, 164.0),  # 80 deg right of the yaw: 6 deg right
        (-80.0, -74.0),  # 170 deg left of the yaw (the shorter way round): 6 deg left
        (-100.0, -106.0),  # 170 deg right of the yaw (the shorter way round): 6 deg right
    ],
)
def test_setpoint_is_bounded_to_the_heading_error_limit(yaw_deg, expected_deg):
    """Robot at the origin, path straight up the y axis far ahead: line of sight 90 deg."""
    g = PathGuidance([(0.0, 0.0), (0.0, 1.0)], BOUNDED)
    out = g.update(0.0, 0.0, math.radians(yaw_deg))
    assert angle_close(out.yaw_setpoint_rad, math.radians(expected_deg))


def test_bound_applies_to_the_point_mode_and_keeps_the_sign():
    g = PathGuidance([(-1.0, 0.0)], BOUNDED)  # a single point behind the robot
    right = g.update(0.0, 1e-6, 0.0)  # line of sight just past -pi: the right turn is shorter
    assert angle_close(right.yaw_setpoint_rad, math.radians(-6.0))
    left = g.update(0.0, -1e-6, 0.0)  # just short of +pi: the left turn is shorter
    assert angle_close(left.yaw_setpoint_rad, math.radians(6.0))


# ---------------------------------------------------------------- slowdown


@pytest.mark.parametrize(
    "remaining, scale",
    [
        (0.5, 1.0),
        (0.02, 1.0),
        (0.015, 0.75),
        (0.01, 0.5),
        (0.005, 0.25),
        (0.002, 0.25),
    ],
)
def test_step_scale_ramps_down_linearly_then_floors(remaining, scale):
    g = PathGuidance([(0.0, 0.0), (1.0, 0.0)], CFG)
    out = g.update(1.0 - remaining, 0.0, 0.0)
    assert out.remaining_m == pytest.approx(remaining, abs=EXACT)
    assert out.step_scale == pytest.approx(scale, abs=1e-9)  # remaining/D, both O(0.01) numbers


def test_slowdown_counts_path_length_not_distance_to_the_end():
    # Two 0.1 m segments out and back: at 5 mm from the final point but on segment 0, the remaining
    # path is 0.1 + 0.095 m, so full step.
    g = PathGuidance([(0.0, 0.0), (0.1, 0.0), (0.0, 0.0)], CFG)
    out = g.update(0.005, 0.0, 0.0)
    assert out.remaining_m == pytest.approx(0.195, abs=EXACT) and out.step_scale == 1.0


def test_no_slowdown_when_distance_is_zero():
    g = PathGuidance([(0.0, 0.0), (1.0, 0.0)], GuidanceConfig.from_config(slowdown_distance_m=0.0))
    assert g.update(0.995, 0.0, 0.0).step_scale == 1.0
    assert g.update(0.9995, 0.0, 0.0).step_scale == 0.0


# ---------------------------------------------------------------- degenerate paths


def test_single_point_is_go_to_point():
    g = PathGuidance([(0.1, 0.2)], CFG)
    assert g.segment_count == 0 and g.length_m == 0.0
    out = g.update(0.0, 0.0, 2.0)
    assert angle_close(out.yaw_setpoint_rad, math.atan2(0.2, 0.1))
    assert out.cross_track_error_m == 0.0 and out.segment_index == 0 and not out.done
    assert out.remaining_m == pytest.approx(math.hypot(0.1, 0.2), abs=EXACT)
    assert out.step_scale == 1.0
    out = g.update(0.1, 0.19, 2.0)  # 1 cm short: slowdown 0.01 / 0.02
    assert out.step_scale == pytest.approx(0.5, abs=1e-9)
    assert angle_close(out.yaw_setpoint_rad, math.pi / 2)
    out = g.update(0.1, 0.2, 2.0)  # exactly on the point: done, no atan2(0, 0)
    assert out.done and out.step_scale == 0.0 and out.yaw_setpoint_rad == pytest.approx(2.0)


def test_repeated_points_are_dropped():
    raw = [(0.0, 0.0), (0.0, 0.0), (0.1, 0.0), (0.1, 0.0), (0.1, 1e-12), (0.1, 0.1)]
    g, ref = PathGuidance(raw, CFG), PathGuidance([(0.0, 0.0), (0.1, 0.0), (0.1, 0.1)], CFG)
    assert g.waypoints_m.shape == (3, 2) and g.segment_count == 2
    rng = np.random.default_rng(7)
    for x, y, yaw in rng.uniform([-0.05, -0.05, -4.0], [0.15, 0.15, 4.0], size=(200, 3)):
        assert g.update(x, y, yaw) == ref.update(x, y, yaw)


def test_only_repeated_points_is_a_single_point():
    g = PathGuidance([(0.3, -0.1)] * 5, CFG, closed=True)
    assert g.waypoints_m.shape == (1, 2) and g.segment_count == 0
    out = g.update(0.0, -0.1, 0.0)
    assert angle_close(out.yaw_setpoint_rad, 0.0) and not out.done
    assert g.update(0.3, -0.1 + 0.5 * DUPLICATE_TOLERANCE_M, 1.0).done


def test_closed_path_repeating_its_start_is_the_same_loop():
    square = [(0.0, 0.0), (0.1, 0.0), (0.1, 0.1), (0.0, 0.1)]
    assert PathGuidance(square + [(0.0, 0.0)], CFG, closed=True).segment_count == 4
    assert PathGuidance(square, CFG, closed=True).segment_count == 4
    assert PathGuidance(square, CFG, closed=False).segment_count == 3


@pytest.mark.parametrize(
    "path, closed",
    [
        ([(0.0, 0.0)], False),
        ([(0.0, 0.0), (0.0, 0.0)], False),
        ([(0.0, 0.0), (0.1, 0.0)], True),
        ([(0.0, 0.0), (0.1, 0.0), (0.0, 0.0)], False),
        ([(0.0, 0.0), (0.1, 0.0), (0.1, 0.1)], True),
    ],
)
def test_never_nan(path, closed):
    # Poses on waypoints, on segment ends, on carrots, and random ones, including exact hits.
    g = PathGuidance(path, CFG, closed=closed)
    rng = np.random.default_rng(3)
    special = [(x, y, 0.0) for x, y in path] + [(0.016, 0.0, 0.0), (0.1 - 0.016, 0.0, 0.0)]
    poses = special + [tuple(p) for p in rng.uniform(-0.2, 0.2, size=(300, 3))]
    for pose in poses:
        out = g.update(*pose)
        values = [
            out.yaw_setpoint_rad,
            out.step_scale,
            out.cross_track_error_m,
            out.along_track_m,
            out.progress_m,
            out.remaining_m,
        ]
        assert all(math.isfinite(v) for v in values), (pose, out)
        assert 0.0 <= out.step_scale <= 1.0 and -math.pi <= out.yaw_setpoint_rad < math.pi


# ---------------------------------------------------------------- closed path


def test_closed_path_returns_to_the_first_point_and_ends():
    square = [(0.0, 0.0), (0.1, 0.0), (0.1, 0.1), (0.0, 0.1)]
    g = PathGuidance(square, CFG, closed=True)
    assert g.length_m == pytest.approx(0.4, abs=EXACT)
    start = g.update(0.0, 0.0, 0.0)  # on the final waypoint, but the lap has not begun
    assert not start.done and start.segment_index == 0 and start.step_scale == 1.0
    assert start.remaining_m == pytest.approx(0.4, abs=EXACT)
    for x, y, index in ((0.1005, 0.0, 1), (0.1, 0.1005, 2), (-0.0005, 0.1, 3)):
        assert g.update(x, y, 0.0).segment_index == index
    out = g.update(0.0, 0.05, -math.pi / 2)  # halfway down the closing segment
    assert out.segment_index == 3 and angle_close(out.yaw_setpoint_rad, -math.pi / 2)
    assert out.progress_m == pytest.approx(0.35, abs=EXACT)
    out = g.update(0.0, -0.003, -math.pi / 2)  # past the start: line of sight back up
    assert not out.done and angle_close(out.yaw_setpoint_rad, math.pi / 2)
    assert g.update(0.0, 0.0005, -math.pi / 2).done


# ---------------------------------------------------------------- bad inputs


@pytest.mark.parametrize(
    "path, problem",
    [
        ([], "empty"),
        (np.empty((0, 2)), "empty"),
        ([(0.0, 0.0), (math.nan, 0.1)], "non-finite"),
        ([(0.0, math.inf)], "non-finite"),
        ([(0.0, 0.0, 0.0), (1.0, 0.0, 0.0)], "shape"),
        ([0.0, 1.0], "shape"),
        ([(0.0, 0.0), (1.0,)], "waypoints_m"),
        ([("a", "b")], "waypoints_m"),
    ],
)
def test_bad_paths_are_refused_naming_the_field(path, problem):
    with pytest.raises(ValueError, match="waypoints_m") as error:
        PathGuidance(path, CFG)
    assert problem in str(error.value)


@pytest.mark.parametrize("index, name", [(0, "x_m"), (1, "y_m"), (2, "yaw_rad")])
@pytest.mark.parametrize("bad", [math.nan, math.inf])
def test_non_finite_pose_is_refused_naming_the_argument(index, name, bad):
    g = PathGuidance([(0.0, 0.0), (1.0, 0.0)], CFG)
    pose = [0.1, 0.0, 0.0]
    pose[index] = bad
    with pytest.raises(ValueError, match=name):
        g.update(*pose)


# ---------------------------------------------------------------- closed-loop kinematic check

SPEED_M_PER_S = 0.08  # 2 S0 per gait cycle at S0 = 1 mm, 40 Hz (paper Section 3.3)
TAU_S = 0.1  # yaw time constant: the paper reaches each 30 deg steering step within 0.2 s
DT_S = 0.001  # the control period Ts


def si(x):
    """Sine integral Si(x) = int_0^x sin(t)/t dt (series; x <= pi/2 here, 20 terms exhaust it)."""
    return sum(
        (-1) ** k * x ** (2 * k + 1) / ((2 * k + 1) * math.factorial(2 * k + 1)) for k in range(20)
    )


def fly(waypoints, closed=True, t_max_s=60.0):
    """Unicycle x' = v s cos(yaw), y' = v s sin(yaw), yaw' = wrap(psi_ref - yaw)/tau (explicit
    Euler at Ts), v the full-step speed and s the step scale; from the first waypoint, facing the
    first segment. Returns (time to done, |e| max, |e| RMS, end distance from start, progress)."""
    g = PathGuidance(waypoints, CFG, closed=closed)
    (x, y), (x1, y1) = waypoints[0], waypoints[1]
    yaw, t, errors = math.atan2(y1 - y, x1 - x), 0.0, []
    while t < t_max_s:
        out = g.update(x, y, yaw)
        errors.append(out.cross_track_error_m)
        if out.done:
            break
        v = SPEED_M_PER_S * out.step_scale
        x, y = x + v * math.cos(yaw) * DT_S, y + v * math.sin(yaw) * DT_S
        yaw += wrap(out.yaw_setpoint_rad - yaw) / TAU_S * DT_S
        t += DT_S
    assert out.done, "mission did not end"
    errors = np.abs(errors)
    end = math.hypot(x - waypoints[0][0], y - waypoints[0][1])
    return t, errors.max(), math.sqrt(np.mean(errors**2)), end, out.progress_m


def expected_time_s(length_m):
    """Time to done on a straight path of `length_m`: full speed to D from the end, then
    r' = -v r/D down to r = s_min D (D/v ln(1/s_min)), then s_min v to the tolerance."""
    d, s_min, tol = CFG.slowdown_distance_m, CFG.min_step_scale, CFG.arrival_tolerance_m
    return (
        (length_m - d) / SPEED_M_PER_S
        + d / SPEED_M_PER_S * math.log(1.0 / s_min)
        + (s_min * d - tol) / (s_min * SPEED_M_PER_S)
    )


def overshoot_bound_m(corner_rad):
    """Cross-track bound after a corner of turning angle D: yaw lag e^{-t/tau} D, so
    |e| <= v int sin(D e^{-t/tau}) dt = v tau Si(D), plus the switching tolerance (the robot may
    switch up to that far from the corner) and one Euler step v Ts."""
    return SPEED_M_PER_S * TAU_S * si(corner_rad) + CFG.arrival_tolerance_m + SPEED_M_PER_S * DT_S


def test_closed_loop_square_ends_at_its_start():
    side = 0.24  # the paper's square: 3 s per side at 8 cm/s (Fig. 34)
    square = [(0.0, 0.0), (side, 0.0), (side, side), (0.0, side)]
    t, e_max, e_rms, end, progress = fly(square)
    print(
        f"square: t {t:.3f} s, |e| max {e_max * 100:.3f} cm, RMS {e_rms * 100:.3f} cm, "
        f"end {end * 100:.3f} cm"
    )
    assert end <= 0.005  # our path bound (docs/design.md 7): within 0.5 cm of the start
    assert (
        end <= CFG.arrival_tolerance_m + SPEED_M_PER_S * DT_S
    )  # stops on arrival, <= one step late
    assert e_max <= overshoot_bound_m(math.pi / 2)  # 1.10 + 0.1 + 0.008 cm
    assert progress >= 4 * side - CFG.arrival_tolerance_m
    # Corner cuts and overshoots change the path length by a few mm a corner: 2 %.
    assert t == pytest.approx(expected_time_s(4 * side), rel=0.02)


def test_closed_loop_circle_ends_at_its_start():
    radius, n = 0.23, 16  # the paper's circle: 8 cm/s at 20 deg/s, R = v / omega = 0.229 m
    circle = [
        (radius * math.sin(2 * math.pi * k / n), radius * (1 - math.cos(2 * math.pi * k / n)))
        for k in range(n)
    ]
    t, e_max, e_rms, end, progress = fly(circle)
    print(
        f"circle: t {t:.3f} s, |e| max {e_max * 100:.3f} cm, RMS {e_rms * 100:.3f} cm, "
        f"end {end * 100:.3f} cm"
    )
    perimeter = 2 * n * radius * math.sin(math.pi / n)
    assert end <= 0.002  # our path bound (docs/design.md 7): within 0.2 cm of the start
    assert end <= CFG.arrival_tolerance_m + SPEED_M_PER_S * DT_S
    assert e_max <= overshoot_bound_m(2 * math.pi / n)  # 0.31 + 0.1 + 0.008 cm
    assert progress >= perimeter - CFG.arrival_tolerance_m
    assert t == pytest.approx(expected_time_s(perimeter), rel=0.02)


# ---------------------------------------------------------------- bounds and set-up cost


def test_a_path_is_bounded_in_length_and_extent():
    from pliobot_msgs_py.limits import MAX_PATH_POSES, PATH_EXTENT_M

    with pytest.raises(
        ValueError,
        match=f"{MAX_PATH_POSES + 1} waypoints, more than the {MAX_PATH_POSES} a path may have",
    ):
        PathGuidance([(1e-3 * i, 0.0) for i in range(MAX_PATH_POSES + 1)], CFG)
    with pytest.raises(ValueError, match=r"beyond \+-100 m in row\(s\) \[1\]"):
        PathGuidance([(0.0, 0.0), (0.0, -1.001 * PATH_EXTENT_M)], CFG)


def test_the_longest_path_sets_up_with_its_lengths_in_one_pass():
    """MAX_PATH_POSES points on a zig-zag of equal legs: the path length before and after each
    segment is k legs and (N - 1 - k) legs (closed forms; set-up is linear in N, so the
    longest path a controller takes costs milliseconds, not the minute a quadratic one did)."""
    from pliobot_msgs_py.limits import MAX_PATH_POSES

    step = 1e-3
    points = [(step * i, step * (i % 2)) for i in range(MAX_PATH_POSES)]
    g = PathGuidance(points, CFG)
    leg = math.hypot(step, step)
    n = g.segment_count
    assert n == MAX_PATH_POSES - 1
    k = np.arange(n)
    np.testing.assert_allclose(g._length_before, k * leg, rtol=1e-12, atol=1e-15)
    np.testing.assert_allclose(g._length_after, (n - 1 - k) * leg, rtol=1e-12, atol=1e-15)
    assert g.length_m == pytest.approx(n * leg, rel=1e-12)
    # the first and last few, exactly as a left-to-right sum gives them
    lengths = [seg[6] for seg in g._segments]
    assert g._length_before[:5] == [sum(lengths[:i]) for i in range(5)]
    assert g._length_after[-3:] == [sum(lengths[i + 1 :]) for i in range(n - 3, n)]
