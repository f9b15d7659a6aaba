"""Identified subscriptions (pliobot_msgs_py.ros.senders): an expected node's publisher is known
from discovery before its first message, so its last message is its own even after it has left
the graph; another node's messages are foreign and named."""

from __future__ import annotations

import time

import rclpy
from rclpy.executors import SingleThreadedExecutor
from rclpy.serialization import deserialize_message
from std_msgs.msg import Float64

from pliobot_msgs_py.ros.contract import TICK_QOS
from pliobot_msgs_py.ros.senders import GID_SIZE, IdentifiedSubscription

TOPIC = "/senders_test"
DISCOVERY_S = 30.0


def _spin_until(executor, condition, limit_s=DISCOVERY_S) -> bool:
    deadline = time.monotonic() + limit_s
    while not condition() and time.monotonic() < deadline:
        executor.spin_once(timeout_sec=0.02)
    return condition()


def _gid_of(node, name: str) -> bytes:
    """The GID of `name`'s publisher on TOPIC, as discovery lists it to `node`."""
    gids = [
        bytes(i.endpoint_gid)[:GID_SIZE]
        for i in node.get_publishers_info_by_topic(TOPIC)
        if i.node_name == name
    ]
    assert len(gids) == 1, gids
    return gids[0]


def test_an_expected_publisher_is_learnt_before_its_message_and_kept_after_it_left(ros_context):
    reader = rclpy.create_node("senders_reader", context=ros_context)
    alpha = rclpy.create_node("alpha", context=ros_context)
    beta = rclpy.create_node("beta", context=ros_context)
    own, foreign = [], []
    sub = IdentifiedSubscription(
        reader,
        TOPIC,
        Float64,
        TICK_QOS,
        lambda data: own.append(data),
        foreign.append,
        senders=("alpha",),
    )
    alpha_pub = alpha.create_publisher(Float64, TOPIC, TICK_QOS)
    beta_pub = beta.create_publisher(Float64, TOPIC, TICK_QOS)
    executor = SingleThreadedExecutor(context=ros_context)
    executor.add_node(reader)
    try:
        assert _spin_until(executor, lambda: sub.identified), "alpha's publisher never learnt"
        assert sub.own == {_gid_of(reader, "alpha"): "alpha"}
        assert own == [] and foreign == []  # learnt with no message at all
        assert _spin_until(
            executor,
            lambda: (
                alpha_pub.get_subscription_count() >= 1 and beta_pub.get_subscription_count() >= 1
            ),
        )
        alpha_pub.publish(Float64(data=1.5))
        beta_pub.publish(Float64(data=2.5))
        alpha.destroy_node()  # gone before the reader takes anything
        assert _spin_until(executor, lambda: len(own) + len(foreign) >= 2)
        assert [deserialize_message(d, Float64).data for d in own] == [1.5]
        assert foreign == ["/beta"]
    finally:
        executor.shutdown()
        reader.destroy_node()
        beta.destroy_node()
