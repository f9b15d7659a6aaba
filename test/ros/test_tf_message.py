"""/tf as tf2_msgs/msg/TFMessage (pliobot_msgs_py.ros.tf_message), written into an MCAP recording
and read back with mcap_ros2's decoder, the reader Foxglove's format follows.

The recording holds what a run's would: /pliobot/odom serialised by rclpy, /tf and /tf_static
from pliobot_sim.model.frames. The decoded base transform must be odom's pose exactly (both carry
the same doubles), and each foot, composed through the decoded tree with this test's own
quaternion algebra, must sit where the closed-form kinematics put it: to 1e-12 m (rounding along
two paths on millimetre lengths).
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from mcap.writer import Writer
from nav_msgs.msg import Odometry
from quaternion_oracle import compose, rotate
from rclpy.serialization import serialize_message

from pliobot_msgs_py.mcap_io import read_ros2_messages
from pliobot_msgs_py.names import BASE_FRAME, FOOT_NAMES, WORLD_FRAME
from pliobot_msgs_py.ros import tf_message as tfm
from pliobot_msgs_py.schemas import ros2msg_schema
from pliobot_sim.config import SimConfig
from pliobot_sim.description import robot_frames
from pliobot_sim.model.body import leg_to_body

TOL_M = 1e-12


def _poses_in_world(transforms: dict) -> dict:
    """{frame: (translation, quaternion) in world} from {child: (parent, translation,
    quaternion)}."""
    out = {WORLD_FRAME: (np.zeros(3), (0.0, 0.0, 0.0, 1.0))}

    def resolve(frame):
        if frame not in out:
            parent, t, q = transforms[frame]
            out[frame] = compose(resolve(parent), (t, q))
        return out[frame]

    for frame in transforms:
        resolve(frame)
    return out


def _odometry(stamp_ns, position, orientation) -> Odometry:
    msg = Odometry()
    msg.header.stamp.sec, msg.header.stamp.nanosec = divmod(stamp_ns, 1_000_000_000)
    msg.header.frame_id, msg.child_frame_id = WORLD_FRAME, BASE_FRAME
    p = msg.pose.pose
    p.position.x, p.position.y, p.position.z = position
    p.orientation.x, p.orientation.y, p.orientation.z, p.orientation.w = orientation
    return msg


@pytest.fixture(scope="module")
def frames():
    return robot_frames(SimConfig.from_config())


@pytest.fixture(scope="module")
def recording(tmp_path_factory, frames):
    """Three ticks of odom, /tf and the actuator states, and /tf_static once."""
    rng = np.random.default_rng(3)
    stroke = frames.kinematics.stroke_limit_m
    path = tmp_path_factory.mktemp("tf") / "tf.mcap"
    ticks = []
    with open(path, "wb") as stream:
        writer = Writer(stream)
        writer.start(profile="ros2", library="test")
        tf_schema = writer.register_schema(
            name=tfm.TF_MESSAGE_TYPE, encoding="ros2msg", data=tfm.TF_MESSAGE_SCHEMA.encode()
        )
        odom_schema = writer.register_schema(
            name="nav_msgs/msg/Odometry",
            encoding="ros2msg",
            data=ros2msg_schema("nav_msgs/msg/Odometry").encode(),
        )
        channels = {
            topic: writer.register_channel(topic=topic, message_encoding="cdr", schema_id=schema)
            for topic, schema in (
                (tfm.TF_TOPIC, tf_schema),
                (tfm.TF_STATIC_TOPIC, tf_schema),
                ("/pliobot/odom", odom_schema),
            )
        }
        writer.add_message(
            channels[tfm.TF_STATIC_TOPIC],
            log_time=0,
            publish_time=0,
            data=tfm.tf_message_cdr(frames.static_transforms(), 0),
        )
        for k in range(3):
            stamp_ns = 1_000_000 * (k + 1) + 7
            yaw = rng.uniform(-math.pi, math.pi)
            tilt = rng.normal(scale=0.05, size=3)
            q = np.array([tilt[0], tilt[1], math.sin(yaw / 2), math.cos(yaw / 2)])
            q /= np.linalg.norm(q)
            position = rng.normal(scale=0.1, size=3)
            actuators = rng.uniform(-stroke, stroke, size=8)
            ticks.append((stamp_ns, position, q, actuators))
            writer.add_message(
                channels["/pliobot/odom"],
                log_time=stamp_ns,
                publish_time=stamp_ns,
                data=serialize_message(_odometry(stamp_ns, position.tolist(), q.tolist())),
            )
            writer.add_message(
                channels[tfm.TF_TOPIC],
                log_time=stamp_ns,
                publish_time=stamp_ns,
                data=tfm.tf_message_cdr(frames.transforms(position, q, actuators), stamp_ns),
            )
        writer.finish()
    return path, ticks


def test_schema_is_tfmessage_with_its_dependencies():
    text = tfm.TF_MESSAGE_SCHEMA
    assert text.startswith("geometry_msgs/TransformStamped[] transforms\n")
    for dep in (
        "geometry_msgs/msg/TransformStamped",
        "std_msgs/msg/Header",
        "geometry_msgs/msg/Transform",
        "geometry_msgs/msg/Vector3",
        "geometry_msgs/msg/Quaternion",
    ):
        assert f"MSG: {dep}\n" in text


def test_base_transform_is_the_odometry_pose(recording):
    path, ticks = recording
    odoms = [m for t, _, m in read_ros2_messages(path, ["/pliobot/odom"])]
    tfs = [m for t, _, m in read_ros2_messages(path, [tfm.TF_TOPIC])]
    assert len(odoms) == len(tfs) == len(ticks)
    for odom, tf, (stamp_ns, _, _, _) in zip(odoms, tfs, ticks):
        base = [t for t in tf.transforms if t.child_frame_id == BASE_FRAME]
        assert len(base) == 1 and base[0].header.frame_id == odom.header.frame_id == WORLD_FRAME
        b, p = base[0].transform, odom.pose.pose
        assert (b.translation.x, b.translation.y, b.translation.z) == (
            p.position.x,
            p.position.y,
            p.position.z,
        )
        assert (b.rotation.x, b.rotation.y, b.rotation.z, b.rotation.w) == (
            p.orientation.x,
            p.orientation.y,
            p.orientation.z,
            p.orientation.w,
        )
        for t in tf.transforms:  # one stamp for the whole tree, the odometry's
            assert (t.header.stamp.sec, t.header.stamp.nanosec) == (
                odom.header.stamp.sec,
                odom.header.stamp.nanosec,
            )
            assert t.header.stamp.sec * 1_000_000_000 + t.header.stamp.nanosec == stamp_ns


def test_feet_through_the_decoded_tree_are_the_kinematics(recording, frames):
    path, ticks = recording
    static = {
        t.child_frame_id: (t.header.frame_id, t.transform)
        for _, _, m in read_ros2_messages(path, [tfm.TF_STATIC_TOPIC])
        for t in m.transforms
    }
    tfs = [m for _, _, m in read_ros2_messages(path, [tfm.TF_TOPIC])]
    kin = frames.kinematics
    worst = 0.0
    for tf, (_, position, q, actuators) in zip(tfs, ticks):
        tree = dict(static)
        tree.update({t.child_frame_id: (t.header.frame_id, t.transform) for t in tf.transforms})
        assert len(tree) == 41  # 33 moving + 8 fixed frames below world
        poses = _poses_in_world(
            {
                child: (
                    parent,
                    (tr.translation.x, tr.translation.y, tr.translation.z),
                    (tr.rotation.x, tr.rotation.y, tr.rotation.z, tr.rotation.w),
                )
                for child, (parent, tr) in tree.items()
            }
        )
        for leg, foot in enumerate(FOOT_NAMES, start=1):
            d = kin.foot_from_actuators(actuators[2 * leg - 2], actuators[2 * leg - 1])
            expected = position + rotate(q, frames.mounts_m[leg - 1] + leg_to_body(d))
            worst = max(worst, float(np.max(np.abs(poses[foot][0] - expected))))
    print(f"largest foot difference through the decoded /tf: {worst:.3g} m")
    assert worst < TOL_M


@pytest.mark.parametrize(
    "names",
    [
        ("", ""),
        ("a", "bb"),
        ("world", "base_link"),
        ("abc", "defgh"),
        ("leg1_lower_leg", "leg1_foot"),
        ("é", "x" * 13),
    ],
)
def test_packed_bytes_are_the_libraries_encoding(frames, names):
    """Frame names of every length mod 8 shift the alignment of what follows them."""
    rng = np.random.default_rng(len(names[0]) * 5 + len(names[1]))
    Transform = type(frames.static_transforms()[0])
    for _ in range(10):
        q = rng.normal(size=4)
        items = [
            Transform(names[0], names[1], tuple(rng.normal(size=3)), tuple(q / np.linalg.norm(q)))
            for _ in range(int(rng.integers(0, 4)))
        ]
        items += list(frames.transforms(rng.normal(size=3), (0.0, 0.0, 0.0, 1.0), np.zeros(8))[:3])
        stamp_ns = int(rng.integers(0, 2**31)) * 1_000_000_000 + int(rng.integers(0, 10**9))
        assert tfm.tf_message_cdr(items, stamp_ns) == tfm.tf_message_cdr_reference(items, stamp_ns)


def test_bad_transform_is_refused_naming_it(frames):
    good = frames.static_transforms()[0]
    bad = type(good)(good.parent, good.child, good.translation, (0.0, 0.0, 0.0, 2.0))
    with pytest.raises(
        ValueError, match="base_link -> leg1_mount: rotation .* not a unit quaternion"
    ):
        tfm.tf_message_cdr([bad], 0)
    nan = type(good)(good.parent, good.child, (math.nan, 0.0, 0.0), good.rotation_xyzw)
    with pytest.raises(ValueError, match="base_link -> leg1_mount: .* finite"):
        tfm.tf_message_cdr([nan], 0)
    with pytest.raises(ValueError, match="not a unit quaternion"):
        tfm.tf_message_cdr_reference([bad], 0)


def _random_ticks(frames, rng, n):
    """n ticks of /tf's numbers (world -> base_link, then the 32 moving leg transforms)."""
    q = rng.normal(size=(n, 4))
    base = np.concatenate([rng.normal(size=(n, 3)), q / np.linalg.norm(q, axis=1)[:, None]], axis=1)
    actuators = rng.uniform(-1, 1, size=(n, 8)) * frames.kinematics.stroke_limit_m
    return np.concatenate(
        [base[:, None], frames.leg_transform_values(actuators)], axis=1
    ), actuators


