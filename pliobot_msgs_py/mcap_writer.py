"""A chunked MCAP writer whose per-message cost is one struct pack: the recorder's hot path.

    writer = ChunkedMcapWriter(stream)            # an open binary file
    writer.start(profile="ros2", library="pliobot")
    schema = writer.register_schema(name, "ros2msg", text)
    channel = writer.register_channel(topic, "cdr", schema, metadata)
    writer.add_metadata(name, {"key": "value"})       # add_attachment(...) likewise
    writer.add_message(channel, log_time_ns, data, publish_time_ns, sequence)
    writer.finish()                               # the summary and the footer; the caller closes

The file is the one `mcap.writer.Writer` writes with its defaults (1 MiB chunks, zstd, every
index, schemas and channels repeated in the summary, statistics, summary offsets, CRCs of the
chunks and the summary), byte for byte (test/ros/test_mcap_writer.py holds the two to it), so
every MCAP reader, Foxglove and `mcap_ros2` read it as before. What differs is the cost: the
library builds a Message record object and writes its fields one by one into a BytesIO (about
13 us a message on this machine, most of the recorder's time); here a message is one
`struct.pack` of its 31-byte record header appended to the chunk's bytearray, and each chunk's
message indexes are packed in one call when the chunk closes. The records outside the hot path
(header, schemas, channels, metadata, chunks, the summary's records) are written by the
library's own record classes.

The record layouts are those of the MCAP specification (mcap.dev/spec): a record is an opcode
byte, a u64 length and its fields, little-endian; a Message is channel id u16, sequence u32, log
time u64, publish time u64 and the data; a Message Index is channel id u16, then a u32 byte
length of (log time u64, offset u64) pairs, offsets counted from the start of the chunk's
uncompressed records.
"""

from __future__ import annotations

import struct
import zlib
from collections import defaultdict
from typing import IO

import zstandard
from mcap.data_stream import RecordBuilder
from mcap.opcode import Opcode
from mcap.records import (
    Attachment,
    AttachmentIndex,
    Channel,
    Chunk,
    ChunkIndex,
    DataEnd,
    Footer,
    Header,
    Metadata,
    MetadataIndex,
    Schema,
    Statistics,
    SummaryOffset,
)

MAGIC = b"\x89MCAP0\r\n"
"""The eight bytes that open and close an MCAP file (version 0)."""

CHUNK_SIZE_BYTES = 1024 * 1024
"""A chunk closes once its uncompressed records pass this size (the mcap library's default)."""

_MESSAGE_HEAD = struct.Struct("<BQHIQQ")  # opcode, record length, channel, sequence, log, publish
_MESSAGE_FIELDS_BYTES = 2 + 4 + 8 + 8  # the Message record's fields before its data
_INDEX_HEAD = struct.Struct("<BQHI")  # opcode, record length, channel, entries' byte length
_FOOTER_HEAD = struct.Struct("<BQQQ")  # opcode, record length, summary start, summary offsets


