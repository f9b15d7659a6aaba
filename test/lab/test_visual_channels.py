"""What `pliobot-run --record` writes, decoded with mcap_ros2: the sim's /robot_description, /tf,
/tf_static and the scene (pliobot_control.lab.visual_channels, added after the run), rosbag2's
channel metadata and the file's provenance.

A short closed-loop run of the in-process graph, recorded by the recorder node, gets its visual
channels; then every tick's base transform must equal that tick's /pliobot/odom pose, and every
foot, composed through the decoded /tf and /tf_static with this test's own quaternion algebra,
must stand at the height the simulator itself recorded on /pliobot/foot_contacts. The run uses the
rigid legs, whose soles sit exactly on the kinematics (the compliant legs' soles rise by F / k on
their springs, docs/model.md section 4.1), so the two agree to rounding: 1e-12 m.
"""

from __future__ import annotations

import importlib.metadata
import subprocess
from pathlib import Path

import numpy as np
import pytest
import yaml
from mcap.reader import make_reader
from quaternion_oracle import compose

from pliobot_control.lab.graph import cli
from pliobot_control.lab.graph.node_params import load, scenario_sim_config
from pliobot_control.lab.visual_channels import add_visual_channels, tick_tf_cdr
from pliobot_msgs_py.mcap_io import message_counts, read_ros2_messages
from pliobot_msgs_py.names import BASE_FRAME, FOOT_NAMES, WORLD_FRAME
from pliobot_msgs_py.ros import contract
from pliobot_msgs_py.ros.rosbag2_metadata import type_hash
from pliobot_msgs_py.ros.scene import ROBOT_DESCRIPTION_TOPIC, SCENE_TOPIC
from pliobot_msgs_py.ros.tf_message import (
    TF_QOS,
    TF_STATIC_QOS,
    TF_STATIC_TOPIC,
    TF_TOPIC,
    tf_message_cdr,
)
from pliobot_sim.config import SimConfig
from pliobot_sim.description import robot_description, robot_frames

SCENARIO = """\
description: "A short straight trot on the rigid legs, for the visual channels' test"
duration_s: 0.12
gains: straight
controller: {gait: trot, trajectory: quintic, frequency_hz: 40.0, base_step_m: 0.001}
sim:
  sim: {leg_compliance: rigid}
mission:
  mode: yaw_schedule
  yaw_schedule_deg: [[0.0, 0.0]]
"""
TOL_M = 1e-12


def _world(tree: dict, frame: str):
    if frame == WORLD_FRAME:
        return np.zeros(3), (0.0, 0.0, 0.0, 1.0)
    parent, tr = tree[frame]
    own = (
        (tr.translation.x, tr.translation.y, tr.translation.z),
        (tr.rotation.x, tr.rotation.y, tr.rotation.z, tr.rotation.w),
    )
    return compose(_world(tree, parent), own)


@pytest.fixture(scope="module")
def recording(tmp_path_factory):
    """`pliobot-run SCENARIO --record FILE` (graph.cli.main, in process), as a user runs it."""
    folder = tmp_path_factory.mktemp("visual")
    scenario_path = folder / "straight-trot-rigid.yaml"
    scenario_path.write_text(SCENARIO)
    record = folder / "run.mcap"
    assert cli.main([str(scenario_path), "--record", str(record)]) == 0
    counts = message_counts(record)
    ticks = counts[contract.ODOM.name] - 1
    return record, scenario_path, ticks, counts


def test_every_recording_has_the_description_tf_and_scene(recording):
    record, _, ticks, counts = recording
    assert (
        counts[TF_TOPIC]
        == counts[contract.ODOM.name]
        == counts[contract.ACTUATOR_STATES.name]
        == ticks + 1
    )
    assert (
        counts[TF_STATIC_TOPIC] == counts[ROBOT_DESCRIPTION_TOPIC] == 1 and counts[SCENE_TOPIC] >= 1
    )
    ((_, _, urdf),) = read_ros2_messages(record, [ROBOT_DESCRIPTION_TOPIC])
    assert urdf.data == robot_description(scenario_sim_config(load(str(recording[1]))))
    with pytest.raises(ValueError, match="already has"):
        add_visual_channels(record, record.with_name("again.mcap"))


