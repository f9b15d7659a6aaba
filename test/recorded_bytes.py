"""The per-tick messages of a recording as their bytes, topic by topic: what "bit-identical"
compares when a run with an extra reader (the live view, the state publisher) is set beside the
same run without it."""

from __future__ import annotations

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
