"""Writing contract topics to MCAP as rosbag2 does: profile `ros2`, `ros2msg` schemas, `cdr` data.

The writer takes already-serialised CDR bytes (what an rclpy subscription with `raw=True`
delivers), so recording never deserialises a message; it writes through
pliobot_msgs_py.mcap_writer (the mcap library's file, one pack a message). Reading back:
`read_ros2_messages` decodes through `mcap_ros2`'s decoder, the same one Foxglove's format
follows; `iter_raw_messages` gives the CDR bytes in mcap's log-time order without the library's
per-message objects (what the lab's readers use). A single message's fields are read from its
bytes by pliobot_msgs_py.cdr.
"""

from __future__ import annotations

import heapq
import struct
from collections import namedtuple
from collections.abc import Iterator
from pathlib import Path

import lz4.frame
import zstandard
from mcap.reader import make_reader

from pliobot_msgs_py.mcap_recover import reclaim
from pliobot_msgs_py.mcap_target import RECORDING, PartialFile, target_problem
from pliobot_msgs_py.mcap_writer import ChunkedMcapWriter
from pliobot_msgs_py.names import OFFERED_QOS_KEY, TYPE_HASH_KEY
from pliobot_msgs_py.schemas import ros2msg_schema


class McapTopicWriter:
    """An MCAP file of ROS 2 topics; register each topic once, then write raw CDR messages
    (zstd chunks, every index: pliobot_msgs_py.mcap_writer, the mcap library's file).

    It writes a temporary of its own beside `path` and renames it onto `path` once finished
    (pliobot_msgs_py.mcap_target.PartialFile): a writer killed at any moment leaves `path` as it
    was. ValueError of one line for a `path` mcap_target.target_problem refuses; the dead runs'
    temporaries beside it are reclaimed first (mcap_recover.reclaim; `reclaimed` says how)."""

    def __init__(self, path: str | Path):
        self.path = Path(path)
        problem = target_problem(self.path)
        if problem:
            raise ValueError(f"{self.path}: {problem}")
        self.reclaimed = reclaim(self.path)  # what dead runs left beside it, one line each
        self._partial = PartialFile(self.path, RECORDING)
        self.temporary = self._partial.path
        self._stream = self._partial.stream
        self._writer = ChunkedMcapWriter(self._stream)
        self._writer.start(profile="ros2", library="pliobot")
        self._schemas: dict[str, int] = {}
        self._channels: dict[str, int] = {}
        self._sequence: dict[str, int] = {}
        self.message_count: dict[str, int] = {}
        self._finished = False

    def add_topic(
        self, topic: str, type_name: str, qos_yaml: str = "", type_hash: str = ""
    ) -> None:
        """A channel of `type_name`; `qos_yaml` (its `offered_qos_profiles`, as
        pliobot_msgs_py.ros.rosbag2_metadata writes it) and `type_hash` (RIHS01) go in its
        metadata, as rosbag2's MCAP storage plugin puts them."""
        if topic in self._channels:
            return
        if type_name not in self._schemas:
            self._schemas[type_name] = self._writer.register_schema(
                name=type_name, encoding="ros2msg", data=ros2msg_schema(type_name).encode()
            )
        metadata = {OFFERED_QOS_KEY: qos_yaml} if qos_yaml else {}
        if type_hash:
            metadata[TYPE_HASH_KEY] = type_hash
        self._channels[topic] = self._writer.register_channel(
            topic=topic,
            message_encoding="cdr",
            schema_id=self._schemas[type_name],
            metadata=metadata,
        )
        self._sequence[topic] = 0
        self.message_count[topic] = 0

    def add_metadata(self, name: str, data: dict[str, str]) -> None:
        """An MCAP Metadata record (string keys and values) in the file."""
        self._writer.add_metadata(name, {str(k): str(v) for k, v in data.items()})

    def write(self, topic: str, data: bytes, log_time_ns: int, publish_time_ns: int | None = None):
        if self._finished:
            raise RuntimeError(f"{self.path}: write after finish")
        channel = self._channels.get(topic)
        if channel is None:
            raise KeyError(f"topic {topic!r} was not added to {self.path}")
        log_time_ns = int(log_time_ns)
        sequence = self._sequence[topic]
        self._writer.add_message(
            channel,
            log_time_ns,
            data,
            log_time_ns if publish_time_ns is None else int(publish_time_ns),
            sequence,
        )
        self._sequence[topic] = sequence + 1
        self.message_count[topic] += 1

    def finish(self) -> None:
        """Write the summary, then rename the complete file onto `path`; safe to call twice.
        An OSError (a full disk) leaves `path` as it was: `abandon` then removes the temporary."""
        if self._finished:
            return
        self._finished = True
        self._writer.finish()
        self._partial.commit()

    def abandon(self) -> str:
        """Give the file up after a failed write: close and remove its temporary (ours only),
        never `path`; returns what was done, for the error's message."""
        self._finished = True
        if self._partial.committed:
            return f"{self.path} was written"
        if self._partial.kept:
            return f"the complete recording is kept as {self.temporary}"
        if self._partial.discard():
            return f"removed the partial file {self.temporary.name}; {self.path} is as it was"
        return f"the partial file {self.temporary} is left; {self.path} is as it was"

    def __enter__(self):
        return self

    def __exit__(self, error_type, *_):
        if error_type is None:
            self.finish()
        else:  # a block that failed leaves `path` as it was
            self.abandon()


