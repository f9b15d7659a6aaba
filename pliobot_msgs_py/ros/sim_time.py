"""A node's sim-time clock set from the stamps it already reads,
not from a /clock subscription of its own.

    sim_time = StampClock(node)        # in the node's __init__, after Node.__init__
    sim_time.advance(stamp_ns)         # each tick, with the stamp of the sim's message just taken

Every node of the graph runs with `use_sim_time` (docs/design.md section 6). rclpy's TimeSource
serves it with one more /clock subscription per node, which decodes every tick's message into
Python objects and sets the clock: measured alone (test/benchmarks/bench_graph.py --floor) that
cost about 90 us a node a tick here, more than any of the node's own work, and it follows any
/clock publisher, the graph's sim or not. With use_sim_time on, StampClock removes that
subscription and sets the node's ROS clock from the stamps of the sim's messages the node takes
through its identified subscriptions (pliobot_msgs_py.ros.senders): the mission and the recorder
from /clock, the controller from the odometry of each tick. So `node.get_clock().now()` reads the
graph sim's time, a foreign /clock moves no clock, and no node decodes a message only to learn
the time. The clock never goes back: a stamp older than the last is ignored. With use_sim_time
off the node keeps rclpy's wall clock and `advance` only records the override, as rclpy does.

rclpy 7.1 (Jazzy) keeps a node's TimeSource in `Node._time_source` and its subscription in
`TimeSource._clock_sub`; this is the one place that touches them (test/ros/test_sim_time.py
checks that the node reads sim time and that no time-source reader of /clock is left). Setting
use_sim_time at run time from off to on gives the node rclpy's own /clock subscription again.
"""

from __future__ import annotations

from rclpy.clock_type import ClockType
from rclpy.impl.implementation_singleton import rclpy_implementation as _rclpy


class StampClock:
    """Sets `node`'s ROS clock from sim stamps (module docstring)."""

    def __init__(self, node):
        self._handle = node.get_clock().handle  # ROSClock.set_ros_time_override's own call
        self._last_ns = -1
        source = node._time_source
        if source._clock_sub is not None:
            node.destroy_subscription(source._clock_sub)
            source._clock_sub = None

    @property
    def last_ns(self) -> int:
        """The latest stamp set (ns), -1 before the first."""
        return self._last_ns

    def advance(self, stamp_ns: int) -> None:
        """Sim time is now `stamp_ns` (ns), unless an equal or later stamp was already set."""
        if stamp_ns > self._last_ns:
            self._last_ns = stamp_ns
            self._handle.set_ros_time_override(
                _rclpy.rcl_time_point_t(stamp_ns, ClockType.ROS_TIME)
            )


__all__ = ["StampClock"]
