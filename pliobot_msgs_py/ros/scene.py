"""A 3D scene of a run as visualization_msgs/MarkerArray, built from plain numbers.

Everything is drawn in `world` with explicit geometry, so the scene stands on its own in
Foxglove's 3D panel or RViz even without `/tf` or a robot description (with them, it lies on the
URDF's links). Each namespace, its marker and what the marker is drawn from:

- `body`: the frame plate, a CUBE. From the body's pose and the plate's size and centre in
  base_link.
- `legs`: every leg's eight bars, one LINE_LIST. From the legs' points in world
  (pliobot_sim.model.frames).
- `feet` (ids 1-4): each sole, a CUBE: green while the ground pushes on it, grey while it is off.
  From the soles' poses and normal forces (/pliobot/foot_contacts' effort).
- `ground_force` (ids 1-4): the ground's normal force on each touching foot, an ARROW up from the
  sole, its length the force times `force_scale_m_per_n`; DELETE while the foot is off. From the
  same forces.
- `path`: the commanded path, a LINE_STRIP on the ground. From /pliobot/path's waypoints.
- `trail`: where the body went, a LINE_STRIP. From the positions a `Trail` kept.

The scene is composed once, by `compose_scene`, as plain data: one `SceneMarker` per marker
(floats, ints, and its points as a numpy (n, 3) array). Two encoders write that one description,
`markers_cdr` and `markers_message`; the functions to call do both steps:

    geometry = SceneGeometry(**pliobot_sim.description.scene_dimensions(config))
    args = (stamp_ns, geometry, position, orientation_xyzw, segments, feet, feet_xyzw, forces,
            path_xy, trail.points())
    data = scene_markers_cdr(*args)     # the CDR bytes a recording or a live view sends
    markers = scene_markers(*args)      # the same MarkerArray as rclpy message objects

`scene_markers_cdr` packs the bytes directly: little-endian XCDR1 after the encapsulation header
`00 01 00 00`, each primitive aligned to its size from the end of that header, every pad byte
zero, each marker's points in one numpy copy. rclpy's `serialize_message` of the same message
leaves its pad bytes uninitialised, so those bytes can differ from run to run; these cannot.
test/ros/test_scene.py holds them byte for byte to mcap_ros2's encoder and rclpy's decoding of
them to `scene_markers`. The message's colours are float32, so the description keeps them
rounded to float32 (a round trip through CDR changes nothing).

The caller computes the world geometry from the model (RobotFrames.world_points_m and
frames.SEGMENTS for the bars, foot_orientations_xyzw for the soles): this module imports no
model, only the message types (docs/design.md section 6 names the contract's).
"""

from __future__ import annotations

import struct
from dataclasses import dataclass

import numpy as np
from geometry_msgs.msg import Point
from visualization_msgs.msg import Marker, MarkerArray

from pliobot_msgs_py.cdr import ENCAPSULATION, ORIGIN
from pliobot_msgs_py.names import WORLD_FRAME
from pliobot_msgs_py.ros import contract

SCENE_TOPIC = "/pliobot/scene"
"""The scene's topic: visualization_msgs/MarkerArray, at the rate of the pose (or slower)."""
SCENE_TYPE = "visualization_msgs/msg/MarkerArray"
ROBOT_DESCRIPTION_TOPIC = contract.ROBOT_DESCRIPTION.name
"""The URDF (pliobot_sim.description) as std_msgs/String, latched: robot_state_publisher's topic,
which Foxglove's 3D panel and RViz read; the sim node publishes it (contract.ROBOT_DESCRIPTION)."""
ROBOT_DESCRIPTION_TYPE = contract.ROBOT_DESCRIPTION.type_name

COLORS = {
    "body": (0.25, 0.25, 0.28, 1.0),
    "legs": (0.75, 0.78, 0.82, 1.0),
    "foot_touching": (0.1, 0.75, 0.2, 1.0),
    "foot_off": (0.55, 0.55, 0.55, 1.0),
    "ground_force": (0.9, 0.2, 0.15, 1.0),
    "path": (0.2, 0.45, 0.95, 1.0),
    "trail": (0.95, 0.6, 0.1, 1.0),
}

