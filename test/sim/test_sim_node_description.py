"""The sim node's /robot_description: latched (transient local), so a reader that subscribes
after it was sent still gets it, and it is the URDF of the robot the node simulates
(pliobot_sim.description on the node's own configuration, a scenario's leg override included)."""

from __future__ import annotations

import time

import rclpy
from rclpy.executors import SingleThreadedExecutor
from rclpy.parameter import Parameter

from pliobot_msgs_py.ros import contract
from pliobot_sim.description import robot_description
from pliobot_sim.sim_node import SimNode


def test_a_late_reader_gets_the_urdf_of_the_simulated_robot(ros_context):
    sim = SimNode(
        context=ros_context,
        parameter_overrides=[Parameter("leg_dynamics.link_width_m", value=1.2e-3)],
    )
    reader = rclpy.create_node("late_reader", context=ros_context)
    executor = SingleThreadedExecutor(context=ros_context)
    executor.add_node(sim)
    executor.add_node(reader)
    try:
        for _ in range(10):  # the message is out before the reader exists
            executor.spin_once(timeout_sec=0.01)
        received = []
        topic = contract.ROBOT_DESCRIPTION
        reader.create_subscription(topic.msg_type, topic.name, received.append, topic.qos)
        deadline = time.monotonic() + 20.0
        while not received and time.monotonic() < deadline:
            executor.spin_once(timeout_sec=0.05)
        assert len(received) == 1
        assert received[0].data == robot_description(sim.sim.config)
        assert 'name="pliobot"' in received[0].data and received[0].data != robot_description()
    finally:
        executor.shutdown()
        reader.destroy_node()
        sim.destroy_node()
