"""Declaring a node's parameters from the project's parameter files, and refusing bad ones.

A node declares, once in `__init__`, every parameter of its cores' declared dataclasses
(`pliobot_msgs_py.params.param`: the defaults are the config files' values), each with a
descriptor carrying its sentence and range, so `ros2 param describe` shows them. Overrides from
`--params-file`/`-p` or `parameter_overrides` replace those values; unknown or out-of-range ones
are refused at start-up, naming the parameter (rclpy would otherwise ignore a misspelt name).
Later changes are refused by rclpy outside a closed declared range, and otherwise go through the
core's own validation in a set-parameters callback (cross-field rules), with its message.
"""

from __future__ import annotations

from collections.abc import Callable, Iterable, Mapping
from typing import Any

from rcl_interfaces.msg import (
    FloatingPointRange,
    IntegerRange,
    ParameterDescriptor,
    SetParametersResult,
)
from rclpy.exceptions import ParameterException
from rclpy.node import Node
from rclpy.parameter import Parameter

from pliobot_msgs_py.params import ParameterError, Spec

_NODE_OPTIONS = {"use_sim_time"}


def descriptor(name: str, value: Any, spec: Spec | None, read_only: bool) -> ParameterDescriptor:
    """The ROS descriptor of a declared parameter: its sentence and range, as
    `ros2 param describe` (rcl_interfaces/srv/DescribeParameters) shows them.

    A closed numeric range also fills `floating_point_range` / `integer_range` (ROS ranges are
    closed, so an open bound is stated in `additional_constraints` only).
    """
    out = ParameterDescriptor(
        name=name, read_only=read_only, dynamic_typing=isinstance(value, list) and not value
    )
    if spec is None:
        return out
    out.description = spec.description
    out.additional_constraints = spec.range_text()
    closed = spec.closed
    if closed and isinstance(value, float):
        out.floating_point_range = [
            FloatingPointRange(from_value=float(spec.low), to_value=float(spec.high), step=0.0)
        ]
    elif closed and isinstance(value, int) and not isinstance(value, bool):
        out.integer_range = [
            IntegerRange(from_value=int(spec.low), to_value=int(spec.high), step=0)
        ]
    return out


def declare_from_defaults(
    node: Node,
    defaults: Mapping[str, Any],
    specs: Mapping[str, Spec] | None = None,
    read_only: bool | Iterable[str] = (),
) -> None:
    """Declare every key of `defaults` (flat dotted names) with its value as the default.

    `specs` ({dotted name: Spec}, from `pliobot_msgs_py.params.specs`) give each parameter's
    descriptor, and overrides are checked against them first (a ParameterError naming the
    parameter, its value and its range); `read_only` is True (all), or prefixes of the parameters
    that cannot change after start. Later changes outside a closed range are refused by rclpy
    itself, from the descriptor; `validate_changes_with` adds the cores' cross-field rules.
    """
    specs = specs or {}
    overrides = getattr(node, "_parameter_overrides", {})
    for name, override in list(overrides.items()):  # the type first, in one line
        if name in defaults:
            value = checked_type(name, override.value, defaults[name])
            if value is not override.value:
                overrides[name] = Parameter(name, value=value)
    for name, spec in specs.items():  # our message, before rclpy refuses a value out of its range
        if name in overrides and name in defaults:
            spec.check(name, overrides[name].value)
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
    try:
        node.declare_parameters("", declared)
    except ParameterException as error:  # a wrong type: a configuration error, named
        raise ParameterError(f"node '{node.get_name()}': {error}") from None
    refuse_unknown_overrides(node)


_KINDS = (
    (bool, "true or false"),
    (int, "an integer"),
    (float, "a number"),
    (str, "a string"),
    ((list, tuple), "a list"),
)


def checked_type(name: str, value: Any, default: Any) -> Any:
    """`value` for a parameter declared with `default`: the same type, or an integer for a
    number (1 for 1.0, as YAML writes it); ParameterError of one line otherwise ("parameter
    'node.gui' must be true or false, got 'yes'")."""
    found = next((entry for entry in _KINDS if isinstance(default, entry[0])), None)
    if found is None:
        return value
    kind, text = found
    if kind is float and isinstance(value, int) and not isinstance(value, bool):
        return float(value)
    if kind is int and isinstance(value, bool) or not isinstance(value, kind):
        shown = (
            repr(value)
            if not isinstance(value, (list, tuple)) or len(value) < 8
            else f"a list of {len(value)}"
        )
        raise ParameterError(f"parameter '{name}' must be {text}, got {shown}")
    if kind is not bool and kind is not str and isinstance(default, (list, tuple)) and default:
        item = default[0]
        for i, element in enumerate(value):
            checked_type(f"{name}[{i}]", element, item)
    return value


def refuse_unknown_overrides(node: Node) -> None:
    """Raise ParameterError for overrides that name no declared parameter."""
    overrides = getattr(node, "_parameter_overrides", {})
    unknown = sorted(
        name for name in overrides if not node.has_parameter(name) and name not in _NODE_OPTIONS
    )
    if unknown:
        raise ParameterError(f"node '{node.get_name()}': unknown parameter(s) {', '.join(unknown)}")


def parameter_values(node: Node, prefix: str = "") -> dict[str, Any]:
    """Current values of the node's parameters under `prefix` as a flat dict."""
    values = {}
    for name, parameter in node._parameters.items():  # rclpy keeps declared parameters here
        if not prefix or name == prefix or name.startswith(prefix + "."):
            value = parameter.value
            values[name] = (
                list(value)
                if isinstance(value, (tuple, list)) or hasattr(value, "tolist")
                else value
            )
    values.pop("use_sim_time", None)
    return values


def validate_changes_with(
    node: Node,
    build: Callable[[dict[str, Any]], Any],
    on_accept: Callable[[Any], None] | None = None,
) -> None:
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


def typed_parameters(defaults: Mapping[str, Any], values: Mapping[str, Any]) -> list[Parameter]:
    """`values` as rclpy Parameters (a node's `parameter_overrides`) whose types match the
    declared `defaults` (1 -> 1.0 for a float; a tuple as a list)."""
    out = []
    for name, value in values.items():
        default = defaults.get(name)
        if isinstance(default, float) and isinstance(value, int) and not isinstance(value, bool):
            value = float(value)
        if isinstance(value, tuple):
            value = list(value)
        out.append(Parameter(name, value=value))
    return out
