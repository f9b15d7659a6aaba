"""The Foxglove layout shipped in docs/foxglove/ names only what a recording holds.

Every panel in the split tree is configured and every configuration is placed; every topic a panel
reads is a contract topic (pliobot_msgs_py.ros.contract) or one of the visual ones (/tf, /tf_static,
/robot_description, /pliobot/scene); every plotted message path resolves, field by field, on the
message type's own definition (rosidl's field types), ending on a number.
"""

from __future__ import annotations

import importlib
import json
import re
from pathlib import Path

import pytest

from pliobot_msgs_py.ros import contract
from pliobot_msgs_py.ros.scene import ROBOT_DESCRIPTION_TOPIC, SCENE_TOPIC, SCENE_TYPE
from pliobot_msgs_py.ros.tf_message import TF_STATIC_TOPIC, TF_TOPIC

LAYOUT = Path(__file__).resolve().parents[2] / "docs" / "foxglove" / "pliobot.json"
VISUAL_TOPICS = {TF_TOPIC, TF_STATIC_TOPIC, ROBOT_DESCRIPTION_TOPIC, SCENE_TOPIC}
NUMBERS = {
    "double",
    "float",
    "int8",
    "uint8",
    "int16",
    "uint16",
    "int32",
    "uint32",
    "int64",
    "uint64",
}


@pytest.fixture(scope="module")
def layout() -> dict:
    return json.loads(LAYOUT.read_text(encoding="utf-8"))


def _leaves(node) -> list[str]:
    if isinstance(node, str):
        return [node]
    assert node["direction"] in ("row", "column") and 0 < node["splitPercentage"] < 100
    return _leaves(node["first"]) + _leaves(node["second"])


def _topics(layout) -> set[str]:
    found = set()
    for panel_id, config in layout["configById"].items():
        kind = panel_id.split("!")[0]
        if kind == "3D":
            found |= set(config["topics"])
        elif kind == "Plot":
            found |= {series["value"].split(".")[0] for series in config["paths"]}
        elif kind in ("DiagnosticSummary", "DiagnosticStatusPanel"):
            found.add(config["topicToRender"])
    return found


def test_every_panel_is_placed_once_and_configured(layout):
    leaves = _leaves(layout["layout"])
    assert sorted(leaves) == sorted(layout["configById"]) and len(set(leaves)) == len(leaves)
    assert {key.split("!")[0] for key in leaves} == {
        "3D",
        "Plot",
        "DiagnosticSummary",
        "DiagnosticStatusPanel",
    }
    assert set(layout) == {"configById", "globalVariables", "userNodes", "playbackConfig", "layout"}


def test_topics_are_the_contracts_or_the_visual_ones(layout):
    topics = _topics(layout)
    unknown = topics - set(contract.TOPICS_BY_NAME) - VISUAL_TOPICS
    assert not unknown
    assert {
        ROBOT_DESCRIPTION_TOPIC,
        SCENE_TOPIC,
        contract.YAW.name,
        contract.YAW_SETPOINT.name,
        contract.FOOT_CONTACTS.name,
        contract.DIAGNOSTICS.name,
    } <= topics


def _message_class(type_name: str):
    package, _, name = type_name.split("/")
    return getattr(importlib.import_module(f"{package}.msg"), name)


def _resolve(msg_class, fields: list[str]) -> str:
    """The rosidl type of a dotted field path on msg_class, e.g. ['effort[0]'] -> 'double'."""
    kind = None
    for field in fields:
        match = re.fullmatch(r"(\w+)(\[(\d+)\])?", field)
        assert match, field
        types = msg_class.get_fields_and_field_types()
        assert match.group(1) in types, f"{msg_class.__name__} has no field {match.group(1)!r}"
        kind = types[match.group(1)]
        if match.group(2):
            element = re.fullmatch(r"sequence<(\w+)>|(\w+)\[\d+\]", kind)
            assert element, f"{field}: {kind} is not an array"
            kind = element.group(1) or element.group(2)
        if "/" in kind:
            msg_class = _message_class(kind.replace("/", "/msg/", 1))
    return kind


def test_plotted_paths_are_numeric_fields(layout):
    plotted = [
        s["value"]
        for key, c in layout["configById"].items()
        if key.startswith("Plot!")
        for s in c["paths"]
    ]
    assert len(plotted) == 6
    for path in plotted:
        topic, *fields = path.split(".")
        kind = _resolve(contract.TOPICS_BY_NAME[topic].msg_type, fields)
        assert kind in NUMBERS, (path, kind)


def test_scene_topic_type_exists():
    assert _message_class(SCENE_TYPE).__name__ == "MarkerArray"
