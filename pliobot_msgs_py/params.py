"""ROS parameter YAML files as plain dictionaries and typed dataclasses, with no ROS import.

The files in `config/` are ordinary ROS 2 parameter files (`--ros-args --params-file`):

    /**:                      # or a node name
      ros__parameters:
        piezo:
          length_m: 0.012

Nested mappings flatten to dotted parameter names (`piezo.length_m`), exactly as rclpy
declares them. The pure cores read the same files through `load_params`, so a core
under test and a node in a graph see the same numbers.
"""

from __future__ import annotations

import dataclasses
import math
import types
import typing
from pathlib import Path
from typing import Any, Iterable, Mapping

import yaml

from pliobot_msgs_py.share import config_dir

CONFIG_DIR = config_dir()
"""The project's `config/` folder: the checkout's, or the installed share directory
(pliobot_msgs_py.share says where it looks)."""


class ParameterError(ValueError):
    """A parameter is unknown, missing, of the wrong type or out of its allowed range."""


def flatten(tree: Mapping[str, Any], prefix: str = "") -> dict[str, Any]:
    """Nested mapping -> {dotted.name: value}; lists and scalars are leaves."""
    flat: dict[str, Any] = {}
    for key, value in tree.items():
        name = f"{prefix}{key}"
        if isinstance(value, Mapping):
            flat.update(flatten(value, name + "."))
        else:
            flat[name] = value
    return flat


def load_params(paths: Iterable[Path | str] | Path | str, node_name: str = "/**") -> dict[str, Any]:
    """Read ROS parameter files and return the flat parameters that apply to `node_name`.

    Sections `/**` apply to every node; a section named after the node (with or without a
    leading slash) applies to it alone and wins. Later files override earlier ones.
    """
    if isinstance(paths, (str, Path)):
        paths = [paths]
    merged: dict[str, Any] = {}
    bare = node_name.lstrip("/")
    for path in paths:
        path = Path(path)
        with path.open("r", encoding="utf-8") as stream:
            document = yaml.safe_load(stream) or {}
        if not isinstance(document, Mapping):
            raise ParameterError(f"{path}: top level must be a mapping of node names")
        sections = []
        for key, body in document.items():
            if not isinstance(body, Mapping) or "ros__parameters" not in body:
                raise ParameterError(f"{path}: section {key!r} has no 'ros__parameters' mapping")
            if key == "/**":
                sections.insert(0, body["ros__parameters"])
            elif key.lstrip("/") == bare:
                sections.append(body["ros__parameters"])
        for section in sections:
            merged.update(flatten(section or {}))
    return merged


def config_files(*names: str) -> list[Path]:
    """Paths of `config/<name>.yaml`, refusing names that do not exist."""
    paths = [CONFIG_DIR / f"{name}.yaml" for name in names]
    missing = [str(p) for p in paths if not p.is_file()]
    if missing:
        raise ParameterError(f"missing config file(s): {', '.join(missing)}")
    return paths


def section(params: Mapping[str, Any], prefix: str) -> dict[str, Any]:
    """The parameters under `prefix.` with the prefix stripped."""
    head = prefix + "."
    return {k[len(head):]: v for k, v in params.items() if k.startswith(head)}


def _coerce(name: str, value: Any, annotation: Any) -> Any:
    origin = typing.get_origin(annotation)
    if annotation is float:
        if isinstance(value, bool) or not isinstance(value, (int, float)):
            raise ParameterError(f"parameter '{name}' must be a number, got {value!r}")
        value = float(value)
        if not math.isfinite(value):
            raise ParameterError(f"parameter '{name}' must be finite, got {value!r}")
        return value
    if annotation is int:
        if isinstance(value, bool) or not isinstance(value, int):
            raise ParameterError(f"parameter '{name}' must be an integer, got {value!r}")
        return value
    if annotation is bool:
        if not isinstance(value, bool):
            raise ParameterError(f"parameter '{name}' must be true or false, got {value!r}")
        return value
    if annotation is str:
        if not isinstance(value, str):
            raise ParameterError(f"parameter '{name}' must be a string, got {value!r}")
        return value
    if origin in (tuple, list):
        if not isinstance(value, (list, tuple)):
            raise ParameterError(f"parameter '{name}' must be a list, got {value!r}")
        (item_type, *_) = typing.get_args(annotation) or (float,)
        items = [_coerce(f"{name}[{i}]", v, item_type) for i, v in enumerate(value)]
        return tuple(items) if origin is tuple else items
    if origin in (typing.Union, types.UnionType):
        errors = []
        for option in typing.get_args(annotation):
            try:
                return _coerce(name, value, option)
            except ParameterError as error:
                errors.append(str(error))
        raise ParameterError("; ".join(errors))
    return value


def from_params(cls: type, params: Mapping[str, Any], prefix: str = "", strict: bool = True):
    """Build dataclass `cls` from flat parameters under `prefix`.

    Missing fields take the dataclass default; unknown keys are refused (when `strict`),
    naming the key. Types are checked against the annotations. Range checks belong to the
    dataclass's own `__post_init__`, which should raise `ParameterError` naming the field.
    """
    values = section(params, prefix) if prefix else dict(params)
    hints = typing.get_type_hints(cls)
    fields = {f.name: f for f in dataclasses.fields(cls) if f.init}
    unknown = sorted(k for k in values if k not in fields)
    if strict and unknown:
        where = f"{prefix}." if prefix else ""
        raise ParameterError(
            f"unknown parameter(s) {', '.join(where + k for k in unknown)}; "
            f"known: {', '.join(sorted(fields))}"
        )
    kwargs = {}
    for name in fields:
        if name in values:
            full = f"{prefix}.{name}" if prefix else name
            kwargs[name] = _coerce(full, values[name], hints[name])
    try:
        return cls(**kwargs)
    except TypeError as error:  # a field without default is missing
        raise ParameterError(f"{cls.__name__} from '{prefix}': {error}") from None
    except ParameterError as error:  # name the parameter as the file and ROS spell it
        message = str(error)
        if prefix:
            for name in fields:
                message = message.replace(f"parameter '{name}'", f"parameter '{prefix}.{name}'")
        raise ParameterError(message) from None


def require_range(name: str, value: float, low: float | None = None, high: float | None = None,
                  *, low_open: bool = False) -> None:
    """Raise ParameterError naming `name` unless low <= value <= high (low < value if low_open).

    NaN and infinities are always refused.
    """
    if isinstance(value, bool) or not isinstance(value, (int, float)) or not math.isfinite(value):
        raise ParameterError(f"parameter '{name}' = {value!r} must be a finite number")
    too_low = low is not None and (value <= low if low_open else value < low)
    too_high = high is not None and value > high
    if too_low or too_high:
        lo = "-inf" if low is None else f"{low:g}"
        hi = "inf" if high is None else f"{high:g}"
        bracket = "(" if low_open else "["
        raise ParameterError(f"parameter '{name}' = {value!r} is outside {bracket}{lo}, {hi}]")


def require_finite(name: str, value) -> float:
    """`value` as a float; ParameterError naming the argument if it is NaN or infinite."""
    value = float(value)
    if not math.isfinite(value):
        raise ParameterError(f"argument '{name}' must be finite, got {value!r}")
    return value


def require_positive(name: str, value) -> float:
    """`value` as a finite float > 0; ParameterError naming the argument otherwise."""
    value = require_finite(name, value)
    require_range(name, value, 0.0, low_open=True)
    return value
