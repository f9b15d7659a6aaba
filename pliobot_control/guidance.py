"""Path guidance (beyond the paper, docs/design.md 5.8):
waypoints and the measured pose -> yaw setpoint.

The paper steers by yaw alone (Section 3.3), so position error accumulates (4.21 cm on its
square). This core closes the loop on position: it turns a path of waypoints in `world`
(REP 103: x forward, y left, yaw counter-clockwise, metres) and the measured planar pose into
the yaw setpoint psi_ref of the paper's PID (Eq. 47), a scale for the base step S0 (Eq. 48),
and a stop flag. Pure: no ROS, no clock; `update` is called once per control tick.

Law: pure pursuit along the path. On the current segment A -> B (unit tangent t, left normal n)
the robot at p has along-track s = (p - A).t and cross-track e = (p - A).n (+ = left of the
path); the carrot is the point a lookahead L of arc length further along the path, from s
(round the next corners when s + L passes B), and psi_ref = atan2(carrot - p). Away from corners

    psi_ref = heading(t) + atan2(-e, L)      (carrot on the segment's line)

and near a corner the setpoint turns over the last L before it instead of jumping by the corner
angle when the segment switches (a jump the yaw PID answers with saturated steps). The carrot
stops at the final point, so within L of it (and past it) the law is line of sight to that
point. Segments switch when s passes the segment's length or
the robot is within `arrival_tolerance_m` of its end; the final waypoint only counts by the
tolerance, and then `done` latches (until `reset`), the step scale is 0 and psi_ref holds the yaw
measured at arrival, so the PID does not turn the robot in place after it stops.

Heading-error bound: psi_ref is held within `max_heading_error_rad` of the measured yaw, on the
side of the shorter turn (line-of-sight heading-error saturation). A large error (a corner, a
path starting behind the robot) then asks the PID for a steady, bounded turn while the robot
keeps walking, instead of saturating the allocation into a full-amplitude in-place turn.

Base-step scale: over the last `slowdown_distance_m` of remaining path (distance to the current
segment's end plus the later segments' lengths) it falls linearly, floored at `min_step_scale`.
Remaining path, not distance to the final point: a closed path starts at its final point.

Bounds: at most `MAX_PATH_POSES` waypoints, each within +-`PATH_EXTENT_M` (pliobot_msgs_py.limits);
set-up is linear in the count (cumulative lengths in one pass each way).

Degenerate paths: consecutive repeated points (closer than `DUPLICATE_TOLERANCE_M`, including a
closed path's last point repeating its first) are dropped; one distinct point means "go to that
point" (line of sight to it, stop on arrival). Nothing here returns NaN: a robot exactly on its
carrot (only possible on the final segment's end, which is arrival) takes the segment's heading.
"""

from __future__ import annotations

import dataclasses
import itertools
import math
from collections.abc import Iterable
from pathlib import Path

import numpy as np

from pliobot_msgs_py.angles import wrap_rad
from pliobot_msgs_py.limits import MAX_PATH_POSES, PATH_EXTENT_M
from pliobot_msgs_py.params import config_files, declared_in, from_params, load_params, param

DUPLICATE_TOLERANCE_M = 1e-9
"""Consecutive waypoints closer than this are one point (1 nm: far below any stride, far above
the rounding of coordinates of order 1 m, so a segment's direction is always well defined)."""


@dataclasses.dataclass(frozen=True)
@declared_in("guidance", "guidance")
class GuidanceConfig:
    """Guidance parameters (config/guidance.yaml, section `guidance`); SI, unit in the name."""

    lookahead_m: float = param(
        "The pure-pursuit lookahead L: how far along the path the carrot leads.",
        0.0,
        1.0,
        low_open=True,
    )
    arrival_tolerance_m: float = param(
        "The distance from a waypoint that counts as reaching it.", 0.0, 1.0, low_open=True
    )
    slowdown_distance_m: float = param(
        "The remaining path length over which the base step ramps down to the floor.", 0.0, 1.0
    )
    min_step_scale: float = param(
        "The floor of the base-step scale before arrival.", 0.0, 1.0, low_open=True
    )
    max_heading_error_rad: float = param(
        "The largest heading error the setpoint may ask of the yaw loop.",
        0.0,
        math.pi,
        low_open=True,
    )

    @classmethod
    def from_config(cls, paths: Iterable[Path | str] | None = None, **overrides) -> GuidanceConfig:
        """Load config/guidance.yaml (or `paths`, later files winning), then keyword overrides."""
        params = load_params(config_files("guidance") if paths is None else paths)
        values = {k: v for k, v in params.items() if k.startswith("guidance.")}
        values.update({f"guidance.{k}": v for k, v in overrides.items()})
        return from_params(cls, values, "guidance")


