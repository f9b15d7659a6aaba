"""The path-following figures of a run (beyond the paper): pure functions of numpy arrays.

    ct_max, ct_rms = cross_track_error(run.x_m, run.y_m, waypoints, closed=True)
    final_position_error_m(run.x_m, run.y_m, waypoints, closed=True)

The polyline is the mission's waypoints (closed: back to the first); distances are to its
nearest point, in m. `pliobot_control.lab.judge.summarize` composes them into a path run's
figures, beside the signal metrics of pliobot_control.lab.metrics.
"""

from __future__ import annotations

import math

import numpy as np


def _polyline(waypoints_m, closed: bool) -> np.ndarray:
    points = np.asarray(waypoints_m, dtype=float).reshape(-1, 2)
    if len(points) == 0:
        raise ValueError("the path has no waypoints")
    if not np.all(np.isfinite(points)):
        raise ValueError("the path has non-finite waypoints")
    if closed and len(points) > 1 and not np.array_equal(points[0], points[-1]):
        points = np.vstack([points, points[:1]])
    return points


def cross_track_distance_m(x_m, y_m, waypoints_m, closed: bool = False) -> np.ndarray:
    """Distance of each sample to the nearest point of the polyline through `waypoints_m`
    (closed: with the segment from the last waypoint back to the first). One waypoint: the
    distance to it; repeated waypoints are zero-length segments (their point)."""
    points = _polyline(waypoints_m, closed)
    p = np.column_stack([np.asarray(x_m, dtype=float), np.asarray(y_m, dtype=float)])
    if len(points) == 1:
        return np.hypot(*(p - points[0]).T)
    a, b = points[:-1], points[1:]
    ab = b - a
    length2 = np.sum(ab * ab, axis=1)
    best = np.full(len(p), np.inf)
    for start, seg, l2 in zip(a, ab, length2):
        rel = p - start
        s = np.clip(rel @ seg / l2, 0.0, 1.0) if l2 > 0.0 else np.zeros(len(p))
        best = np.minimum(best, np.hypot(*(rel - s[:, None] * seg).T))
    return best


def cross_track_error(x_m, y_m, waypoints_m, closed: bool = False) -> tuple[float, float]:
    """(max, rms) of `cross_track_distance_m` over every sample, in metres."""
    d = cross_track_distance_m(x_m, y_m, waypoints_m, closed)
    return float(d.max()), float(np.sqrt(np.mean(d * d)))


def final_position_error_m(x_m, y_m, waypoints_m, closed: bool = False) -> float:
    """Distance from the last sample to the final waypoint (the first one on a closed path)."""
    final = _polyline(waypoints_m, closed)[-1]
    return float(math.hypot(x_m[-1] - final[0], y_m[-1] - final[1]))


def time_to_complete_s(
    t_s,
    x_m,
    y_m,
    waypoints_m,
    tolerance_m: float,
    pass_radius_m: float | None = None,
    closed: bool = False,
) -> float:
    """Time from t[0] to the first sample within `tolerance_m` of the final waypoint, after
    every intermediate waypoint has been passed in order (NaN if that never happens).

    Waypoint i (not the first, which is the start, nor the last) counts as passed at the first
    sample within `pass_radius_m` (default: tolerance_m) of it, after waypoint i-1 was passed.
    A path follower with a lookahead cuts corners by less than its lookahead, so a pass radius
    of the lookahead plus the tolerance accepts a corner it took and refuses one it skipped.
    """
    if tolerance_m <= 0.0:
        raise ValueError(f"tolerance_m = {tolerance_m!r} must be > 0")
    radius = tolerance_m if pass_radius_m is None else pass_radius_m
    points = _polyline(waypoints_m, closed)
    t = np.asarray(t_s, dtype=float)
    p = np.column_stack([np.asarray(x_m, dtype=float), np.asarray(y_m, dtype=float)])
    index = 0
    for waypoint in points[1:-1]:
        near = np.flatnonzero(np.hypot(*(p[index:] - waypoint).T) <= radius)
        if near.size == 0:
            return math.nan
        index += int(near[0])
    near = np.flatnonzero(np.hypot(*(p[index:] - points[-1]).T) <= tolerance_m)
    if near.size == 0:
        return math.nan
    return float(t[index + int(near[0])] - t[0])
