"""scripts/build_tf2_msgs.py: tf2_msgs/msg/TFMessage generated and compiled from the ROS wheels'
own rosidl generators, into a prefix of its own here (the bootstrap builds it into the venv).

The built package, imported from that prefix alone in a new interpreter, gives an rclpy
publisher of /tf whose announced type and hash are Jazzy's (pliobot_msgs_py.ros.rosbag2_metadata
computes the hash independently), and decodes the project's CDR packing of a TFMessage to the
transforms it packed. `--check` says whether the running environment has it.
"""

from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path

from pliobot_msgs_py.ros.rosbag2_metadata import type_hash
from pliobot_msgs_py.ros.tf_message import TF_MESSAGE_TYPE

ROOT = Path(__file__).resolve().parents[1]
SCRIPT = ROOT / "scripts" / "build_tf2_msgs.py"

PROBE = """
import json, sys
import rclpy
import tf2_msgs
from tf2_msgs.msg import TFMessage
from rclpy.serialization import deserialize_message
from pliobot_msgs_py.ros.tf_message import tf_message_cdr
from pliobot_sim.model.frames import Transform
rclpy.init()
node = rclpy.create_node("tf2_msgs_build_probe")
node.create_publisher(TFMessage, "/tf", 10)
(info,) = node.get_publishers_info_by_topic("/tf")
t = Transform("world", "base_link", (1.0, -2.0, 0.5), (0.0, 0.0, 0.6, 0.8))
msg = deserialize_message(tf_message_cdr([t], 3_000_000_007), TFMessage)
(got,) = msg.transforms
v, r = got.transform.translation, got.transform.rotation
print(json.dumps({
    "file": tf2_msgs.__file__,
    "type": info.topic_type,
    "hash": str(info.topic_type_hash),
    "frames": [got.header.frame_id, got.child_frame_id],
    "stamp": [got.header.stamp.sec, got.header.stamp.nanosec],
    "values": [v.x, v.y, v.z, r.x, r.y, r.z, r.w],
}))
node.destroy_node()
rclpy.shutdown()
"""


def test_the_built_tf2_msgs_publishes_jazzys_tfmessage(tmp_path):
    prefix = tmp_path / "prefix"
    built = subprocess.run(
        [sys.executable, str(SCRIPT), "--prefix", str(prefix)],
        capture_output=True,
        text=True,
        timeout=600,
    )
    assert built.returncode == 0, built.stderr[-3000:]
    assert f"type hash {type_hash(TF_MESSAGE_TYPE)}" in built.stdout
    site = prefix / "lib" / f"python{sys.version_info.major}.{sys.version_info.minor}"
    site = site / "site-packages"
    assert (prefix / "share" / "tf2_msgs" / "msg" / "TFMessage.json").is_file()
    env = dict(os.environ)
    env["PYTHONPATH"] = os.pathsep.join([str(site), str(ROOT)])
    env["LD_LIBRARY_PATH"] = os.pathsep.join([str(prefix / "lib"), env.get("LD_LIBRARY_PATH", "")])
    probe = subprocess.run(
        [sys.executable, "-c", PROBE], capture_output=True, text=True, env=env, timeout=600
    )
    assert probe.returncode == 0, probe.stderr[-3000:]
    seen = json.loads(probe.stdout.strip().splitlines()[-1])
    assert Path(seen["file"]).is_relative_to(site)
    assert seen["type"] == TF_MESSAGE_TYPE
    assert seen["hash"] == type_hash(TF_MESSAGE_TYPE)
    assert seen["frames"] == ["world", "base_link"]
    assert seen["stamp"] == [3, 7]
    assert seen["values"] == [1.0, -2.0, 0.5, 0.0, 0.0, 0.6, 0.8]
    checked = subprocess.run(
        [sys.executable, str(SCRIPT), "--check"], capture_output=True, text=True, env=env
    )
    assert checked.returncode == 0 and str(site) in checked.stdout, checked.stderr