@dataclasses.dataclass(frozen=True, slots=True)
class GuidanceOutput:
    """One tick's guidance.

    Attributes:
        yaw_setpoint_rad: psi_ref for the yaw PID, wrapped to [-pi, pi).
        step_scale: factor on the base step S0, in [0, 1]; 0 once done.
        done: the final waypoint was reached (latched until `reset`).
        segment_index: current segment (0 for a single-point path).
        cross_track_error_m: signed distance from the segment's line, + = left of the path.
        along_track_m: projection on the current segment from its start (may be < 0 or > length).
        progress_m: path length covered: earlier segments plus the projection, clamped to the
            current segment.
        remaining_m: distance to the current segment's end plus the later segments' lengths.
    """

    yaw_setpoint_rad: float
    step_scale: float
    done: bool
    segment_index: int
    cross_track_error_m: float
    along_track_m: float
    progress_m: float
    remaining_m: float


def _checked_waypoints(waypoints_m) -> np.ndarray:
    try:
        points = np.asarray(waypoints_m, dtype=float)
    except (TypeError, ValueError) as error:
        raise ValueError(f"waypoints_m: not an (N, 2) array of numbers ({error})") from None
    if points.size == 0:
        raise ValueError("waypoints_m: empty path, need at least one [x_m, y_m] waypoint")
    if points.ndim != 2 or points.shape[1] != 2:
        raise ValueError(f"waypoints_m: shape {points.shape}, need (N, 2) rows of [x_m, y_m]")
    if len(points) > MAX_PATH_POSES:
        raise ValueError(
            f"waypoints_m: {len(points)} waypoints, more than the {MAX_PATH_POSES} a path may have"
        )
    bad = ~np.isfinite(points).all(axis=1)
    if bad.any():
        raise ValueError(
            f"waypoints_m: non-finite coordinates in row(s) {np.flatnonzero(bad).tolist()[:10]}"
        )
    far = (np.abs(points) > PATH_EXTENT_M).any(axis=1)
    if far.any():
        raise ValueError(
            f"waypoints_m: coordinates beyond +-{PATH_EXTENT_M:g} m in row(s) "
            f"{np.flatnonzero(far).tolist()[:10]}"
        )
    return points


def _dedup(points: np.ndarray, closed: bool) -> np.ndarray:
    keep = [points[0]]
    for point in points[1:]:
        if math.hypot(*(point - keep[-1])) > DUPLICATE_TOLERANCE_M:
            keep.append(point)
    if closed:
        while len(keep) > 1 and math.hypot(*(keep[-1] - keep[0])) <= DUPLICATE_TOLERANCE_M:
            keep.pop()
    return np.array(keep)


