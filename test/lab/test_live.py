"""The live view (pliobot_control.lab.live) with a real WebSocket client on localhost.

Stand-ins named as the graph's sim and mission publish the contract's /clock, odometry, actuator
states, foot contacts and the latched path through rclpy; the relay serves them on a Foxglove
WebSocket, and a foreign node's odometry is counted, never served. A
`websockets` client speaking the Foxglove WebSocket protocol (JSON advertise / subscribe, binary
message frames: opcode 1, subscription id, log time, CDR payload) must see every contract topic and
the visual ones advertised, receive messages it decodes with mcap_ros2 from the advertised schema,
get the latched robot description and static frames although it subscribed after they were sent,
and find the base transform equal to the odometry's pose at the same stamp, once per TF period.
Waits are bounded loops on conditions, never timing assertions.
"""

from __future__ import annotations

import json
import math
import struct
import threading
import time

import numpy as np
import pytest
import rclpy
from geometry_msgs.msg import PoseStamped
from mcap_ros2._dynamic import generate_dynamic
from rclpy.executors import ExternalShutdownException, SingleThreadedExecutor
from websockets.sync.client import connect

from pliobot_control.lab.live import LiveRelay
from pliobot_msgs_py.names import ACTUATOR_NAMES, BASE_FRAME, FOOT_NAMES
from pliobot_msgs_py.ros import contract
from pliobot_msgs_py.ros.scene import ROBOT_DESCRIPTION_TOPIC, SCENE_TOPIC
from pliobot_msgs_py.ros.tf_message import TF_STATIC_TOPIC, TF_TOPIC

VISUAL = (TF_TOPIC, TF_STATIC_TOPIC, ROBOT_DESCRIPTION_TOPIC, SCENE_TOPIC)
WANTED = (
    TF_TOPIC,
    TF_STATIC_TOPIC,
    ROBOT_DESCRIPTION_TOPIC,
    SCENE_TOPIC,
    contract.ODOM.name,
    contract.PATH.name,
)
TICKS = 5
TF_PERIOD_NS = 2_000_000  # /tf every 2 ms of sim time: ticks 1, 3, 5 of the 1 ms ticks


def _wait(condition, seconds: float = 20.0) -> bool:
    end = time.monotonic() + seconds
    while not condition():
        if time.monotonic() > end:
            return False
        time.sleep(0.02)
    return True


def _stamp(msg, ns: int) -> None:
    msg.sec, msg.nanosec = divmod(ns, 1_000_000_000)


@pytest.fixture
def graph(ros_context):
    """The relay, stand-ins named as the graph's sim and mission (the relay shows only the
    graph's own publishers), and a foreign node publishing odometry too."""
    relay = LiveRelay(ros_context, port=0, tf_period_s=TF_PERIOD_NS * 1e-9)
    sim = rclpy.create_node(contract.GRAPH_NODES["sim"], context=ros_context)
    mission = rclpy.create_node(contract.GRAPH_NODES["mission"], context=ros_context)
    intruder = rclpy.create_node("intruder", context=ros_context)
    topics = (contract.CLOCK, contract.ODOM, contract.ACTUATOR_STATES, contract.FOOT_CONTACTS)
    pubs = {t.name: sim.create_publisher(t.msg_type, t.name, t.qos) for t in topics}
    pubs[contract.PATH.name] = mission.create_publisher(
        contract.PATH.msg_type, contract.PATH.name, contract.PATH.qos
    )
    pubs["intruder"] = intruder.create_publisher(
        contract.ODOM.msg_type, contract.ODOM.name, contract.ODOM.qos
    )
    executor = SingleThreadedExecutor(context=ros_context)
    for node in (relay.node, sim, mission, intruder):
        executor.add_node(node)

    def spin():
        try:
            executor.spin()
        except ExternalShutdownException:
            pass

    thread = threading.Thread(target=spin, daemon=True)
    thread.start()
    assert _wait(lambda: all(p.get_subscription_count() >= 1 for p in pubs.values()))
    yield relay, pubs
    executor.shutdown(timeout_sec=1.0)
    thread.join(timeout=5.0)
    for node in (sim, mission, intruder):
        node.destroy_node()
    relay.close()


def _publish_tick(pubs, k: int, rng) -> dict:
    ns = 1_000_000 * k
    clock = contract.CLOCK.msg_type()
    _stamp(clock.clock, ns)
    pubs[contract.CLOCK.name].publish(clock)
    yaw = 0.1 * k
    odom = contract.ODOM.msg_type()
    _stamp(odom.header.stamp, ns)
    odom.header.frame_id, odom.child_frame_id = "world", BASE_FRAME
    p = odom.pose.pose
    p.position.x, p.position.y, p.position.z = 0.001 * k, -0.002 * k, 0.0104
    p.orientation.z, p.orientation.w = math.sin(yaw / 2), math.cos(yaw / 2)
    pubs[contract.ODOM.name].publish(odom)
    states = contract.ACTUATOR_STATES.msg_type()
    _stamp(states.header.stamp, ns)
    states.name = list(ACTUATOR_NAMES)
    states.position = rng.uniform(-1e-4, 1e-4, size=8).tolist()
    pubs[contract.ACTUATOR_STATES.name].publish(states)
    feet = contract.FOOT_CONTACTS.msg_type()
    _stamp(feet.header.stamp, ns)
    feet.name = list(FOOT_NAMES)
    feet.position, feet.effort = [0.0] * 4, [4e-3, 0.0, 3e-3, 0.0]
    pubs[contract.FOOT_CONTACTS.name].publish(feet)
    return {"ns": ns, "odom": odom}