class ChunkedMcapWriter:
    """MCAP with messages in zstd chunks; see the module docstring. Not thread-safe."""

    def __init__(self, stream: IO[bytes], chunk_size_bytes: int = CHUNK_SIZE_BYTES):
        self._stream = stream
        self._chunk_size = chunk_size_bytes
        self._schemas: dict[int, Schema] = {}
        self._channels: dict[int, Channel] = {}
        self._chunk_indexes: list[ChunkIndex] = []
        self._metadata_indexes: list[MetadataIndex] = []
        self._attachment_indexes: list[AttachmentIndex] = []
        self._counts: dict[int, int] = defaultdict(int)  # messages per channel, in first-seen order
        self._message_count = 0
        self._start_ns = self._end_ns = 0
        self._metadata_count = 0
        # the open chunk: its records, its messages' (log time, offset) per channel, its times
        self._chunk = bytearray()
        self._chunk_entries: dict[int, list[int]] = {}
        self._chunk_messages = 0
        self._chunk_start_ns = self._chunk_end_ns = 0

    # -- the data section --------------------------------------------------------------------

    def start(self, profile: str = "", library: str = "") -> None:
        self._stream.write(MAGIC)
        self._write_records(Header(profile, library))

    def register_schema(self, name: str, encoding: str, data: bytes) -> int:
        """A schema (id 1, 2, ... in order), written into the open chunk and the summary."""
        schema_id = len(self._schemas) + 1
        schema = self._schemas[schema_id] = Schema(
            id=schema_id, data=data, encoding=encoding, name=name
        )
        self._chunk += _records(schema)
        self._maybe_close_chunk()
        return schema_id

    def register_channel(
        self,
        topic: str,
        message_encoding: str,
        schema_id: int,
        metadata: dict[str, str] | None = None,
    ) -> int:
        """A channel (id 1, 2, ... in order), written into the open chunk and the summary."""
        channel_id = len(self._channels) + 1
        channel = self._channels[channel_id] = Channel(
            id=channel_id,
            topic=topic,
            message_encoding=message_encoding,
            schema_id=schema_id,
            metadata=dict(metadata or {}),
        )
        self._chunk += _records(channel)
        self._maybe_close_chunk()
        return channel_id

    def add_metadata(self, name: str, data: dict[str, str]) -> None:
        """A Metadata record in the data section (between chunks), indexed in the summary."""
        offset = self._stream.tell()
        record = _records(Metadata(name=name, metadata=data))
        self._stream.write(record)
        self._metadata_count += 1
        self._metadata_indexes.append(MetadataIndex(offset=offset, length=len(record), name=name))

    def add_attachment(
        self, create_time: int, log_time: int, name: str, media_type: str, data: bytes
    ) -> None:
        """An Attachment record in the data section (between chunks), indexed in the summary."""
        offset = self._stream.tell()
        record = _records(
            Attachment(
                create_time=create_time,
                log_time=log_time,
                name=name,
                media_type=media_type,
                data=data,
            )
        )
        self._stream.write(record)
        self._attachment_indexes.append(
            AttachmentIndex(
                offset=offset,
                length=len(record),
                create_time=create_time,
                log_time=log_time,
                data_size=len(data),
                name=name,
                media_type=media_type,
            )
        )

    def add_message(
        self, channel_id: int, log_time: int, data: bytes, publish_time: int, sequence: int = 0
    ) -> None:
        """One message into the open chunk (`data` bytes-like; the times u64 nanoseconds)."""
        if self._message_count == 0:
            self._start_ns = log_time
        elif log_time < self._start_ns:
            self._start_ns = log_time
        if log_time > self._end_ns:
            self._end_ns = log_time
        self._counts[channel_id] += 1
        self._message_count += 1
        chunk = self._chunk
        if self._chunk_messages == 0:
            self._chunk_start_ns = log_time
        elif log_time < self._chunk_start_ns:
            self._chunk_start_ns = log_time
        if log_time > self._chunk_end_ns:
            self._chunk_end_ns = log_time
        entries = self._chunk_entries.get(channel_id)
        if entries is None:
            entries = self._chunk_entries[channel_id] = []
        entries += (log_time, len(chunk))
        self._chunk_messages += 1
        chunk += _MESSAGE_HEAD.pack(
            Opcode.MESSAGE,
            _MESSAGE_FIELDS_BYTES + len(data),
            channel_id,
            sequence,
            log_time,
            publish_time,
        )
        chunk += data
        if len(chunk) > self._chunk_size:
            self._close_chunk()

    def _maybe_close_chunk(self) -> None:
        if len(self._chunk) > self._chunk_size:
            self._close_chunk()

    def _close_chunk(self) -> None:
        """Write the open chunk (if it holds a message) and its message indexes."""
        if self._chunk_messages == 0:
            return
        records = bytes(self._chunk)
        compressed = zstandard.compress(records)
        chunk = Chunk(
            compression="zstd",
            data=compressed,
            message_start_time=self._chunk_start_ns,
            message_end_time=self._chunk_end_ns,
            uncompressed_crc=zlib.crc32(records),
            uncompressed_size=len(records),
        )
        chunk_offset = self._stream.tell()
        chunk_record = _records(chunk)
        self._stream.write(chunk_record)
        index_start = self._stream.tell()
        offsets, indexes = {}, []
        length = 0
        for channel_id, entries in self._chunk_entries.items():
            offsets[channel_id] = index_start + length
            body = struct.pack(f"<{len(entries)}Q", *entries)
            indexes.append(
                _INDEX_HEAD.pack(Opcode.MESSAGE_INDEX, 2 + 4 + len(body), channel_id, len(body))
            )
            indexes.append(body)
            length += _INDEX_HEAD.size + len(body)
        self._stream.write(b"".join(indexes))
        self._chunk_indexes.append(
            ChunkIndex(
                message_start_time=chunk.message_start_time,
                message_end_time=chunk.message_end_time,
                chunk_start_offset=chunk_offset,
                chunk_length=len(chunk_record),
                message_index_offsets=offsets,
                message_index_length=length,
                compression="zstd",
                compressed_size=len(compressed),
                uncompressed_size=len(records),
            )
        )
        self._chunk = bytearray()
        self._chunk_entries = {}
        self._chunk_messages = 0
        self._chunk_start_ns = self._chunk_end_ns = 0

    # -- the summary -------------------------------------------------------------------------

    def finish(self) -> None:
        """Close the open chunk, end the data section, write the summary, its offsets and the
        footer (with the summary's CRC) and the closing magic. The caller closes the stream."""
        self._close_chunk()
        self._write_records(DataEnd(0))
        summary_start = self._stream.tell()
        statistics = Statistics(
            attachment_count=len(self._attachment_indexes),
            channel_count=len(self._channels),
            channel_message_counts=self._counts,
            chunk_count=len(self._chunk_indexes),
            message_count=self._message_count,
            metadata_count=self._metadata_count,
            message_start_time=self._start_ns,
            message_end_time=self._end_ns,
            schema_count=len(self._schemas),
        )
        groups = (
            (Opcode.SCHEMA, list(self._schemas.values())),
            (Opcode.CHANNEL, list(self._channels.values())),
            (Opcode.STATISTICS, [statistics]),
            (Opcode.CHUNK_INDEX, self._chunk_indexes),
            (Opcode.ATTACHMENT_INDEX, self._attachment_indexes),
            (Opcode.METADATA_INDEX, self._metadata_indexes),
        )
        summary, offsets = [], []
        position = summary_start
        for opcode, records in groups:
            group = _records(*records)
            summary.append(group)
            offsets.append(
                SummaryOffset(group_opcode=opcode, group_start=position, group_length=len(group))
            )
            position += len(group)
        offsets_start = position
        summary.append(_records(*offsets))
        data = b"".join(summary)
        crc = zlib.crc32(
            _FOOTER_HEAD.pack(Opcode.FOOTER, 8 + 8 + 4, summary_start, offsets_start),
            zlib.crc32(data),
        )
        self._stream.write(data)
        self._write_records(
            Footer(summary_start=summary_start, summary_offset_start=offsets_start, summary_crc=crc)
        )
        self._stream.write(MAGIC)

    def _write_records(self, *records) -> None:
        self._stream.write(_records(*records))


def _records(*records) -> bytes:
    """The bytes of mcap.records objects, each serialised by its own `write`."""
    builder = RecordBuilder()
    for record in records:
        record.write(builder)
    return builder.end()


__all__ = ["CHUNK_SIZE_BYTES", "ChunkedMcapWriter", "MAGIC"]
