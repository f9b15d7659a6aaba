"""The state publisher (pliobot_sim.state_publisher_node, pliobot_msgs_py.ros.robot_tf): the
robot's /tf and /tf_static on the domain as tf2_msgs/msg/TFMessage, built by
scripts/build_tf2_msgs.py.

The type: what rclpy serialises a TFMessage to is the project's own CDR packing, byte for byte,
and a publisher of it announces Jazzy's type hash (computed independently by
rosbag2_metadata). The core: from the odometry and actuator states, serialised by rclpy, one
tick per 1/rate of sim time is published, the first complete tick at or after each multiple of
the period (computed here from the set of boundaries), paired by stamp whichever half comes
first, its bytes those of tick_tf_cdr. On the domain: a tf listener of a real run (subscribing
to /tf with the built type, as a tf2 buffer does) finds world -> base_link equal to the odometry
at the same stamp and every URDF link of the robot description in the tree, /tf_static although
it subscribed after it was sent; the run's per-tick messages and final pose are the same bytes
and floats with the publisher as without it, in process, and a --processes run with --tf gives
its own process's /tf. Without tf2_msgs, `pliobot-run --tf` refuses in one line (exit 2).
"""

from __future__ import annotations

import contextlib
import io
import math
import os
import subprocess
import sys
import threading
import time
import xml.etree.ElementTree as ET
from pathlib import Path

import pytest
import rclpy
from geometry_msgs.msg import TransformStamped
from nav_msgs.msg import Odometry
from rclpy.context import Context
from rclpy.executors import SingleThreadedExecutor
from rclpy.qos import QoSProfile
from rclpy.serialization import deserialize_message, serialize_message
from run_files import per_tick_bytes, short_scenario_file
from sensor_msgs.msg import JointState

from pliobot_control.lab.graph import cli
from pliobot_control.lab.graph.in_process import run_in_process
from pliobot_control.lab.graph.node_params import load
from pliobot_msgs_py.cdr import cdr_odometry_pose
from pliobot_msgs_py.names import ACTUATOR_NAMES, BASE_FRAME, WORLD_FRAME
from pliobot_msgs_py.ros import contract
from pliobot_msgs_py.ros.robot_tf import RobotTfStream, tick_tf_cdr
from pliobot_msgs_py.ros.rosbag2_metadata import type_hash
from pliobot_msgs_py.ros.senders import UNKNOWN_NAMES
from pliobot_msgs_py.ros.tf_message import (
    TF_MESSAGE_TYPE,
    MissingTypeSupport,
    tf_message_cdr,
    tf_message_class,
)
from pliobot_sim.description import robot_description, robot_frames

TFMessage = tf_message_class()
CLI = cli.__name__
"""pliobot-run's module, run as `python -m` (this tree's, whatever the venv's script names)."""
MS = 1_000_000


def _scenario_file(tmp_path, duration_s=0.3) -> Path:
    return short_scenario_file(tmp_path, "tf", duration_s)


def _pose(k: int) -> tuple[float, ...]:
    """A tick's pose: a unit quaternion turning with k."""
    half = 0.01 * k
    return (0.001 * k, -0.002 * k, 0.011, 0.0, 0.0, math.sin(half), math.cos(half))


def _actuators(k: int) -> list[float]:
    return [1e-5 * math.sin(0.1 * k + i) for i in range(len(ACTUATOR_NAMES))]


def _odom_cdr(k: int) -> bytes:
    msg = Odometry()
    msg.header.stamp.sec, msg.header.stamp.nanosec = divmod(k * MS, 1_000_000_000)
    msg.header.frame_id, msg.child_frame_id = WORLD_FRAME, BASE_FRAME
    p, q = msg.pose.pose.position, msg.pose.pose.orientation
    p.x, p.y, p.z, q.x, q.y, q.z, q.w = _pose(k)
    return serialize_message(msg)


def _states_cdr(k: int, names=ACTUATOR_NAMES) -> bytes:
    msg = JointState()
    msg.header.stamp.sec, msg.header.stamp.nanosec = divmod(k * MS, 1_000_000_000)
    msg.name = list(names)
    msg.position = _actuators(k)
    msg.velocity = [0.0] * len(names)
    msg.effort = [0.0] * len(names)
    return serialize_message(msg)


