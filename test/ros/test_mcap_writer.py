"""pliobot_msgs_py.mcap_writer writes the mcap library's file byte for byte, and its readers read
it.

The same operations go through `mcap.writer.Writer` (its defaults, zstd) and through
ChunkedMcapWriter: schemas and channels, metadata between messages, messages on several
channels with log times out of order, chunks closing mid-run (a small chunk size), a file
with no message; the two files must be equal, and mcap's seeking reader (summary, chunk and
message indexes) must give back every message.
"""

from __future__ import annotations

import io
import random

import pytest
from mcap.reader import make_reader
from mcap.writer import CompressionType, Writer

from pliobot_msgs_py.mcap_io import iter_raw_messages
from pliobot_msgs_py.mcap_writer import ChunkedMcapWriter


def _script(seed: int, messages: int):
    """A recorder-like sequence of writer calls: ("schema"|"channel"|"metadata"|"message", ...)."""
    rng = random.Random(seed)
    ops = [
        ("schema", "std_msgs/msg/Float64", "ros2msg", b"float64 data\n"),
        ("schema", "nav_msgs/msg/Odometry", "ros2msg", b"# a longer schema\n" * 20),
        ("channel", "/a", "cdr", 1, {"offered_qos_profiles": "- history: keep_last"}),
        ("channel", "/b", "cdr", 2, {}),
        ("metadata", "rosbag2", {"ros_distro": "jazzy"}),
    ]
    t = 0
    for k in range(messages):
        t += rng.choice((0, 1_000_000, 1_000_000, 3_000_000))
        late = t - rng.choice((0, 0, 0, 2_000_000))  # some arrive out of order
        channel = rng.choice((1, 1, 2))
        data = rng.randbytes(rng.choice((12, 300, 1200)))
        ops.append(("message", channel, max(late, 0), data, max(late, 0) + 7, k))
        if k == messages // 2:
            ops.append(("metadata", "pliobot", {"commit": "abc", "scenario_yaml": "x: 1\n"}))
            ops.append(("channel", "/late", "cdr", 1, {}))
            ops.append(("attachment", 5, t, "scene.txt", "text/plain", b"a scene"))
    return ops


def _write(writer, ops) -> None:
    writer.start(profile="ros2", library="pliobot")
    for op, *args in ops:
        if op == "schema":
            writer.register_schema(name=args[0], encoding=args[1], data=args[2])
        elif op == "channel":
            writer.register_channel(
                topic=args[0], message_encoding=args[1], schema_id=args[2], metadata=args[3]
            )
        elif op == "metadata":
            writer.add_metadata(args[0], args[1])
        elif op == "attachment":
            writer.add_attachment(*args)
        else:
            writer.add_message(
                channel_id=args[0],
                log_time=args[1],
                data=args[2],
                publish_time=args[3],
                sequence=args[4],
            )
    writer.finish()


def _both(ops, chunk_size: int) -> tuple[bytes, bytes]:
    library, ours = io.BytesIO(), io.BytesIO()
    _write(Writer(library, chunk_size=chunk_size, compression=CompressionType.ZSTD), ops)
    _write(ChunkedMcapWriter(ours, chunk_size_bytes=chunk_size), ops)
    return library.getvalue(), ours.getvalue()


@pytest.mark.parametrize(
    "messages, chunk_size",
    [(0, 1024 * 1024), (1, 1024 * 1024), (3000, 1024 * 1024), (3000, 20_000), (500, 1)],
)
def test_the_file_is_the_mcap_librarys_byte_for_byte(messages, chunk_size):
    library, ours = _both(_script(messages, messages), chunk_size)
    assert ours == library


def test_every_message_reads_back_through_the_indexes_in_log_time_order():
    ops = _script(7, 2000)
    _, ours = _both(ops, 20_000)
    reader = make_reader(io.BytesIO(ours))
    summary = reader.get_summary()
    sent = [op for op in ops if op[0] == "message"]
    assert summary.statistics.message_count == len(sent)
    assert len(summary.chunk_indexes) > 10  # the small chunk size closed many
    got = [
        (channel.id, message.log_time, message.data, message.sequence)
        for _, channel, message in reader.iter_messages(log_time_order=True)
    ]
    expected = sorted(((c, t, d, k) for _, c, t, d, _, k in sent), key=lambda m: m[1])
    assert sorted(got, key=lambda m: (m[1], m[3])) == sorted(expected, key=lambda m: (m[1], m[3]))
    assert [m[1] for m in got] == sorted(m[1] for m in got)
    assert {m.name for m in reader.iter_metadata()} == {"rosbag2", "pliobot"}
    assert [a.data for a in reader.iter_attachments()] == [b"a scene"]


@pytest.mark.parametrize("chunk_size", [1024 * 1024, 20_000, 1])
@pytest.mark.parametrize("topics", [None, ["/b"], ["/a", "/late"]])
def test_raw_messages_come_in_the_order_of_mcaps_reader(chunk_size, topics):
    """mcap_io.iter_raw_messages gives what mcap's reader gives with log_time_order=True, in its
    order (log time, ties in file order), across chunks whose times overlap."""
    _, ours = _both(_script(11, 3000), chunk_size)
    reader = make_reader(io.BytesIO(ours))
    expected = [
        (c.topic, m.log_time, m.publish_time, m.sequence, m.data)
        for _, c, m in reader.iter_messages(topics=topics, log_time_order=True)
    ]
    stream = io.BytesIO(ours)
    got = [
        (m.channel.topic, m.log_time, m.publish_time, m.sequence, bytes(m.data))
        for m in iter_raw_messages(stream, make_reader(stream).get_summary(), topics)
    ]
    assert got == expected and len(got) > 100


def test_a_file_without_chunks_is_read_through_mcaps_reader():
    stream = io.BytesIO()
    writer = Writer(stream, use_chunking=False)
    _write(writer, _script(5, 200))
    stream.seek(0)
    summary = make_reader(stream).get_summary()
    assert not summary.chunk_indexes and summary.statistics.message_count == 200
    assert len(list(iter_raw_messages(stream, summary))) == 200