class PathGuidance:
    """Line-of-sight guidance along a waypoint path; `reset()` then `update(x, y, yaw)` per tick."""

    def __init__(self, waypoints_m, config: GuidanceConfig | None = None, closed: bool = False):
        """Args:
            waypoints_m: (N, 2) array-like of [x_m, y_m] in `world`, N >= 1.
            config: guidance parameters (None: config/guidance.yaml as it is now).
            closed: the last waypoint connects back to the first; the mission ends after one
                lap, back at the first waypoint.
        Raises ValueError naming the problem (empty, non-finite, wrong shape).
        """
        if not isinstance(closed, (bool, np.bool_)):
            raise ValueError(f"closed: must be true or false, got {closed!r}")
        self.config = GuidanceConfig.from_config() if config is None else config
        self.closed = bool(closed)
        self.waypoints_m = _dedup(_checked_waypoints(waypoints_m), self.closed)
        self.waypoints_m.setflags(write=False)
        points = [tuple(map(float, p)) for p in self.waypoints_m]
        if len(points) > 1 and self.closed:
            points.append(points[0])
        # Per segment: start (ax, ay), unit tangent (tx, ty), length, heading; plain floats for the
        # 1 kHz hot path.
        self._segments = []
        for (ax, ay), (bx, by) in zip(points[:-1], points[1:]):
            length = math.hypot(bx - ax, by - ay)
            tx, ty = (bx - ax) / length, (by - ay) / length
            self._segments.append((ax, ay, bx, by, tx, ty, length, math.atan2(ty, tx)))
        lengths = [seg[6] for seg in self._segments]
        # Path length before and after each segment, one pass each way (linear in the count).
        self._length_before = list(itertools.accumulate(lengths[:-1], initial=0.0))[: len(lengths)]
        after = [0.0] * len(lengths)
        for i in range(len(lengths) - 2, -1, -1):
            after[i] = lengths[i + 1] + after[i + 1]
        self._length_after = after
        self.length_m = float(sum(lengths))
        self.final_waypoint_m = points[-1]
        self.reset()

    @property
    def segment_count(self) -> int:
        return len(self._segments)

    def reset(self):
        """Back to the first segment, not done."""
        self._index = 0
        self._done = False
        self._held_yaw_rad = 0.0

    def update(self, x_m: float, y_m: float, yaw_rad: float) -> GuidanceOutput:
        """Guidance for the measured pose (world frame); ValueError naming a non-finite input."""
        for name, value in (("x_m", x_m), ("y_m", y_m), ("yaw_rad", yaw_rad)):
            if not math.isfinite(value):
                raise ValueError(f"{name} = {value!r}: the measured pose must be finite")
        cfg = self.config
        if not self._segments:
            return self._update_point(x_m, y_m, yaw_rad)
        last = len(self._segments) - 1
        while True:
            ax, ay, bx, by, tx, ty, length, heading = self._segments[self._index]
            dx, dy = x_m - ax, y_m - ay
            along = dx * tx + dy * ty
            cross = dy * tx - dx * ty  # (p - A).n with n = (-ty, tx), the left normal
            to_end = math.hypot(x_m - bx, y_m - by)
            if self._index == last:
                if not self._done and to_end <= cfg.arrival_tolerance_m:
                    self._done = True
                    self._held_yaw_rad = wrap_rad(yaw_rad)
                break
            if to_end <= cfg.arrival_tolerance_m or along >= length:
                self._index += 1
                continue
            break
        i = self._index
        remaining = to_end + self._length_after[i]
        progress = self._length_before[i] + min(max(along, 0.0), length)
        if self._done:
            return GuidanceOutput(
                self._held_yaw_rad, 0.0, True, i, cross, along, progress, remaining
            )
        cx, cy = self._carrot(i, along + cfg.lookahead_m)
        vx, vy = cx - x_m, cy - y_m
        setpoint = math.atan2(vy, vx) if math.hypot(vx, vy) > DUPLICATE_TOLERANCE_M else heading
        return GuidanceOutput(
            self._bounded(setpoint, yaw_rad),
            self._step_scale(remaining),
            False,
            i,
            cross,
            along,
            progress,
            remaining,
        )

    def _carrot(self, index: int, along_m: float) -> tuple[float, float]:
        """The point `along_m` of arc length past segment `index`'s start, following the path
        round its corners; clamped at the final point. Behind the start (along_m < 0) it stays on
        the segment's line."""
        last = len(self._segments) - 1
        while index < last and along_m > self._segments[index][6]:
            along_m -= self._segments[index][6]
            index += 1
        ax, ay, _, _, tx, ty, length, _ = self._segments[index]
        if index == last:
            along_m = min(along_m, length)
        return ax + along_m * tx, ay + along_m * ty

    def _update_point(self, x_m: float, y_m: float, yaw_rad: float) -> GuidanceOutput:
        px, py = self.final_waypoint_m
        distance = math.hypot(px - x_m, py - y_m)
        if not self._done and distance <= self.config.arrival_tolerance_m:
            self._done = True
            self._held_yaw_rad = wrap_rad(yaw_rad)
        if self._done:
            return GuidanceOutput(self._held_yaw_rad, 0.0, True, 0, 0.0, 0.0, 0.0, distance)
        # distance > arrival_tolerance_m > 0 here, so atan2 has a defined direction.
        return GuidanceOutput(
            self._bounded(math.atan2(py - y_m, px - x_m), yaw_rad),
            self._step_scale(distance),
            False,
            0,
            0.0,
            0.0,
            0.0,
            distance,
        )

    def _bounded(self, setpoint_rad: float, yaw_rad: float) -> float:
        """The setpoint, at most `max_heading_error_rad` from the measured yaw (same side)."""
        limit = self.config.max_heading_error_rad
        error = wrap_rad(setpoint_rad - yaw_rad)
        if abs(error) <= limit:
            return wrap_rad(setpoint_rad)
        return wrap_rad(yaw_rad + math.copysign(limit, error))

    def _step_scale(self, remaining_m: float) -> float:
        slowdown = self.config.slowdown_distance_m
        if slowdown <= 0.0 or remaining_m >= slowdown:
            return 1.0
        return max(self.config.min_step_scale, remaining_m / slowdown)