_U32 = struct.Struct("<I")
_TIME = struct.Struct("<iI")
_KIND = struct.Struct("<iii")  # id, type, action
_POSE_SCALE = struct.Struct("<10d")  # pose.position, pose.orientation, scale
_COLOR = struct.Struct("<4f")
_LIFETIME_LOCKED = struct.Struct("<iI?")  # lifetime (0: forever), frame_locked


@dataclass(frozen=True)
class SceneGeometry:
    """The robot's sizes the scene draws (pliobot_sim.description.scene_dimensions gives them)."""

    frame_size_m: tuple[float, float, float]
    frame_centre_m: tuple[float, float, float]  # in base_link
    foot_size_m: tuple[float, float, float]
    link_width_m: float
    force_scale_m_per_n: float

    @property
    def line_width_m(self) -> float:
        """The width of the path and trail lines: the links' width."""
        return self.link_width_m


@dataclass(frozen=True, eq=False)
class SceneMarker:
    """One marker of the scene as plain data. Every marker is in `world`, stamped with the
    scene's time, lasts until replaced (lifetime 0) and is not frame-locked; its fields beyond
    these (colors, texture, uv_coordinates, text, mesh) are empty. Built with any numbers; kept
    as floats (the colour rounded to the float32 the message carries) and points as a float64
    (n, 3) array, or None for none."""

    ns: str
    id: int
    type: int
    action: int = Marker.ADD
    position: tuple[float, float, float] = (0.0, 0.0, 0.0)
    orientation_xyzw: tuple[float, float, float, float] = (0.0, 0.0, 0.0, 1.0)
    scale: tuple[float, float, float] = (0.0, 0.0, 0.0)
    color: tuple[float, float, float, float] = (0.0, 0.0, 0.0, 0.0)  # r, g, b, a
    points: np.ndarray | None = None

    def __post_init__(self):
        set_ = object.__setattr__
        set_(self, "ns", str(self.ns))
        for name in ("id", "type", "action"):
            set_(self, name, int(getattr(self, name)))
        for name, size in (("position", 3), ("orientation_xyzw", 4), ("scale", 3), ("color", 4)):
            values = tuple(float(v) for v in getattr(self, name))
            if len(values) != size:
                raise ValueError(
                    f"marker {self.ns}/{self.id}: {name} has {len(values)} numbers, not {size}"
                )
            set_(self, name, values)
        set_(self, "color", _COLOR.unpack(_COLOR.pack(*self.color)))
        if self.points is not None:
            points = np.asarray(self.points, dtype=float)
            if points.ndim != 2 or points.shape[1] != 3:
                raise ValueError(
                    f"marker {self.ns}/{self.id}: points must have shape (n, 3); got {points.shape}"
                )
            set_(self, "points", points)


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
        if (
            self._points
            and sum((a - b) ** 2 for a, b in zip(p, self._points[-1])) < self.spacing_m**2
        ):
            return
        self._points.append(p)
        if len(self._points) > self.max_points:
            del self._points[0]

    def points(self) -> np.ndarray:
        return np.array(self._points, dtype=float).reshape(-1, 3)


def _rotate(q, v) -> np.ndarray:
    x, y, z, w = (float(c) for c in q)
    u = np.array([x, y, z])
    v = np.asarray(v, dtype=float)
    return v + 2.0 * np.cross(u, np.cross(u, v) + w * v)


def _line(ns: str, points, width_m: float, kind: int) -> SceneMarker:
    return SceneMarker(ns, 0, kind, scale=(width_m, 0.0, 0.0), color=COLORS[ns], points=points)


