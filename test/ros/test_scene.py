"""The 3D scene (pliobot_msgs_py.ros.scene) built from the model's numbers, checked against
independent geometry: the frame plate's corners (model.body.frame_corners_m), the soles' poses
from yourdfpy's forward kinematics of the URDF, the closed-form kinematics' feet; and as messages:
rclpy serialises it and mcap_ros2 decodes it from the installed MarkerArray definition. The
directly packed CDR (`scene_markers_cdr`) is held byte for byte to mcap_ros2's encoder of that
definition (which writes its pad bytes as zeros) fed the message objects' fields, and rclpy's
decoding of it to `scene_markers`, over random scenes.
Tolerances: 1e-12 m on millimetre lengths (rounding along separate paths).
"""

from __future__ import annotations

import array
import math

import numpy as np
import pytest
import yourdfpy
from rclpy.serialization import deserialize_message, serialize_message
from visualization_msgs.msg import Marker, MarkerArray

from pliobot_msgs_py.names import BASE_FRAME, WORLD_FRAME
from pliobot_msgs_py.ros.scene import (
    SceneGeometry,
    SceneMarker,
    Trail,
    markers_cdr,
    markers_message,
    scene_markers,
    scene_markers_cdr,
)
from pliobot_msgs_py.schemas import ros2msg_schema
from pliobot_sim.config import SimConfig
from pliobot_sim.description import robot_description, robot_frames, scene_dimensions
from pliobot_sim.model.body import frame_corners_m, leg_to_body
from pliobot_sim.model.frames import SEGMENTS, foot_frame, rotation_matrix

TOL_M = 1e-12
FORCES_N = np.array([4e-3, 0.0, 3e-3, 0.0])


@pytest.fixture(scope="module")
def geometry():
    return SceneGeometry(**scene_dimensions(SimConfig.from_config()))


@pytest.fixture(scope="module")
def frames():
    return robot_frames(SimConfig.from_config())


@pytest.fixture(scope="module")
def scene(frames):
    rng = np.random.default_rng(5)
    yaw = 0.6
    q = np.array([0.02, -0.03, math.sin(yaw / 2), math.cos(yaw / 2)])
    q /= np.linalg.norm(q)
    position = np.array([0.05, -0.02, 0.0104])
    actuators = rng.uniform(-1, 1, size=8) * frames.kinematics.stroke_limit_m
    points = frames.world_points_m(position, q, actuators)
    segments = points[:, SEGMENTS]  # (4, 8, 2, 3)
    feet = points[:, 4]  # D
    feet_q = frames.foot_orientations_xyzw(q, actuators)
    trail = Trail(spacing_m=0.9e-3)
    for k in range(101):  # every 0.5 mm: the half steps fall inside the spacing
        trail.add((k * 0.5e-3, -0.02, 0.0104))
    geometry = SceneGeometry(**scene_dimensions(SimConfig.from_config()))
    path = np.array([[0.0, 0.0], [0.2, 0.0], [0.2, 0.2]])
    markers = scene_markers(
        1_500_000_000, geometry, position, q, segments, feet, feet_q, FORCES_N, path, trail.points()
    )
    return dict(
        position=position,
        q=q,
        actuators=actuators,
        feet=feet,
        feet_q=feet_q,
        geometry=geometry,
        path=path,
        trail=trail,
        markers=markers,
        segments=segments,
    )


def _by(markers, ns, marker_id=0) -> Marker:
    found = [m for m in markers.markers if m.ns == ns and m.id == marker_id]
    assert len(found) == 1, (ns, marker_id)
    return found[0]


def _xyz(p):
    return np.array([p.x, p.y, p.z])


def _xyzw(o):
    return np.array([o.x, o.y, o.z, o.w])


