"""`pliobot-record` as its own process: stopped by SIGINT or SIGTERM it still finishes a valid
MCAP holding every message that reached it (docs/design.md 6)."""

from __future__ import annotations

import signal
import subprocess
import time

import pytest
import rclpy
from rclpy.duration import Duration
from recorder_process import start_recorder

from pliobot_msgs_py.mcap_io import read_ros2_messages
from pliobot_msgs_py.ros import contract

COUNT = 500


@pytest.mark.parametrize("sig", [signal.SIGINT, signal.SIGTERM])
def test_recorder_finishes_its_file_on_a_signal_with_every_message(tmp_path, ros_context, sig):
    out = tmp_path / "signal.mcap"
    child = start_recorder(tmp_path, out, stderr=subprocess.PIPE, text=True)
    node = rclpy.create_node(contract.GRAPH_NODES["sim"], context=ros_context)  # the graph's own
    pub = node.create_publisher(contract.YAW.msg_type, contract.YAW.name, contract.YAW.qos)
    try:
        deadline = time.monotonic() + 30.0
        while pub.get_subscription_count() < 1 and time.monotonic() < deadline:
            time.sleep(0.02)  # discovery of a separate process; polled, bounded
        assert pub.get_subscription_count() >= 1, "the recorder never subscribed"
        depth = contract.YAW.qos.depth  # a keep-last writer holds this many unacknowledged
        for start in range(0, COUNT, depth):
            for k in range(start, min(start + depth, COUNT)):
                pub.publish(contract.YAW.msg_type(data=float(k)))
            # Every sample acknowledged by the recorder's reader: it has reached the process.
            assert pub.wait_for_all_acked(Duration(seconds=10))
        child.send_signal(sig)
        _, err = child.communicate(timeout=30)
    finally:
        if child.poll() is None:
            child.kill()
        node.destroy_node()
    assert child.returncode == 0, err
    values = [m.data for _, _, m in read_ros2_messages(out, [contract.YAW.name])]
    assert values == [float(k) for k in range(COUNT)], err
    # and its own input summary on /diagnostics, its last word (nothing foreign came)
    summaries = [m.status[0] for _, _, m in read_ros2_messages(out, [contract.DIAGNOSTICS.name])]
    assert [(s.name, s.message) for s in summaries] == [("pliobot_recorder", "input summary")]
    assert {kv.key: kv.value for kv in summaries[0].values}["foreign"] == "0"
    assert f"wrote {out} ({COUNT + 1} messages)" in err


def test_log_time_is_the_stamp_even_at_tick_0_and_the_latest_clock_for_unstamped(
    tmp_path, ros_context
):
    """The sim's tick-0 state (stamp 0) may reach the recorder after the /clock of tick 1: it
    is still logged at 0 (it was logged at 1 ms once). An unstamped Float64 is logged at the
    latest sim time seen."""
    from builtin_interfaces.msg import Time
    from rclpy.serialization import serialize_message

    from pliobot_msgs_py.recorder_node import RecorderNode

    out = tmp_path / "stamps.mcap"
    node = RecorderNode(
        context=ros_context,
        parameter_overrides=[rclpy.parameter.Parameter("node.output_path", value=str(out))],
    )
    clock = contract.CLOCK.msg_type(clock=Time(sec=0, nanosec=1_000_000))
    odom = contract.ODOM.msg_type()  # header.stamp = 0: tick 0
    for topic, stamped, msg in (
        (contract.CLOCK, True, clock),
        (contract.ODOM, True, odom),
        (contract.YAW, False, contract.YAW.msg_type(data=0.5)),
    ):
        node._on_message(topic.name, stamped, serialize_message(msg))
    node.destroy_node()
    logged = {topic: t for topic, t, _ in read_ros2_messages(out)}
    assert logged == {
        contract.CLOCK.name: 1_000_000,
        contract.ODOM.name: 0,
        contract.YAW.name: 1_000_000,
    }


def test_recorder_subscribes_to_clock_only_once_its_awaited_readers_have_heard_a_publisher(
    tmp_path, ros_context
):
    """node.await_topics: the recorder's /clock subscription (which the sim counts before tick 0)
    waits until each awaited subscription has matched a publisher from its own side."""
    from rclpy.executors import SingleThreadedExecutor

    from pliobot_msgs_py.params import ParameterError
    from pliobot_msgs_py.recorder_node import RecorderNode

    def recorder(await_topics):
        return RecorderNode(
            context=ros_context,
            parameter_overrides=[
                rclpy.parameter.Parameter("node.output_path", value=str(tmp_path / "a.mcap")),
                rclpy.parameter.Parameter("node.await_topics", value=await_topics),
            ],
        )

    for bad in ("/clock", "/pliobot/odom,/nope"):
        with pytest.raises(ParameterError, match="node.await_topics"):
            recorder(bad)
    node = recorder(f"{contract.ODOM.name}, {contract.YAW.name}")
    executor = SingleThreadedExecutor(context=ros_context)
    executor.add_node(node)
    probe = rclpy.create_node("await_probe", context=ros_context)

    def clock_subscribed():
        return contract.CLOCK.name in node.subscribed

    try:
        for _ in range(20):
            executor.spin_once(timeout_sec=0.01)
        assert not clock_subscribed()  # no publishers yet
        probe.create_publisher(contract.ODOM.msg_type, contract.ODOM.name, contract.ODOM.qos)
        for _ in range(20):
            executor.spin_once(timeout_sec=0.01)
        assert not clock_subscribed()  # /pliobot/yaw still unheard
        probe.create_publisher(contract.YAW.msg_type, contract.YAW.name, contract.YAW.qos)
        deadline = time.monotonic() + 20.0
        while not clock_subscribed() and time.monotonic() < deadline:
            executor.spin_once(timeout_sec=0.01)  # discovery in-process; polled, bounded
        assert clock_subscribed()
    finally:
        executor.shutdown()
        probe.destroy_node()
        node.destroy_node()
