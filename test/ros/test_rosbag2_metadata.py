"""Channel metadata as rosbag2 writes it (pliobot_msgs_py.ros.rosbag2_metadata), against rosbag2's
own serialisation and the MCAP `ros2` profile's required fields (mcap.dev's format registry:
header profile `ros2`; channel message encoding `cdr` and metadata `offered_qos_profiles`, a
required string; schema encoding `ros2msg` or `ros2idl`).
"""

from __future__ import annotations

import time

import pytest
import rclpy
import yaml
from mcap.reader import make_reader
from rclpy.qos import (
    DurabilityPolicy,
    HistoryPolicy,
    LivelinessPolicy,
    QoSProfile,
    ReliabilityPolicy,
)

from pliobot_msgs_py.mcap_io import McapTopicWriter
from pliobot_msgs_py.ros import contract
from pliobot_msgs_py.ros import rosbag2_metadata as meta
from pliobot_msgs_py.ros.tf_message import TF_MESSAGE_TYPE, TF_QOS, TF_STATIC_QOS

# rosbag2's serialisation of QoS keep_last 1, reliable, volatile, default durations and liveliness,
# as its metadata tests print it (ros2/rosbag2 pull request 1476, the change to rmw names).
ROSBAG2_EXAMPLE = (
    "- history: keep_last\n  depth: 1\n  reliability: reliable\n  durability: volatile\n"
    "  deadline:\n    sec: 0\n    nsec: 0\n  lifespan:\n    sec: 0\n    nsec: 0\n"
    "  liveliness: system_default\n  liveliness_lease_duration:\n    sec: 0\n    nsec: 0\n"
    "  avoid_ros_namespace_conventions: false"
)
INFINITE = {"sec": 9223372036, "nsec": 854775807}  # rmw's RMW_DURATION_INFINITE


def test_matches_rosbag2s_own_serialisation():
    profile = QoSProfile(
        history=HistoryPolicy.KEEP_LAST,
        depth=1,
        reliability=ReliabilityPolicy.RELIABLE,
        durability=DurabilityPolicy.VOLATILE,
    )
    assert meta.offered_qos_profiles([profile]) == ROSBAG2_EXAMPLE


def _decode(entry: dict) -> QoSProfile:
    """What rosbag2's decoder makes of one entry (rmw's *_from_str: the upper-cased enum names)."""
    return QoSProfile(
        history=HistoryPolicy[entry["history"].upper()],
        depth=entry["depth"],
        reliability=ReliabilityPolicy[entry["reliability"].upper()],
        durability=DurabilityPolicy[entry["durability"].upper()],
        liveliness=LivelinessPolicy[entry["liveliness"].upper()],
    )


@pytest.mark.parametrize("topic", contract.TOPICS, ids=lambda t: t.name)
def test_every_contract_topic_round_trips(topic):
    entries = yaml.safe_load(meta.offered_qos_profiles([topic.qos]))
    assert len(entries) == 1 and tuple(entries[0]) == meta.QOS_FIELDS
    assert _decode(entries[0]) == topic.qos
    for name in ("deadline", "lifespan", "liveliness_lease_duration"):
        assert entries[0][name] == {"sec": 0, "nsec": 0}  # rclpy's default: unspecified


def test_latched_topics_stay_latched():
    for qos in (contract.PATH.qos, contract.YAW_SETPOINT.qos, TF_STATIC_QOS):
        assert (
            yaml.safe_load(meta.offered_qos_profiles([qos]))[0]["durability"] == "transient_local"
        )
    assert yaml.safe_load(meta.offered_qos_profiles([TF_QOS]))[0]["durability"] == "volatile"


def test_live_publishers_as_discovery_reports_them(ros_context):
    node = rclpy.create_node("rosbag2_metadata_probe", context=ros_context)
    try:
        node.create_publisher(contract.PATH.msg_type, contract.PATH.name, contract.PATH.qos)
        deadline = time.monotonic() + 10.0
        infos = []
        while not infos and time.monotonic() < deadline:
            infos = node.get_publishers_info_by_topic(contract.PATH.name)
            time.sleep(0.05)
        (entry,) = yaml.safe_load(meta.offered_qos_profiles([i.qos_profile for i in infos]))
    finally:
        node.destroy_node()
    assert (entry["history"], entry["depth"]) == ("unknown", 0)  # discovery does not carry them
    assert (entry["reliability"], entry["durability"], entry["liveliness"]) == (
        "reliable",
        "transient_local",
        "automatic",
    )
    assert entry["deadline"] == entry["lifespan"] == entry["liveliness_lease_duration"] == INFINITE


def test_type_hashes_are_the_packages_and_tfmessages_is_computed_alike():
    for topic in contract.TOPICS:  # the algorithm, on every shipped type it did not read
        description = meta._description_file(topic.type_name)["type_description_msg"]
        assert meta.rihs01(description) == meta.type_hash(topic.type_name)
    tf_hash = meta.type_hash(TF_MESSAGE_TYPE)
    assert tf_hash.startswith("RIHS01_") and len(tf_hash) == len("RIHS01_") + 64
    print("tf2_msgs/msg/TFMessage", tf_hash)


def test_recording_has_the_ros2_profiles_required_fields(tmp_path):
    path = tmp_path / "run.mcap"
    with McapTopicWriter(path) as writer:
        for topic in contract.TOPICS:
            writer.add_topic(topic.name, topic.type_name, meta.offered_qos_profiles([topic.qos]))
    with open(path, "rb") as stream:
        reader = make_reader(stream)
        header, summary = reader.get_header(), reader.get_summary()
    assert header.profile == "ros2"
    assert {c.topic for c in summary.channels.values()} == set(contract.TOPICS_BY_NAME)
    for channel in summary.channels.values():
        assert channel.message_encoding == "cdr"
        qos = channel.metadata["offered_qos_profiles"]
        assert isinstance(qos, str) and qos
        assert _decode(yaml.safe_load(qos)[0]) == contract.TOPICS_BY_NAME[channel.topic].qos
        assert summary.schemas[channel.schema_id].encoding in ("ros2msg", "ros2idl")


def test_channel_metadata_and_the_rosbag2_record():
    data = meta.channel_metadata(contract.ODOM.type_name, [contract.ODOM.qos])
    assert set(data) == {"offered_qos_profiles", "topic_type_hash"}
    assert data["topic_type_hash"].startswith("RIHS01_")
    assert meta.rosbag2_metadata() == {"ROS_DISTRO": "jazzy"}  # the pinned ros-jazzy-* wheels
