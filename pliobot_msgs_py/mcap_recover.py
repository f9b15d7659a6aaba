"""Recover a partial MCAP recording (a writer killed before it finished): every complete message.

    counts = recover_mcap("out/run.mcap.recording-4242.partial", "out/run.recovered.mcap")
    notes = reclaim("out/run.mcap")     # a dead run's temporaries of that target, each one line
    python -m pliobot_msgs_py.mcap_recover PARTIAL OUT

A recorder killed by SIGKILL (or a machine that lost power) leaves its temporary
(pliobot_msgs_py.mcap_target) without its summary and footer, so no seeking reader opens it. Its
data section is still a sequence of records, each an opcode byte, a u64 length and its body
(mcap.dev/spec), and the recorder writes each chunk whole: `recover_mcap` keeps the records that
are complete (their whole length is in the file; the walk stops at the first that is not, or at
the summary), reads them with the mcap library's sequential `StreamReader` (chunk CRCs checked,
so a chunk cut or damaged is left out whole) and writes a new, finished MCAP with the same header,
schemas, channels, metadata, attachments and every message of every complete chunk, through
pliobot_msgs_py.mcap_writer into a temporary renamed onto OUT. The messages of the chunk that was
still open in the killed writer's memory (at most `mcap_writer.CHUNK_SIZE_BYTES` of them) were
never written and are not recoverable. A finished file recovers to all of its messages.

`reclaim(target)` is what a run does before it records into `target`: a dead run's recording
temporary (lock free, pid gone: mcap_target.stale) is recovered into `STEM.recovered-PID.mcap`
beside it, then removed; a dead /tf rewrite's or recovery's temporary is removed, as what it was
made from is still there, complete. Nothing is removed before its data is elsewhere; a file that
exists is never overwritten; each step is said in one line.
"""

from __future__ import annotations

import argparse
import os
import struct
import sys
from pathlib import Path

from mcap.exceptions import EndOfFile, McapError
from mcap.opcode import Opcode
from mcap.records import Attachment, Channel, Header, Message, Metadata, Schema
from mcap.stream_reader import StreamReader

from pliobot_msgs_py.mcap_target import (
    ADDING_TF,
    RECORDING,
    RECOVERING,
    PartialFile,
    stale,
    target_problem,
)
from pliobot_msgs_py.mcap_writer import MAGIC, ChunkedMcapWriter

_RECORD_HEAD = struct.Struct("<BQ")  # opcode, record length (mcap.dev/spec, "Records")
BAD_INPUT_STATUS = 2
"""The command's exit status for a file it cannot recover or an output it must not write."""


def complete_length(stream) -> int:
    """The byte length of `stream`'s leading magic and complete data-section records: up to the
    first record cut short, or up to the data end (the summary, if any, is rebuilt, not read).
    ValueError if it does not start with the MCAP magic."""
    stream.seek(0, os.SEEK_END)
    size = stream.tell()
    stream.seek(0)
    if stream.read(len(MAGIC)) != MAGIC:
        raise ValueError("not an MCAP file (no magic at its start)")
    offset = len(MAGIC)
    while offset + _RECORD_HEAD.size <= size:
        stream.seek(offset)
        opcode, length = _RECORD_HEAD.unpack(stream.read(_RECORD_HEAD.size))
        end = offset + _RECORD_HEAD.size + length
        if end > size:
            break
        offset = end
        if opcode in (Opcode.DATA_END, Opcode.FOOTER):
            break
    return offset


class _Prefix:
    """The first `length` bytes of a binary stream, read from the start (what StreamReader
    reads, so it never sees a record cut short)."""

    def __init__(self, stream, length: int):
        self._stream, self._left = stream, length
        stream.seek(0)

    def read(self, n: int = -1) -> bytes:
        n = self._left if n is None or n < 0 else min(n, self._left)
        data = self._stream.read(n)
        self._left -= len(data)
        return data


