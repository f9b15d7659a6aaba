"""A 3D scene of a run as visualization_msgs/MarkerArray, built from plain numbers.

Everything is drawn in `world` with explicit geometry, so the scene stands on its own in
Foxglove's 3D panel or RViz even without `/tf` or a robot description (with them, it lies on the
URDF's links):

| namespace | marker | from |
|---|---|---|
| `body` | the frame plate, a CUBE | the body's pose and the plate's size and centre in base_link |
| `legs` | every leg's eight bars, one LINE_LIST | the legs' points in world (pliobot_sim.model.frames) |
| `feet` (ids 1-4) | each sole, a CUBE: green while the ground pushes on it, grey while it is off | the soles' poses and normal forces (/pliobot/foot_contacts' effort) |
| `ground_force` (ids 1-4) | the ground's normal force on each touching foot, an ARROW up from the sole, its length the force times `force_scale_m_per_n`; DELETE while the foot is off | the same forces |
| `path` | the commanded path, a LINE_STRIP on the ground | /pliobot/path's waypoints |
| `trail` | where the body went, a LINE_STRIP | the positions a `Trail` kept |

    geometry = SceneGeometry(**pliobot_sim.description.scene_dimensions(config))
    markers = scene_markers(stamp_ns, geometry, position, orientation_xyzw, segments, feet, feet_xyzw,
                            forces, path_xy, trail.points())

The caller computes the world geometry from the model (RobotFrames.world_points_m and
frames.SEGMENTS for the bars, foot_orientations_xyzw for the soles): this module imports no
model, only the message types (docs/design.md section 6 names the contract's).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from builtin_interfaces.msg import Time
from geometry_msgs.msg import Point
from std_msgs.msg import ColorRGBA
from visualization_msgs.msg import Marker, MarkerArray

from pliobot_msgs_py import contract
from pliobot_msgs_py.names import WORLD_FRAME

SCENE_TOPIC = "/pliobot/scene"
"""The scene's topic: visualization_msgs/MarkerArray, at the rate of the pose (or slower)."""
SCENE_TYPE = "visualization_msgs/msg/MarkerArray"
ROBOT_DESCRIPTION_TOPIC = contract.ROBOT_DESCRIPTION.name
"""The URDF (pliobot_sim.description) as std_msgs/String, latched: robot_state_publisher's topic,
which Foxglove's 3D panel and RViz read; the sim node publishes it (contract.ROBOT_DESCRIPTION)."""
ROBOT_DESCRIPTION_TYPE = contract.ROBOT_DESCRIPTION.type_name

COLORS = {
    "body": (0.25, 0.25, 0.28, 1.0), "legs": (0.75, 0.78, 0.82, 1.0),
    "foot_touching": (0.1, 0.75, 0.2, 1.0), "foot_off": (0.55, 0.55, 0.55, 1.0),
    "ground_force": (0.9, 0.2, 0.15, 1.0), "path": (0.2, 0.45, 0.95, 1.0), "trail": (0.95, 0.6, 0.1, 1.0),
}


@dataclass(frozen=True)
class SceneGeometry:
    """The robot's sizes the scene draws (pliobot_sim.description.scene_dimensions gives them)."""

    frame_size_m: tuple[float, float, float]
    frame_centre_m: tuple[float, float, float]       # in base_link
    foot_size_m: tuple[float, float, float]
    link_width_m: float
    force_scale_m_per_n: float

    @property
    def line_width_m(self) -> float:
        """The width of the path and trail lines: the links' width."""
        return self.link_width_m


class Trail:
    """The body's travelled positions, thinned to one point per `spacing_m` and at most `max_points`
    (the oldest dropped), for the `trail` marker."""

    def __init__(self, spacing_m: float, max_points: int = 10_000):
        if not spacing_m > 0.0:
            raise ValueError(f"Trail spacing_m = {spacing_m!r} must be > 0")
        self.spacing_m, self.max_points = float(spacing_m), int(max_points)
        self._points: list[tuple[float, float, float]] = []

    def add(self, position_m) -> None:
        p = tuple(float(v) for v in position_m)
        if self._points and sum((a - b) ** 2 for a, b in zip(p, self._points[-1])) < self.spacing_m ** 2:
            return
        self._points.append(p)
        if len(self._points) > self.max_points:
            del self._points[0]

    def points(self) -> np.ndarray:
        return np.array(self._points, dtype=float).reshape(-1, 3)


def _time(stamp_ns: int) -> Time:
    sec, nanosec = divmod(int(stamp_ns), 1_000_000_000)
    return Time(sec=sec, nanosec=nanosec)


def _color(name: str) -> ColorRGBA:
    r, g, b, a = COLORS[name]
    return ColorRGBA(r=r, g=g, b=b, a=a)