def compose_scene(
    geometry: SceneGeometry,
    position_m,
    orientation_xyzw,
    segments_m,
    feet_m,
    feet_xyzw,
    foot_forces_n,
    path_xy_m=None,
    trail_m=None,
) -> tuple[SceneMarker, ...]:
    """The scene's markers, in order, as plain data (the arguments are scene_markers')."""
    feet, feet_q = np.asarray(feet_m, dtype=float), np.asarray(feet_xyzw, dtype=float)
    forces = np.asarray(foot_forces_n, dtype=float)
    if feet.shape != (4, 3) or feet_q.shape != (4, 4) or forces.shape != (4,):
        raise ValueError(
            f"feet_m, feet_xyzw, foot_forces_n must have shapes (4, 3), (4, 4), (4,); got "
            f"{feet.shape}, {feet_q.shape}, {forces.shape}"
        )
    width = geometry.link_width_m
    centre = np.asarray(position_m, dtype=float) + _rotate(
        orientation_xyzw, geometry.frame_centre_m
    )
    out = [
        SceneMarker(
            "body",
            0,
            Marker.CUBE,
            position=centre,
            orientation_xyzw=orientation_xyzw,
            scale=geometry.frame_size_m,
            color=COLORS["body"],
        ),
        _line("legs", np.asarray(segments_m, dtype=float).reshape(-1, 3), width, Marker.LINE_LIST),
    ]
    up = np.array([0.0, 0.0, 1.0])
    for i in range(4):
        touching = forces[i] > 0.0
        out.append(
            SceneMarker(
                "feet",
                i + 1,
                Marker.CUBE,
                position=feet[i],
                orientation_xyzw=feet_q[i],
                scale=geometry.foot_size_m,
                color=COLORS["foot_touching" if touching else "foot_off"],
            )
        )
        if touching:
            out.append(
                SceneMarker(
                    "ground_force",
                    i + 1,
                    Marker.ARROW,
                    scale=(
                        width,
                        2.0 * width,
                        0.0,
                    ),  # shaft, head diameters; head length 0: the viewer's
                    color=COLORS["ground_force"],
                    points=np.stack(
                        [feet[i], feet[i] + up * forces[i] * geometry.force_scale_m_per_n]
                    ),
                )
            )
        else:
            out.append(SceneMarker("ground_force", i + 1, Marker.ARROW, action=Marker.DELETE))
    if path_xy_m is not None and len(path_xy_m) >= 2:
        path = np.column_stack(
            [np.asarray(path_xy_m, dtype=float).reshape(-1, 2), np.zeros(len(path_xy_m))]
        )
        out.append(_line("path", path, geometry.line_width_m, Marker.LINE_STRIP))
    if trail_m is not None and len(trail_m) >= 2:
        out.append(_line("trail", trail_m, geometry.line_width_m, Marker.LINE_STRIP))
    return tuple(out)


def markers_message(stamp_ns: int, markers) -> MarkerArray:
    """A description's MarkerArray as rclpy message objects."""
    sec, nanosec = divmod(int(stamp_ns), 1_000_000_000)
    out = MarkerArray()
    for m in markers:
        msg = Marker()
        msg.header.stamp.sec, msg.header.stamp.nanosec = sec, nanosec
        msg.header.frame_id = WORLD_FRAME
        msg.ns, msg.id, msg.type, msg.action = m.ns, m.id, m.type, m.action
        p, o, s, c = msg.pose.position, msg.pose.orientation, msg.scale, msg.color
        p.x, p.y, p.z = m.position
        o.x, o.y, o.z, o.w = m.orientation_xyzw
        s.x, s.y, s.z = m.scale
        c.r, c.g, c.b, c.a = m.color
        if m.points is not None:
            msg.points = [Point(x=x, y=y, z=z) for x, y, z in m.points.tolist()]
        out.markers.append(msg)
    return out


class _Cdr:
    """CDR being written: its parts and its size so far (from the start of the message, the
    encapsulation header included when `size` starts at ORIGIN after it)."""

    __slots__ = ("parts", "size")

    def __init__(self, parts: list[bytes], size: int):
        self.parts, self.size = parts, size

    def put(self, alignment: int, data: bytes) -> None:
        """`data` after the zero bytes that align its start to `alignment` from ORIGIN."""
        pad = -(self.size - ORIGIN) % alignment
        if pad:
            self.parts.append(bytes(pad))
        self.parts.append(data)
        self.size += pad + len(data)

    def string(self, text: str) -> None:
        data = text.encode("utf-8") + b"\0"
        self.put(4, _U32.pack(len(data)))
        self.put(1, data)