def recover_mcap(partial: str | Path, out: str | Path) -> dict[str, int]:
    """Write every complete message of `partial` (and its schemas, channels, metadata and
    attachments) into a finished MCAP at `out` (module docstring); returns the messages per
    topic. ValueError if `partial` is not an MCAP file."""
    counts: dict[str, int] = {}
    with open(partial, "rb") as source, PartialFile(out, RECOVERING) as sink:
        records = StreamReader(
            _Prefix(source, complete_length(source)), validate_crcs=True, record_size_limit=None
        ).records
        writer = None
        schemas: dict[int, int] = {}
        channels: dict[int, tuple[int, str]] = {}
        while True:
            try:
                record = next(records)
            except (StopIteration, EndOfFile):
                break  # the last complete record
            except (McapError, ValueError, struct.error):
                break  # a chunk whose CRC or layout is wrong: nothing from it on is trusted
            if isinstance(record, Header):
                writer = ChunkedMcapWriter(sink.stream)
                writer.start(profile=record.profile, library=record.library)
            elif writer is None:
                raise ValueError(f"{partial}: not an MCAP file (no header record first)")
            elif isinstance(record, Schema) and record.id not in schemas:
                schemas[record.id] = writer.register_schema(
                    record.name, record.encoding, record.data
                )
            elif isinstance(record, Channel) and record.id not in channels:
                channels[record.id] = (
                    writer.register_channel(
                        record.topic,
                        record.message_encoding,
                        schemas.get(record.schema_id, 0),
                        dict(record.metadata),
                    ),
                    record.topic,
                )
            elif isinstance(record, Message) and record.channel_id in channels:
                channel, topic = channels[record.channel_id]
                writer.add_message(
                    channel, record.log_time, record.data, record.publish_time, record.sequence
                )
                counts[topic] = counts.get(topic, 0) + 1
            elif isinstance(record, Metadata):
                writer.add_metadata(record.name, dict(record.metadata))
            elif isinstance(record, Attachment):
                writer.add_attachment(
                    record.create_time,
                    record.log_time,
                    record.name,
                    record.media_type,
                    record.data,
                )
        if writer is None:
            raise ValueError(f"{partial}: not an MCAP file (no header record)")
        writer.finish()
        sink.commit()
    return counts


def recovered_path(target: str | Path, pid: int) -> Path:
    """`STEM.recovered-PID.mcap` beside `target`: where a dead run's recording is recovered."""
    target = Path(target)
    return target.with_name(f"{target.name.removesuffix('.mcap')}.recovered-{pid}.mcap")


def reclaim(target: str | Path) -> list[str]:
    """Recover or remove the temporaries dead runs left beside `target` (module docstring); one
    line each saying what was done."""
    notes = []
    for path, kind, pid in stale(target):
        if kind == RECORDING:
            out = recovered_path(target, pid)
            notes += reclaim(out)  # an earlier recovery of it, killed: its temporary
            if os.path.lexists(out):
                notes.append(f"left {path} of a dead run (pid {pid}): {out} exists already")
                continue
            try:
                counts = recover_mcap(path, out)
            except (OSError, ValueError) as error:
                notes.append(f"left {path} of a dead run (pid {pid}): cannot recover it ({error})")
                continue
            os.unlink(path)
            notes.append(
                f"recovered {sum(counts.values())} messages of a dead run (pid {pid}) into "
                f"{out}; removed its {path.name}"
            )
        elif kind in (ADDING_TF, RECOVERING):
            os.unlink(path)
            kept = (
                "the recording it added /tf to is kept, complete"
                if kind == ADDING_TF
                else "the file it recovered from is kept"
            )
            notes.append(f"removed {path} of a dead run (pid {pid}); {kept}")
    return notes


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(
        prog="python -m pliobot_msgs_py.mcap_recover",
        description="Write every complete message of a partial MCAP recording (a writer killed "
        "before it finished) into a new, finished MCAP file.",
    )
    parser.add_argument("partial", type=Path, help="the partial recording (left as it is)")
    parser.add_argument("out", type=Path, help="the recovered file to write (a new name)")
    args = parser.parse_args(argv)
    if not args.partial.is_file():
        print(f"mcap_recover: {args.partial}: not a regular file", file=sys.stderr)
        return BAD_INPUT_STATUS
    problem = target_problem(args.out, [("the partial recording", args.partial)])
    if problem is None and os.path.lexists(args.out):
        problem = "exists already; give a new file name"
    if problem:
        print(f"mcap_recover: {args.out}: {problem}", file=sys.stderr)
        return BAD_INPUT_STATUS
    try:
        counts = recover_mcap(args.partial, args.out)
    except (OSError, ValueError) as error:
        print(f"mcap_recover: {args.partial}: {error}", file=sys.stderr)
        return BAD_INPUT_STATUS
    print(f"recovered {sum(counts.values())} messages into {args.out}")
    for topic, n in sorted(counts.items()):
        print(f"  {topic}: {n}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
