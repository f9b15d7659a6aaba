"""A run's own nodes are known by the run that started them (pliobot_msgs_py.ros.membership), not
by the first publisher with their name: the GID layout the check reads, the in-process check
(one participant) and the processes check (the runner's children), and the probe's squatter
that had the mission's name."""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import textwrap
import time

import rclpy
from rclpy.context import Context
from rclpy.executors import SingleThreadedExecutor
from rclpy.serialization import deserialize_message
from std_msgs.msg import Float64

from pliobot_msgs_py.names import GRAPH_OWNER_ENV
from pliobot_msgs_py.ros.contract import TICK_QOS
from pliobot_msgs_py.ros.membership import (
    PID_BYTES,
    PID_MASK,
    children_of,
    member_from_environment,
    owned_by,
    parent_of,
    publisher_gid,
    same_participant,
)
from pliobot_msgs_py.ros.senders import GID_SIZE, IdentifiedSubscription

TOPIC = "/membership_test"
DISCOVERY_S = 30.0
# A publisher in its own process, named as the test says, sending 1.0 every 20 ms.
SQUATTER = textwrap.dedent(
    """
    import sys, rclpy
    from std_msgs.msg import Float64
    from pliobot_msgs_py.ros.contract import TICK_QOS
    rclpy.init()
    node = rclpy.create_node(sys.argv[1])
    pub = node.create_publisher(Float64, sys.argv[2], TICK_QOS)
    node.create_timer(0.02, lambda: pub.publish(Float64(data=1.0)))
    print("up", flush=True)
    rclpy.spin(node)
    """
)


def _spin_until(executor, condition, limit_s=DISCOVERY_S) -> bool:
    deadline = time.monotonic() + limit_s
    while not condition() and time.monotonic() < deadline:
        executor.spin_once(timeout_sec=0.02)
    return condition()


def _squatter(name: str) -> subprocess.Popen:
    process = subprocess.Popen(
        [sys.executable, "-c", SQUATTER, name, TOPIC], stdout=subprocess.PIPE, text=True
    )
    assert process.stdout.readline().strip() == "up"
    return process


def test_a_gid_is_rmws_and_holds_the_low_bits_of_the_process_id(ros_context):
    """The layout membership reads: the GID rmw gives equals the one discovery lists, and its
    bytes 4-5 are this process's id (low 16 bits, little-endian)."""
    node = rclpy.create_node("membership_gid", context=ros_context)
    try:
        pub = node.create_publisher(Float64, TOPIC, TICK_QOS)
        gid = publisher_gid(pub)
        listed = [
            bytes(i.endpoint_gid)[:GID_SIZE] for i in node.get_publishers_info_by_topic(TOPIC)
        ]
        assert listed == [gid]
        assert int.from_bytes(gid[PID_BYTES], "little") == os.getpid() & PID_MASK
        assert same_participant(pub)(gid)
    finally:
        node.destroy_node()


def test_the_runners_children_are_its_members_and_no_one_else(ros_context):
    """owned_by(this process): a child's publisher is a member; a child of the child is not,
    nor is this process itself; parent_of reads /proc."""
    child = _squatter("membership_child")
    grandchild = subprocess.Popen(
        [
            sys.executable,
            "-c",
            "import subprocess, sys; p = subprocess.Popen([sys.executable, '-c', sys.argv[1],"
            " 'membership_grandchild', sys.argv[2]]); p.wait()",
            SQUATTER,
            TOPIC,
        ],
        start_new_session=True,  # its own group, so the grandchild is killed with it
    )
    node = rclpy.create_node("membership_reader", context=ros_context)
    executor = SingleThreadedExecutor(context=ros_context)
    executor.add_node(node)
    try:
        assert parent_of(child.pid) == os.getpid() and child.pid in children_of(os.getpid())

        def gids():
            return {
                i.node_name: bytes(i.endpoint_gid)[:GID_SIZE]
                for i in node.get_publishers_info_by_topic(TOPIC)
            }

        names = {"membership_child", "membership_grandchild"}
        assert _spin_until(executor, lambda: names <= set(gids())), gids()
        own_pub = node.create_publisher(Float64, TOPIC, TICK_QOS)
        host = publisher_gid(own_pub)[2:4]
        member = owned_by(os.getpid(), host)
        found = gids()
        assert member(found["membership_child"])
        assert not member(found["membership_grandchild"])
        assert not member(publisher_gid(own_pub))
        env = {GRAPH_OWNER_ENV: str(os.getpid())}
        assert member_from_environment(own_pub, env)(found["membership_child"])
        assert member_from_environment(own_pub, {}) is None  # started by hand: names
    finally:
        executor.shutdown()
        node.destroy_node()
        os.killpg(grandchild.pid, signal.SIGKILL)
        for process in (child, grandchild):
            process.kill()
            process.wait()


def test_a_squatter_with_the_expected_name_is_foreign_even_when_it_came_first(ros_context):
    """The probe: a node named as the expected sender, in another process, is on the domain
    before the run's own. Without membership its publisher would be taken (the first of that
    name); with the run's participant as the members it is foreign, named as not the run's,
    and the run's own node of that name, which comes second, is taken."""
    squatter = _squatter("alpha")
    reader = rclpy.create_node("membership_reader", context=ros_context)
    own, foreign = [], []
    sub = IdentifiedSubscription(
        reader,
        TOPIC,
        Float64,
        TICK_QOS,
        own.append,
        foreign.append,
        senders=("alpha",),
    )
    executor = SingleThreadedExecutor(context=ros_context)
    executor.add_node(reader)
    alpha = None
    try:
        reader.graph_member = same_participant(reader.create_publisher(Float64, "/x", 1))
        assert _spin_until(executor, lambda: len(foreign) >= 3), "the squatter never heard"
        assert not sub.identified and own == []
        assert foreign[0] == "/alpha (not the run's own node of that name)"
        alpha = rclpy.create_node("alpha", context=ros_context)
        alpha_pub = alpha.create_publisher(Float64, TOPIC, TICK_QOS)
        assert _spin_until(executor, lambda: sub.identified)
        assert set(sub.own) == {publisher_gid(alpha_pub)}
        assert _spin_until(executor, lambda: alpha_pub.get_subscription_count() >= 1)
        alpha_pub.publish(Float64(data=2.0))
        assert _spin_until(executor, lambda: own)
        assert [deserialize_message(d, Float64).data for d in own] == [2.0]
    finally:
        executor.shutdown()
        reader.destroy_node()
        if alpha is not None:
            alpha.destroy_node()
        squatter.kill()
        squatter.wait()


def test_another_context_is_another_participant():
    """In process, members are the runner's context's: a second context in the same process
    (so the same process id) is not one."""
    contexts = [Context(), Context()]
    for context in contexts:
        rclpy.init(context=context)
    try:
        nodes = [rclpy.create_node(f"membership_c{i}", context=c) for i, c in enumerate(contexts)]
        pubs = [n.create_publisher(Float64, TOPIC, TICK_QOS) for n in nodes]
        member = same_participant(pubs[0])
        assert member(publisher_gid(pubs[0]))
        assert not member(publisher_gid(pubs[1]))
        for node in nodes:
            node.destroy_node()
    finally:
        for context in contexts:
            rclpy.try_shutdown(context=context)
