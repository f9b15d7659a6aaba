"""Sim-time clocks set from stamps (pliobot_msgs_py.ros.sim_time): with use_sim_time a node reads
the stamps it is given, has no /clock reader of rclpy's own, and no other /clock moves it."""

from __future__ import annotations

import time

import rclpy
from rclpy.executors import SingleThreadedExecutor
from rclpy.parameter import Parameter
from rosgraph_msgs.msg import Clock

from pliobot_msgs_py.ros import contract
from pliobot_msgs_py.ros.sim_time import StampClock

SIM_TIME = [Parameter("use_sim_time", value=True)]
SETTLE_S = 0.5


def _clock_readers(node, name: str) -> int:
    return sum(
        1
        for info in node.get_subscriptions_info_by_topic(contract.CLOCK.name)
        if info.node_name == name
    )


def test_rclpy_alone_gives_a_sim_time_node_a_clock_reader(ros_context):
    """The baseline the next test removes: rclpy's TimeSource subscribes to /clock."""
    node = rclpy.create_node("sim_time_plain", context=ros_context, parameter_overrides=SIM_TIME)
    try:
        assert _clock_readers(node, "sim_time_plain") == 1
    finally:
        node.destroy_node()


def test_the_clock_reads_the_stamps_given_never_going_back(ros_context):
    node = rclpy.create_node("sim_time_stamped", context=ros_context, parameter_overrides=SIM_TIME)
    try:
        clock = StampClock(node)
        assert _clock_readers(node, "sim_time_stamped") == 0
        assert clock.last_ns == -1
        clock.advance(1_234_000_000)
        assert node.get_clock().now().nanoseconds == 1_234_000_000
        clock.advance(1_000_000_000)  # older: ignored
        assert node.get_clock().now().nanoseconds == 1_234_000_000
        clock.advance(1_235_000_000)
        assert node.get_clock().now().nanoseconds == 1_235_000_000
        assert clock.last_ns == 1_235_000_000
    finally:
        node.destroy_node()


def test_a_foreign_clock_moves_no_stamped_clock(ros_context):
    node = rclpy.create_node("sim_time_reader", context=ros_context, parameter_overrides=SIM_TIME)
    plain = rclpy.create_node("sim_time_plain", context=ros_context, parameter_overrides=SIM_TIME)
    other = rclpy.create_node("foreign_clock", context=ros_context)
    executor = SingleThreadedExecutor(context=ros_context)
    for each in (node, plain, other):
        executor.add_node(each)
    try:
        clock = StampClock(node)
        clock.advance(5_000_000)
        publisher = other.create_publisher(Clock, contract.CLOCK.name, contract.CLOCK.qos)
        message = Clock()
        message.clock.sec = 99
        deadline = time.monotonic() + SETTLE_S
        while time.monotonic() < deadline:
            publisher.publish(message)
            executor.spin_once(timeout_sec=0.01)
        assert plain.get_clock().now().nanoseconds == 99_000_000_000  # rclpy's follows any /clock
        assert node.get_clock().now().nanoseconds == 5_000_000
    finally:
        executor.shutdown()
        other.destroy_node()
        plain.destroy_node()
        node.destroy_node()


def test_without_sim_time_the_node_keeps_the_wall_clock(ros_context):
    node = rclpy.create_node("sim_time_off", context=ros_context)
    try:
        clock = StampClock(node)
        clock.advance(1_000)
        assert abs(node.get_clock().now().nanoseconds - time.time_ns()) < 60 * 1_000_000_000
    finally:
        node.destroy_node()
