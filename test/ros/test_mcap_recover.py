"""A partial MCAP recording is recovered up to its last complete chunk (mcap_recover).

A file cut at any byte gives back exactly the messages of the chunks that end before the cut,
counted independently from the whole file's chunk indexes (each Message Index of one channel is
15 bytes and 16 per message, mcap.dev/spec), and the metadata records that end before it. A
`pliobot-record` killed by SIGKILL mid-run leaves the previous target byte for byte and a
temporary that recovers to a prefix of what was published, every message decoding; the next
writer given that target recovers it beside it and says so. The command refuses an output that
exists or is its input.
"""

from __future__ import annotations

import io
import random
import signal
import subprocess
import sys
import time

import pytest
import rclpy
from diagnostic_msgs.msg import DiagnosticStatus
from mcap.reader import make_reader
from rclpy.duration import Duration
from recorder_process import start_recorder

from pliobot_msgs_py import mcap_recover
from pliobot_msgs_py.mcap_io import McapTopicWriter, message_counts, read_ros2_messages
from pliobot_msgs_py.mcap_recover import reclaim, recover_mcap, recovered_path
from pliobot_msgs_py.mcap_target import RECORDING, RECOVERING, temporaries, temporary_path
from pliobot_msgs_py.mcap_writer import ChunkedMcapWriter
from pliobot_msgs_py.ros import contract

MESSAGES = 300
INDEX_HEAD_BYTES = 1 + 8 + 2 + 4  # a Message Index: opcode, length, channel id, entries' length
INDEX_ENTRY_BYTES = 8 + 8  # (log time, offset)


def _file(seed=3) -> bytes:
    """One channel, MESSAGES messages (payload: their number, then random bytes) in small
    chunks, with metadata records between them."""
    rng = random.Random(seed)
    out = io.BytesIO()
    writer = ChunkedMcapWriter(out, chunk_size_bytes=4000)
    writer.start(profile="ros2", library="test")
    schema = writer.register_schema("std_msgs/msg/String", "ros2msg", b"string data\n")
    channel = writer.register_channel("/t", "cdr", schema, {"k": "v"})
    for k in range(MESSAGES):
        if k % 70 == 0:
            writer.add_metadata(f"m{k}", {"at": str(k)})
        writer.add_message(channel, 1000 * k, k.to_bytes(4, "little") + rng.randbytes(100), k, k)
    writer.finish()
    return out.getvalue()


def _expected(data: bytes, cut: int) -> tuple[int, list[str]]:
    """(messages, metadata names) in the records of `data` that end at or before `cut`."""
    summary = make_reader(io.BytesIO(data)).get_summary()
    messages = sum(
        (c.message_index_length - INDEX_HEAD_BYTES) // INDEX_ENTRY_BYTES
        for c in summary.chunk_indexes
        if c.chunk_start_offset + c.chunk_length <= cut
    )
    names = [m.name for m in summary.metadata_indexes if m.offset + m.length <= cut]
    return messages, names


def _read(path) -> tuple[list[bytes], list[str]]:
    with open(path, "rb") as stream:
        reader = make_reader(stream)
        messages = [bytes(m.data) for _, _, m in reader.iter_messages(log_time_order=False)]
        names = [record.name for record in reader.iter_metadata()]
    return messages, names


def test_a_cut_file_recovers_every_message_of_its_complete_chunks(tmp_path):
    data = _file()
    summary = make_reader(io.BytesIO(data)).get_summary()
    ends = [c.chunk_start_offset + c.chunk_length for c in summary.chunk_indexes]
    assert len(ends) > 5
    cuts = sorted({*ends, *(e - 1 for e in ends), *(e + 1 for e in ends), 300, len(data)})
    full_messages, _ = _read_bytes(data, tmp_path)
    for cut in cuts:
        partial = tmp_path / f"cut-{cut}.partial"
        partial.write_bytes(data[:cut])
        out = tmp_path / f"cut-{cut}.mcap"
        counts = recover_mcap(partial, out)
        messages, names = _read(out)  # a finished file: mcap's seeking reader opens it
        count, expected_names = _expected(data, cut)
        assert counts == ({"/t": count} if count else {})
        assert messages == full_messages[:count], cut
        assert names == expected_names, cut
        assert partial.read_bytes() == data[:cut]  # the input is left as it was
    assert count == MESSAGES  # the whole file: all of them


def _read_bytes(data, tmp_path):
    whole = tmp_path / "whole.mcap"
    whole.write_bytes(data)
    return _read(whole)


@pytest.mark.parametrize("cut", [0, 5, 8, 20])
def test_a_file_without_a_complete_header_is_not_recovered(tmp_path, cut):
    partial = tmp_path / "p.partial"
    partial.write_bytes(_file()[:cut])
    with pytest.raises(ValueError, match="not an MCAP file"):
        recover_mcap(partial, tmp_path / "out.mcap")
    assert sorted(p.name for p in tmp_path.iterdir()) == ["p.partial"]  # no output, no temporary