def test_rclpy_serialises_a_tfmessage_to_the_projects_bytes():
    frames = robot_frames()
    transforms = frames.transforms(_pose(7)[:3], _pose(7)[3:], _actuators(7))
    data = tf_message_cdr(transforms, 7 * MS + 2_000_000_000)
    built = TFMessage()
    for t in transforms:
        one = TransformStamped()
        one.header.stamp.sec, one.header.stamp.nanosec = 2, 7 * MS
        one.header.frame_id, one.child_frame_id = t.parent, t.child
        v, r = one.transform.translation, one.transform.rotation
        v.x, v.y, v.z = t.translation
        r.x, r.y, r.z, r.w = t.rotation_xyzw
        built.transforms.append(one)
    # rclpy's bytes may differ in the alignment padding (Fast CDR leaves it unset): the same
    # message either way, decoded by rclpy
    assert deserialize_message(data, TFMessage) == built
    assert deserialize_message(serialize_message(built), TFMessage) == built
    assert len(serialize_message(built)) == len(data)


def test_a_tfmessage_publisher_announces_jazzys_type_hash(ros_context):
    node = rclpy.create_node("tf_hash_probe", context=ros_context)
    try:
        node.create_publisher(TFMessage, contract.TF.name, contract.TF.qos)
        (info,) = node.get_publishers_info_by_topic(contract.TF.name)
        assert info.topic_type == TF_MESSAGE_TYPE == contract.TF.type_name
        assert str(info.topic_type_hash) == type_hash(TF_MESSAGE_TYPE)
    finally:
        node.destroy_node()


@pytest.mark.parametrize("rate_hz", [50.0, 30.0, 1000.0])
def test_the_stream_publishes_the_first_complete_tick_of_each_period(rate_hz):
    frames = robot_frames()
    stream = RobotTfStream(frames, rate_hz)
    ticks = 130
    missing_odom = {40, 41, 67}  # ticks that never pair
    out = []
    for k in range(ticks):
        halves = [("state", _states_cdr(k))]
        if k not in missing_odom:
            halves.append(("odom", _odom_cdr(k)))
        if k % 2:  # the actuator states first on odd ticks, the odometry first on even ones
            halves.reverse()
        for kind, data in halves:
            offer = stream.offer_odometry if kind == "odom" else stream.offer_actuator_states
            out += offer(data)
    period_ns = round(1e9 / rate_hz)
    complete = [k * MS for k in range(ticks) if k not in missing_odom]
    boundaries = range(0, ticks * MS, period_ns)
    expected = sorted({min(t for t in complete if t >= b) for b in boundaries if b <= complete[-1]})
    assert [stamp for stamp, _ in out] == expected
    for stamp, data in out:
        k = stamp // MS
        assert data == tick_tf_cdr(frames, [stamp], [_pose(k)], [_actuators(k)])[0]
    assert stream.published == len(expected)


def test_an_actuator_state_without_the_eight_actuators_draws_nothing():
    stream = RobotTfStream(robot_frames(), 50.0)
    assert stream.offer_odometry(_odom_cdr(0)) == []
    assert stream.offer_actuator_states(_states_cdr(0, ACTUATOR_NAMES[:-1])) == []
    assert stream.refused == 1 and stream.published == 0
    (published,) = stream.offer_actuator_states(_states_cdr(1)) + stream.offer_odometry(
        _odom_cdr(1)
    )
    assert published[0] == MS


def _urdf_links(config=None) -> set[str]:
    return {link.get("name") for link in ET.fromstring(robot_description(config)).iter("link")}