def test_a_websocket_client_sees_the_run(graph):
    relay, pubs = graph
    rng = np.random.default_rng(2)
    path = contract.PATH.msg_type()
    path.header.frame_id = "world"
    for x, y in ((0.0, 0.0), (0.2, 0.0)):
        pose = PoseStamped()
        pose.pose.position.x, pose.pose.position.y = x, y
        path.poses.append(pose)
    pubs[contract.PATH.name].publish(path)
    assert _wait(lambda: contract.PATH.name in relay._latched)

    with connect(
        f"ws://127.0.0.1:{relay.port}", subprotocols=["foxglove.sdk.v1"], open_timeout=20
    ) as ws:
        channels = {}
        while not set(WANTED) <= set(channels):
            message = json.loads(ws.recv(timeout=20))
            if message["op"] == "advertise":
                channels.update({c["topic"]: c for c in message["channels"]})
        assert set(contract.TOPICS_BY_NAME) | set(VISUAL) <= set(channels)
        for name in WANTED:
            assert (
                channels[name]["encoding"] == "cdr"
                and channels[name]["schemaEncoding"] == "ros2msg"
            )
        subscriptions = {i: channels[name] for i, name in enumerate(WANTED)}
        ws.send(
            json.dumps(
                {
                    "op": "subscribe",
                    "subscriptions": [
                        {"id": i, "channelId": c["id"]} for i, c in subscriptions.items()
                    ],
                }
            )
        )
        # the latched ones arrive on subscribing; then the ticks
        received: dict[str, list] = {name: [] for name in WANTED}
        decoders = {
            i: generate_dynamic(c["schemaName"], c["schema"])[c["schemaName"]]
            for i, c in subscriptions.items()
        }

        def drain(until):
            while not until():
                frame = ws.recv(timeout=20)
                if isinstance(frame, bytes) and frame[0] == 1:
                    sub, log_time = struct.unpack_from("<IQ", frame, 1)
                    received[subscriptions[sub]["topic"]].append(
                        (log_time, decoders[sub](frame[13:]))
                    )

        drain(
            lambda: (
                received[ROBOT_DESCRIPTION_TOPIC]
                and received[TF_STATIC_TOPIC]
                and received[contract.PATH.name]
            )
        )
        foreign = contract.ODOM.msg_type()
        _stamp(foreign.header.stamp, 500_000)  # between ticks 0 and 1: not the graph's
        pubs["intruder"].publish(foreign)
        assert _wait(lambda: relay.foreign)
        ticks = [_publish_tick(pubs, k, rng) for k in range(1, TICKS + 1)]
        drain(
            lambda: (
                len(received[TF_TOPIC]) >= 3
                and len(received[contract.ODOM.name]) >= TICKS
                and received[SCENE_TOPIC]
            )
        )

    ((_, urdf),) = received[ROBOT_DESCRIPTION_TOPIC][:1]
    assert urdf.data.startswith("<?xml") and '<robot name="pliobot">' in urdf.data
    assert len(received[TF_STATIC_TOPIC][0][1].transforms) == 8
    assert [
        (p.pose.position.x, p.pose.position.y) for p in received[contract.PATH.name][0][1].poses
    ] == [(0.0, 0.0), (0.2, 0.0)]
    by_stamp = {t["ns"]: t["odom"].pose.pose for t in ticks}
    assert [log_time for log_time, _ in received[TF_TOPIC]] == [1_000_000, 3_000_000, 5_000_000]
    for log_time, tf in received[TF_TOPIC]:
        assert len(tf.transforms) == 33
        base = tf.transforms[0]
        assert base.child_frame_id == BASE_FRAME and log_time in by_stamp
        p = by_stamp[log_time]
        assert (
            base.transform.translation.x,
            base.transform.translation.y,
            base.transform.translation.z,
        ) == (p.position.x, p.position.y, p.position.z)
        assert (base.transform.rotation.z, base.transform.rotation.w) == (
            p.orientation.z,
            p.orientation.w,
        )
    for log_time, odom in received[contract.ODOM.name]:
        assert odom.header.stamp.sec * 1_000_000_000 + odom.header.stamp.nanosec == log_time
    assert [log_time for log_time, _ in received[contract.ODOM.name]] == sorted(by_stamp)
    assert relay.foreign == {f"/intruder on {contract.ODOM.name}": 1}
    scene = received[SCENE_TOPIC][0][1]
    assert {m.ns for m in scene.markers} >= {"body", "legs", "feet", "ground_force", "path"}


def test_drain_relays_what_waits_when_nothing_spins(ros_context):
    """A run's last messages wait in the relay's readers once the graph stops spinning; `drain`
    takes them (here an intruder's odometry, which the relay counts and does not serve)."""
    relay = LiveRelay(ros_context, port=0)
    intruder = rclpy.create_node("intruder", context=ros_context)
    try:
        pub = intruder.create_publisher(
            contract.ODOM.msg_type, contract.ODOM.name, contract.ODOM.qos
        )
        assert _wait(lambda: pub.get_subscription_count() >= 1)
        odom = contract.ODOM.msg_type()
        _stamp(odom.header.stamp, 7_000_000)
        pub.publish(odom)
        time.sleep(0.2)  # delivered to the reader; no executor takes it
        assert relay.foreign == {}
        assert _wait(lambda: relay.drain() or relay.foreign, seconds=5.0)
        assert relay.foreign == {f"/intruder on {contract.ODOM.name}": 1}
    finally:
        intruder.destroy_node()
        relay.close()