RawMessage = namedtuple("RawMessage", "channel log_time publish_time sequence data")
"""A message as recorded: its mcap Channel, times (ns), sequence and CDR bytes (a memoryview
into its chunk's records)."""

_RECORD_HEAD = struct.Struct("<BQ")  # opcode, record length
_MESSAGE_FIELDS = struct.Struct("<HIQQ")  # channel id, sequence, log time, publish time
_CHUNK_FIELDS = struct.Struct("<QQQI")  # start, end, uncompressed size, uncompressed CRC
_MESSAGE_OPCODE = 0x05


def iter_raw_messages(stream, summary, topics=None) -> Iterator[RawMessage]:
    """The messages of a finished, chunked MCAP file (`stream` seekable, `summary` its
    reader's get_summary()) in log-time order, ties in file order: the order of mcap's
    `iter_messages(log_time_order=True)`, read without its per-message record objects (about
    five times faster; a file without chunk indexes goes through mcap's reader). `topics`, if
    given, keeps only those. Chunks are read one at a time, in
    the order of their first log time, and a chunk's messages are merged with those still
    pending from earlier ones, so memory holds about one chunk's messages."""
    if not summary.chunk_indexes:  # no chunk index (an unchunked file): mcap's own reader
        stream.seek(0)
        for _, channel, message in make_reader(stream).iter_messages(
            topics=topics, log_time_order=True
        ):
            yield RawMessage(
                channel, message.log_time, message.publish_time, message.sequence, message.data
            )
        return
    wanted = {cid for cid, ch in summary.channels.items() if topics is None or ch.topic in topics}
    chunks = sorted(
        summary.chunk_indexes, key=lambda c: (c.message_start_time, c.chunk_start_offset)
    )
    pending: list = []  # (log time, chunk offset, record offset, ...)
    for k, index in enumerate(chunks):
        present = index.message_index_offsets  # the channels it holds (empty: not indexed)
        if not present or not wanted.isdisjoint(present):
            _push_chunk(stream, index, wanted, pending)
        if k + 1 < len(chunks):
            following = chunks[k + 1]
            bound = (following.message_start_time, following.chunk_start_offset, -1)
        else:
            bound = None
        while pending and (bound is None or pending[0][:3] < bound):
            log_time, _, _, channel_id, sequence, publish_time, data = heapq.heappop(pending)
            yield RawMessage(summary.channels[channel_id], log_time, publish_time, sequence, data)


def _push_chunk(stream, index, wanted, pending) -> None:
    """Decompress one chunk and push its wanted messages onto the heap `pending`."""
    stream.seek(index.chunk_start_offset)
    record = stream.read(index.chunk_length)
    offset = _RECORD_HEAD.size + _CHUNK_FIELDS.size
    _, _, size, _ = _CHUNK_FIELDS.unpack_from(record, _RECORD_HEAD.size)
    (name_length,) = struct.unpack_from("<I", record, offset)
    compression = bytes(record[offset + 4 : offset + 4 + name_length]).decode()
    offset += 4 + name_length
    (records_length,) = struct.unpack_from("<Q", record, offset)
    body = record[offset + 8 : offset + 8 + records_length]
    if compression == "zstd":
        body = zstandard.ZstdDecompressor().decompress(body, max_output_size=size)
    elif compression == "lz4":
        body = lz4.frame.decompress(body)
    elif compression:
        raise ValueError(
            f"chunk at {index.chunk_start_offset}: unknown compression {compression!r}"
        )
    view = memoryview(body)
    chunk_offset, position, end = index.chunk_start_offset, 0, len(body)
    head, fields, push = _RECORD_HEAD.unpack_from, _MESSAGE_FIELDS.unpack_from, heapq.heappush
    while position < end:
        opcode, length = head(body, position)
        start = position + _RECORD_HEAD.size
        if opcode == _MESSAGE_OPCODE:
            channel_id, sequence, log_time, publish_time = fields(body, start)
            if channel_id in wanted:
                push(
                    pending,
                    (
                        log_time,
                        chunk_offset,
                        position,
                        channel_id,
                        sequence,
                        publish_time,
                        view[start + _MESSAGE_FIELDS.size : start + length],
                    ),
                )
        position = start + length


def read_ros2_messages(path: str | Path, topics: list[str] | None = None) -> Iterator:
    """Decoded messages of an MCAP file: yields (topic, log_time_ns, message) in log-time order."""
    from mcap_ros2.decoder import DecoderFactory

    with open(path, "rb") as stream:
        reader = make_reader(stream, decoder_factories=[DecoderFactory()])
        for _schema, channel, message, decoded in reader.iter_decoded_messages(topics=topics):
            yield channel.topic, message.log_time, decoded


def message_counts(path: str | Path) -> dict[str, int]:
    """Messages per topic of a finished MCAP file, from its summary section (no decoding);
    ValueError naming the file if it is not one (a writer killed before finishing it)."""
    from mcap.exceptions import McapError

    try:
        with open(path, "rb") as stream:
            summary = make_reader(stream).get_summary()
    except McapError as error:
        raise ValueError(f"{path}: not a finished MCAP file ({error})") from None
    if summary is None or summary.statistics is None:
        return {}
    counts: dict[str, int] = {}
    for channel_id, count in summary.statistics.channel_message_counts.items():
        topic = summary.channels[channel_id].topic
        counts[topic] = counts.get(topic, 0) + count
    return counts