def test_it_is_a_marker_array_rclpy_serialises(scene):
    data = serialize_message(scene["markers"])
    back = deserialize_message(data, MarkerArray)
    # the colours are float32 in the message and the scene keeps them rounded so: no change
    assert back == scene["markers"]
    assert [m.points for m in back.markers] == [m.points for m in scene["markers"].markers]
    assert {m.header.frame_id for m in back.markers} == {WORLD_FRAME}
    assert {m.ns for m in back.markers} == {"body", "legs", "feet", "ground_force", "path", "trail"}


def test_mcap_ros2_decodes_it(scene, tmp_path):
    from mcap.writer import Writer

    from pliobot_msgs_py.mcap_io import read_ros2_messages

    path = tmp_path / "scene.mcap"
    with open(path, "wb") as stream:
        writer = Writer(stream)
        writer.start(profile="ros2", library="test")
        schema = writer.register_schema(
            name="visualization_msgs/msg/MarkerArray",
            encoding="ros2msg",
            data=ros2msg_schema("visualization_msgs/msg/MarkerArray").encode(),
        )
        channel = writer.register_channel(
            topic="/pliobot/scene", message_encoding="cdr", schema_id=schema
        )
        writer.add_message(
            channel, log_time=1, publish_time=1, data=serialize_message(scene["markers"])
        )
        writer.finish()
    ((_, _, decoded),) = list(read_ros2_messages(path))
    assert [m.ns for m in decoded.markers] == [m.ns for m in scene["markers"].markers]
    assert decoded.markers[1].points[3].z == scene["markers"].markers[1].points[3].z


def test_body_cube_is_the_frame_plate(scene, frames):
    body = _by(scene["markers"], "body")
    assert body.type == Marker.CUBE
    rot = rotation_matrix(_xyzw(body.pose.orientation))
    half = np.array([body.scale.x, body.scale.y, body.scale.z]) / 2
    signs = np.array([[sx, sy, sz] for sx in (-1, 1) for sy in (-1, 1) for sz in (-1, 1)])
    drawn = (signs * half) @ rot.T + _xyz(body.pose.position)
    model = (
        frame_corners_m(SimConfig.from_config().body, frames.frame_centre_m)
        @ rotation_matrix(scene["q"]).T
        + scene["position"]
    )
    assert np.allclose(drawn, model, atol=TOL_M)


def test_legs_end_on_the_kinematic_feet(scene, frames):
    legs = _by(scene["markers"], "legs")
    assert legs.type == Marker.LINE_LIST and len(legs.points) == 4 * len(SEGMENTS) * 2
    ends = np.array([_xyz(p) for p in legs.points]).reshape(4, len(SEGMENTS), 2, 3)
    rot, a = rotation_matrix(scene["q"]), scene["actuators"]
    lower_leg = SEGMENTS.index((1, 4))  # A1 -> D
    for leg in range(4):
        d = frames.kinematics.foot_from_actuators(a[2 * leg], a[2 * leg + 1])
        expected = rot @ (frames.mounts_m[leg] + leg_to_body(d)) + scene["position"]
        assert np.allclose(ends[leg, lower_leg, 1], expected, atol=TOL_M)


def test_soles_are_where_the_urdf_puts_them_coloured_by_contact(scene, frames, tmp_path):
    path = tmp_path / "pliobot.urdf"
    path.write_text(robot_description(SimConfig.from_config()))
    urdf = yourdfpy.URDF.load(str(path), load_meshes=False, build_collision_scene_graph=False)
    urdf.update_cfg(frames.joint_positions(scene["actuators"]))
    base = np.eye(4)
    base[:3, :3], base[:3, 3] = rotation_matrix(scene["q"]), scene["position"]
    for leg in range(1, 5):
        foot = _by(scene["markers"], "feet", leg)
        pose = base @ urdf.get_transform(foot_frame(leg), BASE_FRAME)
        assert np.allclose(_xyz(foot.pose.position), pose[:3, 3], atol=TOL_M)
        assert np.allclose(rotation_matrix(_xyzw(foot.pose.orientation)), pose[:3, :3], atol=1e-12)
        touching = FORCES_N[leg - 1] > 0
        green = (foot.color.r, foot.color.g, foot.color.b)
        assert (green[1] > green[0] + 0.3) == touching  # green on the ground, grey off it


