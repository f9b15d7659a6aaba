"""A short scenario file, and the per-tick messages of a recording as their bytes, topic by
topic: what "bit-identical" compares when a run with an extra reader (the live view, the state
publisher) is set beside the same run without it."""

from __future__ import annotations

from pathlib import Path

import yaml
from mcap.reader import make_reader

from pliobot_msgs_py.ros import contract


def per_tick_bytes(record) -> dict[str, list[bytes]]:
    """{topic: [CDR bytes, in log-time order]} of every per-tick topic of `record`."""
    wanted = {t.name for t in contract.PER_TICK_TOPICS}
    out: dict[str, list[bytes]] = {name: [] for name in wanted}
    with open(record, "rb") as stream:
        for _, channel, message in make_reader(stream).iter_messages(log_time_order=True):
            if channel.topic in wanted:
                out[channel.topic].append(bytes(message.data))
    return out


def short_scenario_file(tmp_path, name="short", duration_s=0.3) -> Path:
    """A trot, quintic, yaw-schedule scenario of `duration_s` (a 10 deg step at 0.1 s), written
    to `tmp_path/name.yaml`."""
    path = tmp_path / f"{name}.yaml"
    path.write_text(
        yaml.safe_dump(
            {
                "duration_s": duration_s,
                "controller": {"gait": "trot", "trajectory": "quintic"},
                "mission": {"mode": "yaw_schedule", "yaw_schedule_deg": [[0.0, 0.0], [0.1, 10.0]]},
            }
        )
    )
    return path