def _empty_tail() -> bytes:
    """A Marker's fields after `points`, all empty: colors[], texture_resource, texture
    (sensor_msgs/CompressedImage: header, format, data[]), uv_coordinates[], text, mesh_resource,
    mesh_file (filename, data[]), mesh_use_embedded_materials. Nothing in them is wider than 4
    bytes, and `points` ends 4-aligned, so these bytes are the same after every marker."""
    cdr = _Cdr([], ORIGIN)
    cdr.put(4, _U32.pack(0))  # colors
    cdr.string("")  # texture_resource
    cdr.put(4, _TIME.pack(0, 0))  # texture.header.stamp
    cdr.string("")  # texture.header.frame_id
    cdr.string("")  # texture.format
    cdr.put(4, _U32.pack(0))  # texture.data
    cdr.put(4, _U32.pack(0))  # uv_coordinates
    cdr.string("")  # text
    cdr.string("")  # mesh_resource
    cdr.string("")  # mesh_file.filename
    cdr.put(4, _U32.pack(0))  # mesh_file.data
    cdr.put(1, b"\0")  # mesh_use_embedded_materials
    return b"".join(cdr.parts)


_TAIL = _empty_tail()


def markers_cdr(stamp_ns: int, markers) -> bytes:
    """A description's MarkerArray as CDR bytes (the module's docstring gives the encoding)."""
    sec, nanosec = divmod(int(stamp_ns), 1_000_000_000)
    stamp = _TIME.pack(sec, nanosec)
    cdr = _Cdr([ENCAPSULATION], len(ENCAPSULATION))
    cdr.put(4, _U32.pack(len(markers)))
    for m in markers:
        cdr.put(4, stamp)
        cdr.string(WORLD_FRAME)
        cdr.string(m.ns)
        cdr.put(4, _KIND.pack(m.id, m.type, m.action))
        cdr.put(8, _POSE_SCALE.pack(*m.position, *m.orientation_xyzw, *m.scale))
        cdr.put(4, _COLOR.pack(*m.color))
        cdr.put(4, _LIFETIME_LOCKED.pack(0, 0, False))
        count = 0 if m.points is None else len(m.points)
        cdr.put(4, _U32.pack(count))
        if count:
            cdr.put(8, m.points.astype("<f8", copy=False).tobytes())
        cdr.put(4, _TAIL)
    return b"".join(cdr.parts)


def scene_markers(
    stamp_ns: int,
    geometry: SceneGeometry,
    position_m,
    orientation_xyzw,
    segments_m,
    feet_m,
    feet_xyzw,
    foot_forces_n,
    path_xy_m=None,
    trail_m=None,
) -> MarkerArray:
    """The scene at one instant, as rclpy message objects.

    position_m (3,), orientation_xyzw (4,): the body's pose in world; segments_m (n, 2, 3): the
    legs' bars, end to end, in world; feet_m (4, 3), feet_xyzw (4, 4): the soles' centres and
    orientations; foot_forces_n (4,): the ground's normal force on each (0: off the ground);
    path_xy_m (k, 2): the commanded waypoints, or None; trail_m (j, 3): the travelled points, or
    None. The path and the trail are drawn once they have two points.
    """
    return markers_message(
        stamp_ns,
        compose_scene(
            geometry,
            position_m,
            orientation_xyzw,
            segments_m,
            feet_m,
            feet_xyzw,
            foot_forces_n,
            path_xy_m,
            trail_m,
        ),
    )


def scene_markers_cdr(
    stamp_ns: int,
    geometry: SceneGeometry,
    position_m,
    orientation_xyzw,
    segments_m,
    feet_m,
    feet_xyzw,
    foot_forces_n,
    path_xy_m=None,
    trail_m=None,
) -> bytes:
    """The CDR bytes of `scene_markers` with the same arguments (what a recording stores and a
    live view sends), packed directly from the same description."""
    return markers_cdr(
        stamp_ns,
        compose_scene(
            geometry,
            position_m,
            orientation_xyzw,
            segments_m,
            feet_m,
            feet_xyzw,
            foot_forces_n,
            path_xy_m,
            trail_m,
        ),
    )