@pytest.mark.parametrize("names", [("", ""), ("a", "bb"), ("abc", "defgh"), ("é", "x" * 13)])
def test_many_ticks_packed_at_once_are_each_ticks_own_message(frames, names):
    """tf_messages_cdr (a recording's /tf, a batch of ticks in a few array operations) against
    tf_message_cdr tick by tick, byte for byte; the extra first transform's names shift the
    alignment of everything after it (every length mod 8 among the cases)."""
    rng = np.random.default_rng(len(names[0]) * 7 + len(names[1]))
    values, _ = _random_ticks(frames, rng, 40)
    values = np.concatenate([values[:, :1], values], axis=1)  # one more, named `names`
    all_names = (names, (WORLD_FRAME, BASE_FRAME)) + frames.moving_frame_names
    stamps = rng.integers(-(2**31), 2**31, size=40) * 1_000_000_000 + rng.integers(
        0, 10**9, size=40
    )
    Transform = type(frames.static_transforms()[0])
    many = tfm.tf_messages_cdr(all_names, values, stamps)
    assert len(many) == len(stamps)
    for data, tick, stamp_ns in zip(many, values.tolist(), stamps.tolist()):
        items = [
            Transform(parent, child, tuple(v[:3]), tuple(v[3:]))
            for (parent, child), v in zip(all_names, tick)
        ]
        assert data == tfm.tf_message_cdr(items, stamp_ns)
    assert tfm.tf_messages_cdr(all_names, values[:0], stamps[:0]) == []