def _point(xyz) -> Point:
    x, y, z = (float(v) for v in xyz)
    return Point(x=x, y=y, z=z)


def _marker(stamp: Time, ns: str, marker_id: int, kind: int) -> Marker:
    m = Marker()
    m.header.stamp, m.header.frame_id = stamp, WORLD_FRAME
    m.ns, m.id, m.type, m.action = ns, marker_id, kind, Marker.ADD
    m.pose.orientation.w = 1.0
    m.frame_locked = False
    return m


def _pose(m: Marker, position, orientation_xyzw) -> None:
    p, o = m.pose.position, m.pose.orientation
    p.x, p.y, p.z = (float(v) for v in position)
    o.x, o.y, o.z, o.w = (float(v) for v in orientation_xyzw)


def _rotate(q, v) -> np.ndarray:
    x, y, z, w = (float(c) for c in q)
    u = np.array([x, y, z])
    v = np.asarray(v, dtype=float)
    return v + 2.0 * np.cross(u, np.cross(u, v) + w * v)


def _line(stamp: Time, ns: str, points, width_m: float, kind: int) -> Marker:
    m = _marker(stamp, ns, 0, kind)
    m.scale.x = float(width_m)
    m.color = _color(ns)
    m.points = [_point(p) for p in points]
    return m


def scene_markers(stamp_ns: int, geometry: SceneGeometry, position_m, orientation_xyzw, segments_m,
                  feet_m, feet_xyzw, foot_forces_n, path_xy_m=None, trail_m=None) -> MarkerArray:
    """The scene at one instant.

    position_m (3,), orientation_xyzw (4,): the body's pose in world; segments_m (n, 2, 3): the legs'
    bars, end to end, in world; feet_m (4, 3), feet_xyzw (4, 4): the soles' centres and
    orientations; foot_forces_n (4,): the ground's normal force on each (0: off the ground);
    path_xy_m (k, 2): the commanded waypoints, or None; trail_m (j, 3): the travelled points, or
    None. The path and the trail are drawn once they have two points.
    """
    stamp = _time(stamp_ns)
    feet, feet_q = np.asarray(feet_m, dtype=float), np.asarray(feet_xyzw, dtype=float)
    forces = np.asarray(foot_forces_n, dtype=float)
    if feet.shape != (4, 3) or feet_q.shape != (4, 4) or forces.shape != (4,):
        raise ValueError(f"feet_m, feet_xyzw, foot_forces_n must have shapes (4, 3), (4, 4), (4,); got "
                         f"{feet.shape}, {feet_q.shape}, {forces.shape}")
    out = MarkerArray()

    body = _marker(stamp, "body", 0, Marker.CUBE)
    _pose(body, np.asarray(position_m, dtype=float) + _rotate(orientation_xyzw, geometry.frame_centre_m),
          orientation_xyzw)
    body.scale.x, body.scale.y, body.scale.z = (float(v) for v in geometry.frame_size_m)
    body.color = _color("body")
    out.markers.append(body)

    segments = np.asarray(segments_m, dtype=float).reshape(-1, 3)
    out.markers.append(_line(stamp, "legs", segments, geometry.link_width_m, Marker.LINE_LIST))

    up = np.array([0.0, 0.0, 1.0])
    for i in range(4):
        touching = forces[i] > 0.0
        foot = _marker(stamp, "feet", i + 1, Marker.CUBE)
        _pose(foot, feet[i], feet_q[i])
        foot.scale.x, foot.scale.y, foot.scale.z = (float(v) for v in geometry.foot_size_m)
        foot.color = _color("foot_touching" if touching else "foot_off")
        out.markers.append(foot)
        arrow = _marker(stamp, "ground_force", i + 1, Marker.ARROW)
        if touching:
            arrow.points = [_point(feet[i]), _point(feet[i] + up * forces[i] * geometry.force_scale_m_per_n)]
            arrow.scale.x = geometry.link_width_m                 # shaft diameter
            arrow.scale.y = 2.0 * geometry.link_width_m           # head diameter
            arrow.scale.z = 0.0                                   # head length: the viewer's default
            arrow.color = _color("ground_force")
        else:
            arrow.action = Marker.DELETE
        out.markers.append(arrow)

    if path_xy_m is not None and len(path_xy_m) >= 2:
        path = np.column_stack([np.asarray(path_xy_m, dtype=float).reshape(-1, 2), np.zeros(len(path_xy_m))])
        out.markers.append(_line(stamp, "path", path, geometry.line_width_m, Marker.LINE_STRIP))
    if trail_m is not None and len(trail_m) >= 2:
        out.markers.append(_line(stamp, "trail", np.asarray(trail_m, dtype=float), geometry.line_width_m,
                                 Marker.LINE_STRIP))
    return out
