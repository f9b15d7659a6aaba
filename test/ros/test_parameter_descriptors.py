"""What a ROS tool sees of a node's parameters: each declaration's sentence and range.

A second node asks a live node through its `describe_parameters` service (what
`ros2 param describe` calls) and compares every descriptor with the one declaration in code.
"""

import time

import pytest
from rcl_interfaces.srv import DescribeParameters
from rclpy.executors import SingleThreadedExecutor
from rclpy.node import Node

from pliobot_control.mission_node import MissionNode, MissionNodeConfig
from pliobot_msgs_py.params import specs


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


NODES = [(MissionNode, (MissionNodeConfig, "node"))]


@pytest.mark.parametrize("node_class, schemas", NODES, ids=lambda v: getattr(v, "__name__", ""))
def test_live_node_describes_each_parameter_with_its_declared_sentence_and_range(
        ros_context, node_class, schemas):
    declared = {}
    for cls, prefix in zip(schemas[::2], schemas[1::2]):
        declared.update(specs(cls, prefix))
    node = node_class(context=ros_context)
    try:
        described = _describe(ros_context, node, sorted(declared))
    finally:
        node.destroy_node()
    assert sorted(described) == sorted(declared)
    for name, spec in declared.items():
        d = described[name]
        assert d.description == spec.description, name
        assert d.description.endswith("."), f"{name}: one sentence, ending with a full stop"
        assert d.additional_constraints == spec.range_text(), name
        if spec.low is not None and spec.high is not None and not spec.low_open and spec.choices is None:
            ranges = list(d.floating_point_range) + list(d.integer_range)
            assert [(r.from_value, r.to_value) for r in ranges] == [(spec.low, spec.high)], name