def test_the_command_refuses_an_output_that_exists_or_is_its_input(tmp_path, capsys):
    partial = tmp_path / "p.partial"
    partial.write_bytes(_file()[:5000])
    assert mcap_recover.main([str(partial), str(tmp_path / "out.mcap")]) == 0
    out = capsys.readouterr().out
    count, _ = _expected(_file(), 5000)
    assert out.splitlines()[0] == f"recovered {count} messages into {tmp_path / 'out.mcap'}"
    before = (tmp_path / "out.mcap").read_bytes()
    assert mcap_recover.main([str(partial), str(tmp_path / "out.mcap")]) == 2
    assert "exists already" in capsys.readouterr().err
    assert mcap_recover.main([str(partial), str(partial)]) == 2
    assert "is the partial recording of the run" in capsys.readouterr().err
    assert (tmp_path / "out.mcap").read_bytes() == before
    assert partial.read_bytes() == _file()[:5000]


def _wait(predicate, timeout_s=60.0):
    deadline = time.monotonic() + timeout_s
    while not predicate() and time.monotonic() < deadline:
        time.sleep(0.05)
    return predicate()


def test_a_recorder_killed_by_sigkill_leaves_the_target_and_a_recoverable_partial(
    tmp_path, ros_context
):
    target = tmp_path / "killed.mcap"
    old = b"the previous recording\n"
    target.write_bytes(old)
    child = start_recorder(tmp_path, target, stderr=subprocess.DEVNULL)
    node = rclpy.create_node(contract.GRAPH_NODES["sim"], context=ros_context)  # the graph's own
    pub = node.create_publisher(
        contract.DIAGNOSTICS.msg_type, contract.DIAGNOSTICS.name, contract.DIAGNOSTICS.qos
    )
    rng = random.Random(7)
    published = [f"{k:05d} " + rng.randbytes(8000).hex() for k in range(400)]  # 16 kB each
    try:
        assert _wait(lambda: pub.get_subscription_count() >= 1), "the recorder never subscribed"
        for start in range(0, len(published), 50):
            for text in published[start : start + 50]:
                msg = contract.DIAGNOSTICS.msg_type()
                msg.status = [DiagnosticStatus(name="load", message=text)]
                pub.publish(msg)
            assert pub.wait_for_all_acked(Duration(seconds=20))

        def partial_size():
            found = temporaries(target)
            return found[0][0].stat().st_size if found else 0

        # several 1 MiB chunks written (each about half that compressed): then kill it
        assert _wait(lambda: partial_size() > 2_000_000), partial_size()
        child.send_signal(signal.SIGKILL)
        child.wait(timeout=30)
    finally:
        if child.poll() is None:
            child.kill()
            child.wait()
        node.destroy_node()
    assert target.read_bytes() == old  # the previous file, untouched
    [(partial, kind, pid)] = temporaries(target)
    assert (kind, pid) == (RECORDING, child.pid)
    with pytest.raises(ValueError, match="not a finished MCAP file"):
        message_counts(partial)  # no summary: no seeking reader opens it
    out = tmp_path / "recovered.mcap"
    counts = recover_mcap(partial, out)
    texts = [
        m.status[0].message for _, _, m in read_ros2_messages(out, [contract.DIAGNOSTICS.name])
    ]
    assert 0 < len(texts) <= len(published) and counts[contract.DIAGNOSTICS.name] == len(texts)
    assert texts == published[: len(texts)]  # every one decodes, in the order sent
    # the next writer given that target recovers it beside it, once, saying so
    writer = McapTopicWriter(target)
    beside = recovered_path(target, child.pid)
    assert writer.reclaimed == [
        f"recovered {sum(counts.values())} messages of a dead run (pid {child.pid}) into "
        f"{beside}; removed its {partial.name}"
    ]
    writer.finish()
    assert not partial.exists()
    assert _read(beside) == _read(out)


def _dead_pid() -> int:
    child = subprocess.Popen([sys.executable, "-c", "pass"])
    child.wait()
    return child.pid


def test_a_recovery_killed_before_it_finished_is_redone_by_the_next_reclaim(tmp_path):
    """kill -9 during a recovery leaves the dead recording's temporary (removed only after its
    messages are elsewhere) and the recovery's own: the next reclaim removes the latter and
    recovers the former, each said in one line."""
    target = tmp_path / "run.mcap"
    data = _file()
    recorder_pid, recovery_pid = _dead_pid(), _dead_pid()
    partial = temporary_path(target, RECORDING, recorder_pid)
    partial.write_bytes(data[: len(data) // 2])
    beside = recovered_path(target, recorder_pid)
    cut_short = temporary_path(beside, RECOVERING, recovery_pid)
    cut_short.write_bytes(data[:100])
    count, _ = _expected(data, len(data) // 2)
    assert reclaim(target) == [
        f"removed {cut_short} of a dead run (pid {recovery_pid}); the file it recovered from "
        "is kept",
        f"recovered {count} messages of a dead run (pid {recorder_pid}) into {beside}; removed "
        f"its {partial.name}",
    ]
    assert sorted(p.name for p in tmp_path.iterdir()) == [beside.name]
    assert _read(beside)[0] == _read_bytes(data, tmp_path)[0][:count]