def test_the_recording_is_as_rosbag2_writes_it(recording):
    """The MCAP `ros2` profile's required fields (mcap.dev, format registry, "ros2" profile: header
    profile `ros2`; schema encoding `ros2msg` named pkg/msg/Type; channel message encoding `cdr`
    and metadata `offered_qos_profiles`), each channel's QoS the one its publisher offers, and the
    file's metadata: rosbag2's record and ours (the scenario's YAML, the version, the commit)."""
    record, scenario_path, _, _ = recording
    with open(record, "rb") as stream:
        reader = make_reader(stream)
        header, summary = reader.get_header(), reader.get_summary()
        metadata = {m.name: dict(m.metadata) for m in reader.iter_metadata()}
    assert header.profile == "ros2"
    qos_of = {t.name: t.qos for t in contract.TOPICS}
    qos_of.update(
        {TF_TOPIC: TF_QOS, TF_STATIC_TOPIC: TF_STATIC_QOS, SCENE_TOPIC: contract.TICK_QOS}
    )
    assert {c.topic for c in summary.channels.values()} == set(qos_of)
    for channel in summary.channels.values():
        schema = summary.schemas[channel.schema_id]
        assert channel.message_encoding == "cdr"
        assert schema.encoding == "ros2msg" and len(schema.name.split("/")) == 3 and schema.data
        offered = yaml.safe_load(channel.metadata["offered_qos_profiles"])
        assert len(offered) == 1, channel.topic
        want = qos_of[channel.topic]
        assert (
            offered[0]["history"],
            offered[0]["depth"],
            offered[0]["reliability"],
            offered[0]["durability"],
        ) == (
            want.history.name.lower(),
            want.depth,
            want.reliability.name.lower(),
            want.durability.name.lower(),
        )
        assert channel.metadata["topic_type_hash"] == type_hash(schema.name)
    for latched in (contract.PATH.name, contract.ROBOT_DESCRIPTION.name, TF_STATIC_TOPIC):
        channel = next(c for c in summary.channels.values() if c.topic == latched)
        assert "durability: transient_local" in channel.metadata["offered_qos_profiles"]
    assert metadata["rosbag2"] == {"ROS_DISTRO": "jazzy"}
    ours = metadata["pliobot"]
    assert ours["scenario_yaml"] == scenario_path.read_text() and ours["scenario_file"] == str(
        scenario_path
    )
    assert ours["version"] == importlib.metadata.version("pliobot")
    head = subprocess.run(
        ["git", "rev-parse", "HEAD"], cwd=Path(__file__).parent, capture_output=True, text=True
    ).stdout.strip()
    assert ours["commit"].removesuffix("-dirty") == head


def test_base_transform_is_odom_and_feet_stand_where_the_simulator_recorded_them(recording):
    record, _, ticks, _ = recording
    topics = [contract.ODOM.name, contract.FOOT_CONTACTS.name, TF_TOPIC, TF_STATIC_TOPIC]
    odom, feet, tf = {}, {}, {}
    static = {}
    for topic, log_time, msg in read_ros2_messages(record, topics):
        if topic == TF_STATIC_TOPIC:
            static = {t.child_frame_id: (t.header.frame_id, t.transform) for t in msg.transforms}
        elif topic == TF_TOPIC:
            tf[log_time] = msg
        elif topic == contract.ODOM.name:
            odom[log_time] = msg.pose.pose
        else:
            feet[log_time] = msg.position
    assert len(tf) == len(odom) == ticks + 1  # tick 0 and every stepped tick
    worst = 0.0
    for stamp, message in tf.items():
        base = message.transforms[0]
        assert (base.header.frame_id, base.child_frame_id) == (WORLD_FRAME, BASE_FRAME)
        assert base.header.stamp.sec * 1_000_000_000 + base.header.stamp.nanosec == stamp
        p = odom[stamp]
        b = base.transform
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
        tree = dict(static)
        tree.update(
            {t.child_frame_id: (t.header.frame_id, t.transform) for t in message.transforms}
        )
        heights = [_world(tree, foot)[0][2] for foot in FOOT_NAMES]
        worst = max(worst, float(np.max(np.abs(np.array(heights) - np.array(feet[stamp])))))
    print(
        f"{len(tf)} ticks; largest foot height difference against /pliobot/foot_contacts: "
        f"{worst:.3g} m"
    )
    assert worst < TOL_M


def test_tick_tf_cdr_is_the_per_tick_encoding_byte_for_byte():
    """The vectorised /tf of several ticks (what the recording and the live view send) equals
    encoding each tick's RobotFrames.transforms with tf_message_cdr, for random poses and
    actuator positions within the leg's stroke."""
    frames = robot_frames(SimConfig.from_config())
    rng = np.random.default_rng(11)
    n = 12
    q = rng.normal(size=(n, 4))
    q /= np.linalg.norm(q, axis=1, keepdims=True)
    poses = np.hstack([rng.uniform(-0.1, 0.1, size=(n, 3)), q])
    actuators = rng.uniform(-1e-4, 1e-4, size=(n, 8))
    stamps = sorted(rng.integers(0, 10**12, size=n).tolist())
    batch = tick_tf_cdr(frames, stamps, poses, actuators)
    assert batch == [
        tf_message_cdr(frames.transforms(tuple(p[:3]), tuple(p[3:]), a), stamp)
        for p, a, stamp in zip(poses, actuators, stamps)
    ]
