"""MCAP `ros2msg` schema text for the contract's types, built from the `.msg` files the wheels ship.

Format as rosbag2 writes it (ros2/rosbag2/docs/message_definition_encoding.md): the top-level
definition first, then every dependency once, each preceded by a line of 80 `=` and a line
`MSG: pkg/msg/Type`. Foxglove and `mcap_ros2`'s decoder read exactly this.
"""

from __future__ import annotations

import functools
import os
import re
import sys
from pathlib import Path

SEPARATOR = "=" * 80
PRIMITIVES = frozenset(
    {
        "bool",
        "byte",
        "char",
        "float32",
        "float64",
        "int8",
        "uint8",
        "int16",
        "uint16",
        "int32",
        "uint32",
        "int64",
        "uint64",
        "string",
        "wstring",
    }
)
_FIELD_TYPE = re.compile(r"^\s*([A-Za-z0-9_/]+)")


class SchemaError(LookupError):
    """A message definition cannot be found or parsed."""


def _share_dirs() -> list[Path]:
    dirs = [Path(sys.prefix) / "share"]
    for prefix in os.environ.get("AMENT_PREFIX_PATH", "").split(os.pathsep):
        if prefix:
            dirs.append(Path(prefix) / "share")
    return dirs


def _split(type_name: str) -> tuple[str, str]:
    parts = type_name.split("/")
    if len(parts) == 3 and parts[1] == "msg":
        return parts[0], parts[2]
    if len(parts) == 2:
        return parts[0], parts[1]
    raise SchemaError(f"not a message type name: {type_name!r} (expected pkg/msg/Type)")


@functools.cache
def message_definition(type_name: str) -> str:
    """The text of `pkg/msg/Type.msg` as shipped, comments included."""
    package, name = _split(type_name)
    for share in _share_dirs():
        path = share / package / "msg" / f"{name}.msg"
        if path.is_file():
            return path.read_text(encoding="utf-8")
    raise SchemaError(f"no {package}/msg/{name}.msg under {', '.join(map(str, _share_dirs()))}")


def _dependencies(package: str, text: str) -> list[str]:
    """Complex field types of a definition, in order of first use, as pkg/msg/Type."""
    found: list[str] = []
    for line in text.splitlines():
        line = line.split("#", 1)[0].strip()
        if not line:
            continue
        match = _FIELD_TYPE.match(line)
        if match is None:
            continue
        base = re.sub(r"<=\d+$", "", match.group(1))  # bounded string<=N
        if base in PRIMITIVES:  # constants (`byte OK=0`) are primitives too
            continue
        dep_package, dep_name = base.split("/", 1) if "/" in base else (package, base)
        full = f"{dep_package}/msg/{dep_name.split('/')[-1]}"
        if full not in found:
            found.append(full)
    return found


@functools.cache
def ros2msg_schema(type_name: str) -> str:
    """The complete `ros2msg` definition of `type_name` with its dependencies, depth first."""
    package, name = _split(type_name)
    top = f"{package}/msg/{name}"
    ordered: list[str] = []

    def visit(full: str) -> None:
        pkg, _ = _split(full)
        for dep in _dependencies(pkg, message_definition(full)):
            if dep not in ordered and dep != top:
                ordered.append(dep)
                visit(dep)

    visit(top)
    parts = [message_definition(top).rstrip("\n")]
    for dep in ordered:
        parts.append(f"{SEPARATOR}\nMSG: {dep}\n{message_definition(dep).rstrip(chr(10))}")
    return "\n".join(parts) + "\n"
