"""What a ROS tool sees of a node's parameters: each declaration's sentence and range.

A second node asks a live node through its `describe_parameters` service (what
`ros2 param describe` calls) and compares every descriptor with the one declaration in code.
"""

import time

import pytest
from rcl_interfaces.srv import DescribeParameters
from rclpy.executors import SingleThreadedExecutor
from rclpy.node import Node
from rclpy.parameter import Parameter

from pliobot_control import controller_params
from pliobot_control.controller_node import ControllerNode
from pliobot_control.mission_node import MissionNode, MissionNodeConfig
from pliobot_msgs_py import recorder_node
from pliobot_msgs_py.params import specs
from pliobot_msgs_py.recorder_node import RecorderNode
from pliobot_sim import config as sim_config
from pliobot_sim import state_publisher_node
from pliobot_sim.sim_node import SimNode
from pliobot_sim.state_publisher_node import StatePublisherNode


def _describe(context, node: Node, names: list[str]):
    asker = Node("descriptor_asker", context=context)
    executor = SingleThreadedExecutor(context=context)
    executor.add_node(node)
    executor.add_node(asker)
    try:
        client = asker.create_client(DescribeParameters, f"/{node.get_name()}/describe_parameters")
        deadline = time.monotonic() + 10.0
        while not client.service_is_ready() and time.monotonic() < deadline:
            executor.spin_once(timeout_sec=0.05)
        future = client.call_async(DescribeParameters.Request(names=names))
        while not future.done() and time.monotonic() < deadline:
            executor.spin_once(timeout_sec=0.05)
        assert future.done(), f"no answer from /{node.get_name()}/describe_parameters"
        return {d.name: d for d in future.result().descriptors}
    finally:
        executor.shutdown()
        asker.destroy_node()


ROS_OWN = {"use_sim_time", "start_type_description_service"}
"""Parameters rclpy declares on every node."""


def _recorder(context, tmp_path):
    return RecorderNode(
        context=context,
        parameter_overrides=[Parameter("node.output_path", value=str(tmp_path / "described.mcap"))],
    )


NODES = [
    ("mission", lambda context, _: MissionNode(context=context), ((MissionNodeConfig, "node"),)),
    ("controller", lambda context, _: ControllerNode(context=context), controller_params.SCHEMAS),
    ("recorder", _recorder, recorder_node.SCHEMAS),
    ("sim", lambda context, _: SimNode(context=context), sim_config.SCHEMAS),
    (
        "state_publisher",
        lambda context, _: StatePublisherNode(context=context),
        state_publisher_node.SCHEMAS,
    ),
]


@pytest.mark.parametrize("make_node, schemas", [n[1:] for n in NODES], ids=[n[0] for n in NODES])
def test_live_node_describes_each_parameter_with_its_declared_sentence_and_range(
    ros_context, tmp_path, make_node, schemas
):
    declared = {}
    for cls, prefix in schemas:
        declared.update(specs(cls, prefix))
    node = make_node(ros_context, tmp_path)
    try:
        names = set(node.list_parameters([], 0).names) - ROS_OWN
        described = _describe(ros_context, node, sorted(declared))
    finally:
        node.destroy_node()
    assert names == set(declared), "every parameter the node has is declared, and only those"
    assert sorted(described) == sorted(declared)
    for name, spec in declared.items():
        d = described[name]
        assert d.description == spec.description, name
        assert d.description.endswith("."), f"{name}: one sentence, ending with a full stop"
        assert d.additional_constraints == spec.range_text(), name
        ranges = list(d.floating_point_range) + list(d.integer_range)
        if spec.closed:
            assert [(r.from_value, r.to_value) for r in ranges] == [(spec.low, spec.high)], name
        else:
            assert ranges == [], name