def test_ground_force_arrows_scale_with_the_force(scene):
    g = scene["geometry"]
    for leg in range(1, 5):
        arrow = _by(scene["markers"], "ground_force", leg)
        if FORCES_N[leg - 1] == 0.0:
            assert arrow.action == Marker.DELETE
            continue
        start, end = (_xyz(p) for p in arrow.points)
        assert np.allclose(start, scene["feet"][leg - 1], atol=TOL_M)
        assert np.allclose(
            end - start, [0.0, 0.0, FORCES_N[leg - 1] * g.force_scale_m_per_n], atol=TOL_M
        )
    # the whole weight, shared by the touching feet, draws as long as the frame plate
    weight_n = (
        robot_frames(SimConfig.from_config()).total_mass_kg
        * SimConfig.from_config().leg_dynamics.gravity_m_per_s2
    )
    assert weight_n * g.force_scale_m_per_n == pytest.approx(g.frame_size_m[0], rel=1e-12)


def test_path_and_trail(scene):
    path = _by(scene["markers"], "path")
    assert path.type == Marker.LINE_STRIP
    assert [(p.x, p.y, p.z) for p in path.points] == [(x, y, 0.0) for x, y in scene["path"]]
    trail = _by(scene["markers"], "trail")
    xs = [p.x for p in trail.points]
    assert xs == [k * 1e-3 for k in range(51)]  # one point per 1 mm
    short = Trail(1e-3, max_points=3)
    for x in range(5):
        short.add((x * 1e-3, 0.0, 0.0))
    assert short.points()[:, 0].tolist() == [2e-3, 3e-3, 4e-3]


def test_bad_shapes_are_refused(scene):
    s = scene
    with pytest.raises(ValueError, match="feet_m, feet_xyzw, foot_forces_n must have shapes"):
        scene_markers(
            0,
            s["geometry"],
            s["position"],
            s["q"],
            s["segments"],
            s["feet"][:3],
            s["feet_q"],
            FORCES_N,
        )
    with pytest.raises(ValueError, match="spacing_m"):
        Trail(0.0)
    for bad in (s["feet"][:3], s["feet"].ravel()):
        for encode in (scene_markers, scene_markers_cdr):
            with pytest.raises(
                ValueError, match="feet_m, feet_xyzw, foot_forces_n must have shapes"
            ):
                encode(
                    0,
                    s["geometry"],
                    s["position"],
                    s["q"],
                    s["segments"],
                    bad,
                    s["feet_q"],
                    FORCES_N,
                )
    for encode in (scene_markers, scene_markers_cdr):
        with pytest.raises(ValueError, match="feet_m, feet_xyzw, foot_forces_n must have shapes"):
            encode(
                0,
                s["geometry"],
                s["position"],
                s["q"],
                s["segments"],
                s["feet"],
                s["feet_q"],
                FORCES_N[:3],
            )
        with pytest.raises(ValueError, match=r"marker trail/0: points must have shape \(n, 3\)"):
            encode(
                0,
                s["geometry"],
                s["position"],
                s["q"],
                s["segments"],
                s["feet"],
                s["feet_q"],
                FORCES_N,
                None,
                np.zeros((5, 2)),
            )


# -- the CDR bytes ---------------------------------------------------------------------------------

MARKER_ARRAY = "visualization_msgs/msg/MarkerArray"


@pytest.fixture(scope="module")
def mcap_encoder():
    from mcap_ros2._dynamic import serialize_dynamic

    return serialize_dynamic(MARKER_ARRAY, ros2msg_schema(MARKER_ARRAY))[MARKER_ARRAY]


def _as_dict(msg):
    """A message object's fields as nested dicts, every field from rclpy's own field list (uint8
    sequences as bytes, other sequences as lists): the input mcap_ros2's encoder takes."""
    if hasattr(msg, "get_fields_and_field_types"):
        return {name: _as_dict(getattr(msg, name)) for name in msg.get_fields_and_field_types()}
    if isinstance(msg, array.array):
        return msg.tobytes() if msg.typecode == "B" else msg.tolist()
    if isinstance(msg, (list, tuple)):
        return [_as_dict(v) for v in msg]
    return msg


