"""/tf in a real recording (pliobot_control.lab.visual_channels), decoded with mcap_ros2.

A short closed-loop run of the in-process graph, recorded by the recorder node, gets its visual
channels; then every tick's base transform must equal that tick's /pliobot/odom pose, and every
foot, composed through the decoded /tf and /tf_static with this test's own quaternion algebra,
must stand at the height the simulator itself recorded on /pliobot/foot_contacts. The run uses the
rigid legs, whose soles sit exactly on the kinematics (the compliant legs' soles rise by F / k on
their springs, docs/model.md section 4.1), so the two agree to rounding: 1e-12 m.
"""

from __future__ import annotations

import numpy as np
import pytest
from mcap.reader import make_reader

from pliobot_control.lab import graph
from pliobot_control.lab.visual_channels import VISUAL_TOPICS, add_visual_channels
from pliobot_msgs_py import contract
from pliobot_msgs_py.mcap_io import message_counts, read_ros2_messages
from pliobot_msgs_py.names import BASE_FRAME, FOOT_NAMES, WORLD_FRAME
from pliobot_msgs_py.ros.scene import ROBOT_DESCRIPTION_TOPIC, SCENE_TOPIC
from pliobot_msgs_py.ros.tf_message import TF_STATIC_TOPIC, TF_TOPIC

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


def _rotate(q, v):
    x, y, z, w = q
    u = np.array([x, y, z])
    v = np.asarray(v, dtype=float)
    return v + 2.0 * np.cross(u, np.cross(u, v) + w * v)


def _compose(a, b):
    (ta, qa), (tb, qb) = a, b
    x1, y1, z1, w1 = qa
    x2, y2, z2, w2 = qb
    q = (w1 * x2 + x1 * w2 + y1 * z2 - z1 * y2, w1 * y2 - x1 * z2 + y1 * w2 + z1 * x2,
         w1 * z2 + x1 * y2 - y1 * x2 + z1 * w2, w1 * w2 - x1 * x2 - y1 * y2 - z1 * z2)
    return np.asarray(ta) + _rotate(qa, tb), q


def _world(tree: dict, frame: str):
    if frame == WORLD_FRAME:
        return np.zeros(3), (0.0, 0.0, 0.0, 1.0)
    parent, tr = tree[frame]
    own = ((tr.translation.x, tr.translation.y, tr.translation.z),
           (tr.rotation.x, tr.rotation.y, tr.rotation.z, tr.rotation.w))
    return _compose(_world(tree, parent), own)


@pytest.fixture(scope="module")
def recording(tmp_path_factory):
    folder = tmp_path_factory.mktemp("visual")
    scenario_path = folder / "straight-trot-rigid.yaml"
    scenario_path.write_text(SCENARIO)
    record = folder / "run.mcap"
    summary, _ = graph.run_in_process(graph.load(str(scenario_path)), record=str(record), progress=None)
    assert summary.completed, summary.reason
    before = message_counts(record)
    counts = add_visual_channels(record)
    return record, summary, before, counts


def test_every_recorded_message_is_kept_and_the_visual_channels_added(recording):
    record, _, before, counts = recording
    after = message_counts(record)
    assert {t: after[t] for t in before} == before
    assert counts[TF_TOPIC] == before[contract.ODOM.name] == before[contract.ACTUATOR_STATES.name]
    assert counts[TF_STATIC_TOPIC] == counts[ROBOT_DESCRIPTION_TOPIC] == 1 and counts[SCENE_TOPIC] >= 1
    with open(record, "rb") as stream:
        channels = make_reader(stream).get_summary().channels.values()
    for channel in channels:
        if channel.topic in VISUAL_TOPICS:
            assert channel.metadata["offered_qos_profiles"] and channel.metadata["topic_type_hash"]
    with pytest.raises(ValueError, match="already has"):
        add_visual_channels(record)


def test_base_transform_is_odom_and_feet_stand_where_the_simulator_recorded_them(recording):
    record, summary, _, _ = recording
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
    assert len(tf) == len(odom) == summary.ticks + 1          # tick 0 and every stepped tick
    worst = 0.0
    for stamp, message in tf.items():
        base = message.transforms[0]
        assert (base.header.frame_id, base.child_frame_id) == (WORLD_FRAME, BASE_FRAME)
        assert base.header.stamp.sec * 1_000_000_000 + base.header.stamp.nanosec == stamp
        p = odom[stamp]
        b = base.transform
        assert (b.translation.x, b.translation.y, b.translation.z) == (p.position.x, p.position.y, p.position.z)
        assert (b.rotation.x, b.rotation.y, b.rotation.z, b.rotation.w) == (
            p.orientation.x, p.orientation.y, p.orientation.z, p.orientation.w)
        tree = dict(static)
        tree.update({t.child_frame_id: (t.header.frame_id, t.transform) for t in message.transforms})
        heights = [_world(tree, foot)[0][2] for foot in FOOT_NAMES]
        worst = max(worst, float(np.max(np.abs(np.array(heights) - np.array(feet[stamp])))))
    print(f"{len(tf)} ticks; largest foot height difference against /pliobot/foot_contacts: {worst:.3g} m")
    assert worst < TOL_M