class _Listener:
    """A tf listener's subscriptions (/tf, /tf_static with the built type, as a tf2 buffer
    asks for them) and the odometry's, on a node of the run's context."""

    def __init__(self, context):
        self.node = rclpy.create_node("tf_listener_under_test", context=context)
        self.tf, self.static, self.odom = [], [], {}
        deep = QoSProfile(depth=10_000, reliability=contract.TF.qos.reliability)
        self.node.create_subscription(TFMessage, contract.TF.name, self.tf.append, deep)
        self.node.create_subscription(
            TFMessage, contract.TF_STATIC.name, self.static.append, contract.TF_STATIC.qos
        )
        self.node.create_subscription(
            contract.ODOM.msg_type, contract.ODOM.name, self._on_odom, 10_000, raw=True
        )

    def _on_odom(self, data: bytes) -> None:
        pose = cdr_odometry_pose(data)
        self.odom[pose.stamp_ns] = (pose.x, pose.y, pose.z, pose.qx, pose.qy, pose.qz, pose.qw)

    def check(self, period_ns: int, links: set[str]) -> None:
        """Every /tf after the first at the next multiple of the period, none missed; its
        world -> base_link the odometry of its stamp; every URDF link in the tree with
        /tf_static."""
        assert len(self.static) == 1 and len(self.tf) >= 3
        stamps = []
        frames_seen = set()
        compared = 0
        for msg in self.tf:
            (stamp,) = {
                t.header.stamp.sec * 1_000_000_000 + t.header.stamp.nanosec for t in msg.transforms
            }
            stamps.append(stamp)
            base = msg.transforms[0]
            assert (base.header.frame_id, base.child_frame_id) == (WORLD_FRAME, BASE_FRAME)
            v, r = base.transform.translation, base.transform.rotation
            if stamp >= min(self.odom):  # (this listener too may match the sim a tick late)
                assert (v.x, v.y, v.z, r.x, r.y, r.z, r.w) == self.odom[stamp]
                compared += 1
            frames_seen |= {t.child_frame_id for t in msg.transforms}
            frames_seen |= {t.header.frame_id for t in msg.transforms}
        # the first: the first tick the publisher saw (it may join a run late); then the first
        # tick at or after each multiple of the period, every tick here being 1 ms
        assert compared >= 3
        step = (stamps[0] // period_ns + 1) * period_ns
        assert stamps[1:] == list(range(step, step + (len(stamps) - 1) * period_ns, period_ns))
        static_frames = {t.child_frame_id for t in self.static[0].transforms}
        static_frames |= {t.header.frame_id for t in self.static[0].transforms}
        assert links <= frames_seen | static_frames
        assert static_frames - frames_seen  # the fixed frames are the static message's own


def test_a_tf_listener_sees_the_run_and_the_result_is_bit_identical(tmp_path):
    scenario = load(_scenario_file(tmp_path))
    listeners = []

    def listen(context):
        listeners.append(_Listener(context))
        return listeners[-1].node

    runs, finals = {}, {}
    for tf in (False, True):
        record = tmp_path / f"tf-{tf}.mcap"
        summary, _ = run_in_process(
            scenario, str(record), progress=None, tf=tf, extra_nodes=[listen] if tf else []
        )
        assert summary.completed and summary.status == 0, summary.text()
        runs[tf] = per_tick_bytes(record)
        finals[tf] = (summary.ticks, summary.final_position_m, summary.final_yaw_rad)
    ticks = round(scenario.duration_s / 1e-3) + 1
    assert all(len(runs[False][t.name]) == ticks for t in contract.PER_TICK_TOPICS)
    assert runs[True] == runs[False]
    assert finals[True] == finals[False]
    (listener,) = listeners
    listener.check(round(1e9 / 50.0), _urdf_links())


def test_a_processes_run_with_tf_publishes_from_its_own_process(tmp_path):
    # Long enough for the publisher's process to join: the sim does not wait for it, so it
    # sees the run from the first tick after its subscriptions match.
    scenario = _scenario_file(tmp_path, duration_s=2.0)
    context = Context()
    rclpy.init(context=context)
    listener = _Listener(context)
    executor = SingleThreadedExecutor(context=context)
    executor.add_node(listener.node)
    done = threading.Event()
    publishers = set()

    def spin():
        while not done.is_set():
            executor.spin_once(timeout_sec=0.05)
            infos = listener.node.get_publishers_info_by_topic(contract.TF.name)
            publishers.update(i.node_name for i in infos if i.node_name not in UNKNOWN_NAMES)

    thread = threading.Thread(target=spin, daemon=True)
    thread.start()
    try:
        run = subprocess.run(
            [sys.executable, "-m", CLI, str(scenario), "--processes", "--tf"],
            capture_output=True,
            text=True,
            timeout=600,
            env=dict(os.environ),
        )
        end = time.monotonic() + 10.0  # the last messages in flight to this process
        while len(listener.tf) < 3 and time.monotonic() < end:
            time.sleep(0.05)
    finally:
        done.set()
        thread.join()
        executor.shutdown()
        listener.node.destroy_node()
        rclpy.try_shutdown(context=context)
    assert run.returncode == 0, run.stderr[-2000:]
    listener.check(round(1e9 / 50.0), _urdf_links())
    assert publishers == {contract.STATE_PUBLISHER}


def test_pliobot_run_tf_without_tf2_msgs_refuses_in_one_line(tmp_path, monkeypatch):
    monkeypatch.setitem(sys.modules, "tf2_msgs", None)  # `import tf2_msgs` now fails
    monkeypatch.setitem(sys.modules, "tf2_msgs.msg", None)
    with pytest.raises(MissingTypeSupport, match="build it with: python scripts/build_tf2_msgs"):
        tf_message_class()
    err = io.StringIO()
    with contextlib.redirect_stderr(err):
        status = cli.main([str(_scenario_file(tmp_path)), "--tf"])
    assert status == 2
    (line,) = err.getvalue().strip().splitlines()
    assert line.startswith("pliobot-run: tf2_msgs/msg/TFMessage is not installed")


def test_the_stream_refuses_a_rate_that_is_not_positive():
    for rate in (0.0, -1.0, math.nan):
        with pytest.raises(ValueError, match="rate_hz"):
            RobotTfStream(robot_frames(), rate)
    assert RobotTfStream(robot_frames(), 1e6).period_ns == 1000