def test_leg_transform_values_are_leg_transforms(frames):
    """RobotFrames.leg_transform_values, the batch's numbers, are leg_transforms' tick by tick
    (the same arithmetic: bit for bit), in moving_frame_names' order."""
    rng = np.random.default_rng(11)
    _, actuators = _random_ticks(frames, rng, 30)
    values = frames.leg_transform_values(actuators)
    for tick, a in zip(values.tolist(), actuators):
        one = frames.leg_transforms(a)
        assert [(t.parent, t.child) for t in one] == list(frames.moving_frame_names)
        assert [list(t.translation + t.rotation_xyzw) for t in one] == tick
    with pytest.raises(ValueError, match=r"shape \(N, 8\)"):
        frames.leg_transform_values(actuators[:, :7])


def test_many_ticks_refuse_a_bad_transform_naming_it(frames):
    """One bad number anywhere in the batch refuses the whole batch, naming the transform as
    tf_message_cdr would; so do a wrong shape and a stamp outside int32 seconds."""
    rng = np.random.default_rng(12)
    values, _ = _random_ticks(frames, rng, 20)
    names = ((WORLD_FRAME, BASE_FRAME),) + frames.moving_frame_names
    stamps = np.arange(20) * 1_000_000
    nan = values.copy()
    nan[13, 7, 1] = math.nan
    parent, child = names[7]
    with pytest.raises(ValueError, match=f"transform {parent} -> {child}: .* finite"):
        tfm.tf_messages_cdr(names, nan, stamps)
    long = values.copy()
    long[4, 0, 3:] *= 1.01
    with pytest.raises(ValueError, match="world -> base_link: rotation .* not a unit quaternion"):
        tfm.tf_messages_cdr(names, long, stamps)
    with pytest.raises(ValueError, match=r"values must have shape \(N, 33, 7\)"):
        tfm.tf_messages_cdr(names, values[:, 1:], stamps)
    with pytest.raises(ValueError, match="stamps_ns must be within"):
        tfm.tf_messages_cdr(names, values, stamps + 2**31 * 1_000_000_000)