def _random_scene(frames, geometry, seed, path_points, trail_points, touching):
    """scene_markers' arguments for a random pose and legs; `path_points`, `trail_points`: None or
    how many; `touching`: which feet the ground pushes on."""
    rng = np.random.default_rng(seed)
    q = rng.normal(size=4)
    q /= np.linalg.norm(q)
    position = rng.uniform(-0.5, 0.5, size=3)
    actuators = rng.uniform(-1, 1, size=8) * frames.kinematics.stroke_limit_m
    points = frames.world_points_m(position, q, actuators)
    forces = np.where(touching, rng.uniform(1e-4, 1e-2, size=4), 0.0)
    path = None if path_points is None else rng.uniform(-1, 1, size=(path_points, 2))
    trail = None if trail_points is None else rng.uniform(-1, 1, size=(trail_points, 3))
    stamp_ns = int(rng.integers(0, 2**31 * 10**9))
    return (
        stamp_ns,
        geometry,
        position,
        q,
        points[:, SEGMENTS],
        points[:, 4],
        frames.foot_orientations_xyzw(q, actuators),
        forces,
        path,
        trail,
    )


SCENES = [  # (path points, trail points, feet touching)
    (None, None, (False, False, False, False)),
    (0, 0, (True, True, True, True)),
    (1, 1, (True, False, True, False)),
    (2, 2, (False, True, False, True)),
    (7, 1000, (True, True, True, False)),
    (3, 333, (False, False, False, True)),
    (None, 5, (True, False, False, False)),
    (40, None, (False, True, True, True)),
]


@pytest.mark.parametrize("case", range(len(SCENES)))
def test_cdr_is_mcap_ros2s_encoding_and_rclpy_reads_it_as_the_message(
    case, frames, geometry, mcap_encoder
):
    path_points, trail_points, touching = SCENES[case]
    args = _random_scene(frames, geometry, 100 + case, path_points, trail_points, touching)
    message, data = scene_markers(*args), scene_markers_cdr(*args)
    assert data[:4] == b"\x00\x01\x00\x00"
    assert data == mcap_encoder(_as_dict(message))
    assert deserialize_message(data, MarkerArray) == message
    namespaces = [m.ns for m in message.markers]
    assert ("path" in namespaces) == (path_points is not None and path_points >= 2)
    assert ("trail" in namespaces) == (trail_points is not None and trail_points >= 2)
    arrows = [m for m in message.markers if m.ns == "ground_force"]
    assert [m.action for m in arrows] == [Marker.ADD if t else Marker.DELETE for t in touching]
    assert [len(m.points) for m in arrows] == [2 if t else 0 for t in touching]


def test_cdr_alignment_after_strings_of_every_length(mcap_encoder):
    """Markers whose namespaces are 0 to 8 characters long (the pad before the pose's doubles
    takes every value), with 0, 1 and 3 points, through the same two encoders."""
    rng = np.random.default_rng(9)
    markers = [
        SceneMarker(
            "abcdefgh"[:k],
            int(rng.integers(-(2**31), 2**31)),
            Marker.LINE_STRIP,
            action=Marker.ADD,
            position=rng.normal(size=3),
            orientation_xyzw=rng.normal(size=4),
            scale=rng.normal(size=3),
            color=rng.uniform(size=4),
            points=None if k % 3 == 0 else rng.normal(size=(k % 3 * 2 - 1, 3)),
        )
        for k in range(9)
    ]
    data = markers_cdr(1_234_567_891, markers)
    message = markers_message(1_234_567_891, markers)
    assert data == mcap_encoder(_as_dict(message))
    assert deserialize_message(data, MarkerArray) == message
    assert [len(m.ns) for m in message.markers] == list(range(9))
