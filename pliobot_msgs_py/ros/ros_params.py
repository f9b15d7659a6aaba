"""Declaring a node's parameters from the project's parameter files, and refusing bad ones.

A node declares, once in `__init__`, every parameter that its config files define (the files
are the typed defaults; each core's dataclass is the schema). Overrides from
`--params-file`/`-p` or `parameter_overrides` replace those values. Unknown overrides are
refused at start-up (rclpy would otherwise ignore a misspelt name), and every later change
goes through the core's own validation in a set-parameters callback, so an invalid value
is refused with the core's message naming the parameter, the value and the range.
"""

from __future__ import annotations

from typing import Any, Callable, Iterable, Mapping

from rcl_interfaces.msg import FloatingPointRange, IntegerRange, ParameterDescriptor, SetParametersResult
from rclpy.node import Node
from rclpy.parameter import Parameter

from pliobot_msgs_py.params import ParameterError, Spec

_NODE_OPTIONS = {"use_sim_time"}


def descriptor(name: str, value: Any, spec: Spec | None, read_only: bool) -> ParameterDescriptor:
    """The ROS descriptor of a declared parameter: its sentence and range, as
    `ros2 param describe` (rcl_interfaces/srv/DescribeParameters) shows them.

    A closed numeric range also fills `floating_point_range` / `integer_range` (ROS ranges are
    closed, so an open lower bound is stated in `additional_constraints` only).
    """
    out = ParameterDescriptor(name=name, read_only=read_only,
                              dynamic_typing=isinstance(value, list) and not value)
    if spec is None:
        return out
    out.description = spec.description
    out.additional_constraints = spec.range_text()
    closed = spec.choices is None and spec.low is not None and spec.high is not None and not spec.low_open
    if closed and isinstance(value, float):
        out.floating_point_range = [FloatingPointRange(from_value=float(spec.low), to_value=float(spec.high),
                                                       step=0.0)]
    elif closed and isinstance(value, int) and not isinstance(value, bool):
        out.integer_range = [IntegerRange(from_value=int(spec.low), to_value=int(spec.high), step=0)]
    return out


def declare_from_defaults(node: Node, defaults: Mapping[str, Any],
                          specs: Mapping[str, Spec] | None = None,
                          read_only: bool | Iterable[str] = ()) -> None:
    """Declare every key of `defaults` (flat dotted names) with its value as the default.

    `specs` ({dotted name: Spec}, from `pliobot_msgs_py.params.specs`) give each parameter's
    descriptor; `read_only` is True (all), or prefixes of the parameters that cannot change
    after start.
    """
    specs = specs or {}
    all_read_only = read_only is True
    read_only = set() if isinstance(read_only, bool) else set(read_only)
    declared = []
    for name, value in defaults.items():
        if isinstance(value, list) and value and isinstance(value[0], list):
            raise ParameterError(f"parameter '{name}': nested lists are not ROS parameters")
        if isinstance(value, tuple):
            value = list(value)
        fixed = all_read_only or any(name == r or name.startswith(r + ".") for r in read_only)
        declared.append((name, value, descriptor(name, value, specs.get(name), fixed)))
    node.declare_parameters("", declared)
    refuse_unknown_overrides(node)


def refuse_unknown_overrides(node: Node) -> None:
    """Raise ParameterError for overrides that name no declared parameter."""
    overrides = getattr(node, "_parameter_overrides", {})
    unknown = sorted(name for name in overrides
                     if not node.has_parameter(name) and name not in _NODE_OPTIONS)
    if unknown:
        raise ParameterError(f"node '{node.get_name()}': unknown parameter(s) {', '.join(unknown)}")


def parameter_values(node: Node, prefix: str = "") -> dict[str, Any]:
    """Current values of the node's parameters under `prefix` as a flat dict."""
    values = {}
    for name, parameter in node._parameters.items():  # rclpy keeps declared parameters here
        if not prefix or name == prefix or name.startswith(prefix + "."):
            value = parameter.value
            values[name] = list(value) if isinstance(value, (tuple, list)) or hasattr(
                value, "tolist") else value
    values.pop("use_sim_time", None)
    return values


def validate_changes_with(node: Node, build: Callable[[dict[str, Any]], Any],
                          on_accept: Callable[[Any], None] | None = None) -> None:
    """Refuse parameter changes that `build(new flat params)` rejects with a ParameterError.

    `build` constructs the core's config from the parameters as they would be after the change;
    `on_accept(config)` applies it (for example, new gains on the next tick).
    """

    def callback(changes: list[Parameter]) -> SetParametersResult:
        proposed = parameter_values(node)
        for change in changes:
            proposed[change.name] = change.value
        try:
            config = build(proposed)
        except (ParameterError, ValueError) as error:
            return SetParametersResult(successful=False, reason=str(error))
        if on_accept is not None:
            on_accept(config)
        return SetParametersResult(successful=True)

    node.add_on_set_parameters_callback(callback)
