"""The recorder never harms a path it is given (issue #28, docs/recording.md).

Each target pliobot-run must not write is refused through `cli.main` (the real argument check),
in one line, exit 2, before any node starts, and the path is the same afterwards: a FIFO, a
directory, a live and a dangling symbolic link, a character device (/dev/null), the scenario
file, a hard link to it, a parameter file of `--ros-args`, a target another writer holds. The
recorder node refuses them as well (its `node.output_path`). A write that fails (ENOSPC) leaves
the previous file byte for byte and removes only the recorder's own temporary; so does a
summary that cannot be written; a target made a link during the run is not replaced. The /tf
rewrite stopped by a signal leaves the recording byte for byte and no temporary. A dead run's /tf
temporary is removed by the next run, and a run killed by SIGKILL is recovered by the next,
each saying so in one line.
"""

from __future__ import annotations

import errno
import os
import signal
import socket
import stat
import subprocess
import sys
import time

import pytest
import rclpy
from rclpy.parameter import Parameter
from rclpy.serialization import serialize_message

from pliobot_control.lab.graph import cli
from pliobot_msgs_py.mcap_io import McapTopicWriter, message_counts, read_ros2_messages
from pliobot_msgs_py.mcap_recover import reclaim
from pliobot_msgs_py.mcap_target import (
    ADDING_TF,
    RECORDING,
    StoppedBySignal,
    target_problem,
    temporaries,
    temporary_path,
)
from pliobot_msgs_py.params import ParameterError
from pliobot_msgs_py.ros import contract

SCENARIO = "duration_s: 0.1\nmission: {mode: yaw_schedule}\n"
OLD = b"the previous recording, kept byte for byte\n"


def _one_line(text: str) -> str:
    lines = [line for line in text.strip().splitlines() if line.strip()]
    assert len(lines) == 1, text
    return lines[0]


def _state(path) -> tuple:
    """What is at `path`, not following a link: its type, its link text or its bytes."""
    st = os.lstat(path)
    if stat.S_ISLNK(st.st_mode):
        return ("link", os.readlink(path))
    if stat.S_ISREG(st.st_mode):
        return ("file", open(path, "rb").read())
    return (stat.S_IFMT(st.st_mode), st.st_rdev, st.st_ino)


def _fifo(tmp_path):
    os.mkfifo(tmp_path / "fifo")
    return tmp_path / "fifo"


def _directory(tmp_path):
    (tmp_path / "folder").mkdir()
    return tmp_path / "folder"


def _live_link(tmp_path):
    (tmp_path / "real.mcap").write_bytes(OLD)
    (tmp_path / "live").symlink_to(tmp_path / "real.mcap")
    return tmp_path / "live"


def _dangling_link(tmp_path):
    (tmp_path / "dangling").symlink_to(tmp_path / "nowhere.mcap")
    return tmp_path / "dangling"


def _hard_link(tmp_path):
    os.link(tmp_path / "s.yaml", tmp_path / "same.mcap")
    return tmp_path / "same.mcap"


@pytest.mark.parametrize(
    "make, fragment",
    [
        (_fifo, "is a FIFO, not a regular file"),
        (_directory, "is a directory; give a file name (.mcap)"),
        (_live_link, "is a symbolic link (to "),
        (_dangling_link, "is a symbolic link (to "),
        (lambda tmp_path: "/dev/null", "is a character device, not a regular file"),
        (lambda tmp_path: tmp_path / "s.yaml", "is the scenario file of the run"),
        (_hard_link, "is the scenario file of the run"),
        (lambda tmp_path: tmp_path / "params.yaml", "is a parameter file of the run"),
    ],
    ids=[
        "fifo",
        "directory",
        "live-link",
        "dangling-link",
        "dev-null",
        "scenario",
        "hard-link",
        "params-file",
    ],
)
def test_a_target_that_must_not_be_written_is_refused_and_left_as_it_was(
    tmp_path, capsys, make, fragment
):
    scenario = tmp_path / "s.yaml"
    scenario.write_text(SCENARIO)
    params = tmp_path / "params.yaml"
    params.write_text("pliobot_sim:\n  ros__parameters: {}\n")
    target = make(tmp_path)
    before = _state(target)
    listing = sorted(os.listdir(tmp_path))
    status = cli.main(
        [str(scenario), "--record", str(target), "--ros-args", "--params-file", str(params)]
    )
    line = _one_line(capsys.readouterr().err)
    assert status == 2 and line.startswith(f"pliobot-run: --record {target}: ") and fragment in line
    assert _state(target) == before  # a file's bytes, a link's text, a node's device
    assert sorted(os.listdir(tmp_path)) == listing  # nothing made beside it
    assert not rclpy.ok()  # no node was started


def test_a_socket_is_refused(tmp_path):
    with socket.socket(socket.AF_UNIX) as server:
        server.bind(str(tmp_path / "sock"))
        assert "is a socket, not a regular file" in target_problem(tmp_path / "sock")
        assert stat.S_ISSOCK(os.lstat(tmp_path / "sock").st_mode)


def _yaw(k: float) -> bytes:
    return serialize_message(contract.YAW.msg_type(data=float(k)))


def test_a_second_writer_is_refused_while_the_first_holds_the_target(tmp_path, capsys, ros_context):
    """The first writer's temporary is locked: pliobot-run and the recorder node given the same
    target are refused naming its pid; the first then finishes with every message of its own."""
    scenario = tmp_path / "s.yaml"
    scenario.write_text(SCENARIO)
    target = tmp_path / "shared.mcap"
    target.write_bytes(OLD)
    first = McapTopicWriter(target)
    first.add_topic(contract.YAW.name, contract.YAW.type_name)
    for k in range(5):
        first.write(contract.YAW.name, _yaw(k), k)
    status = cli.main([str(scenario), "--record", str(target)])
    line = _one_line(capsys.readouterr().err)
    assert status == 2
    assert f"is being written by another run (pid {os.getpid()}, into {first.temporary.name})" in (
        line
    )
    from pliobot_msgs_py.recorder_node import RecorderNode

    with pytest.raises(ParameterError, match="node.output_path.*is being written by another run"):
        RecorderNode(
            context=ros_context,
            parameter_overrides=[Parameter("node.output_path", value=str(target))],
        )
    assert target.read_bytes() == OLD  # not replaced before the first finishes
    for k in range(5, 8):
        first.write(contract.YAW.name, _yaw(k), k)
    first.finish()
    values = [m.data for _, _, m in read_ros2_messages(target)]
    assert values == [float(k) for k in range(8)]
    assert temporaries(target) == []


@pytest.mark.parametrize("where", ["message", "summary"])
def test_a_full_disk_leaves_the_previous_file_and_removes_only_its_own_temporary(
    tmp_path, ros_context, monkeypatch, where
):
    """ENOSPC from the writer, in a message's write or in the summary's: the recorder reports
    it, removes its temporary and nothing else; the previous recording is byte for byte."""
    from pliobot_msgs_py import mcap_writer
    from pliobot_msgs_py.recorder_node import RecorderNode

    target = tmp_path / "full.mcap"
    target.write_bytes(OLD)
    neighbour = tmp_path / "neighbour.mcap"
    neighbour.write_bytes(OLD)

    def no_space(*_args, **_kwargs):
        raise OSError(errno.ENOSPC, os.strerror(errno.ENOSPC))

    node = RecorderNode(
        context=ros_context,
        parameter_overrides=[Parameter("node.output_path", value=str(target))],
    )
    temporary = node.writer.temporary
    assert temporary.exists() and temporary.parent == target.parent
    if where == "message":
        monkeypatch.setattr(mcap_writer.ChunkedMcapWriter, "add_message", no_space)
        node._on_message(contract.YAW.name, False, _yaw(1.0))
        assert node.error is not None
    else:
        node._on_message(contract.YAW.name, False, _yaw(1.0))
        monkeypatch.setattr(mcap_writer.ChunkedMcapWriter, "finish", no_space)
    node.destroy_node()
    assert "No space left on device" in node.error
    assert f"removed the partial file {temporary.name}; {target} is as it was" in node.error
    assert target.read_bytes() == OLD and neighbour.read_bytes() == OLD
    assert sorted(p.name for p in tmp_path.iterdir()) == ["full.mcap", "neighbour.mcap"]


def _recording(tmp_path, name="run.mcap"):
    """A short recording of the in-process graph (its messages, no visual channels yet)."""
    from pliobot_control.lab.graph.in_process import run_in_process
    from pliobot_control.lab.graph.node_params import load

    scenario = tmp_path / "short.yaml"
    scenario.write_text(
        "duration_s: 0.2\ncontroller: {gait: trot, trajectory: quintic}\n"
        "mission: {mode: yaw_schedule, yaw_schedule_deg: [[0.0, 0.0]]}\n"
    )
    record = tmp_path / name
    summary, _ = run_in_process(load(scenario), str(record), progress=None)
    assert summary.completed, summary.text()
    return scenario, record


def test_the_tf_rewrite_stopped_by_a_signal_leaves_the_recording_and_no_temporary(
    tmp_path, monkeypatch
):
    from pliobot_control.lab import visual_channels

    scenario, record = _recording(tmp_path)
    before = record.read_bytes()
    real = visual_channels.tick_tf_cdr
    seen = {}

    def signalled(*args):
        seen["temporaries"] = temporaries(record)
        os.kill(os.getpid(), signal.SIGTERM)  # a run stopped in the middle of the rewrite
        return real(*args)

    monkeypatch.setattr(visual_channels, "tick_tf_cdr", signalled)
    with pytest.raises(StoppedBySignal, match="stopped by SIGTERM"):
        cli.complete_recording(str(record), cli.load(str(scenario)))
    assert [(kind, pid) for _, kind, pid in seen["temporaries"]] == [(ADDING_TF, os.getpid())]
    assert record.read_bytes() == before
    assert sorted(p.name for p in tmp_path.iterdir()) == ["run.mcap", "short.yaml"]
    assert signal.getsignal(signal.SIGTERM) == signal.SIG_DFL  # handlers restored


def _dead_pid() -> int:
    child = subprocess.Popen([sys.executable, "-c", "pass"])
    child.wait()
    return child.pid


def test_a_dead_runs_tf_temporary_is_removed_by_the_next_run_saying_so(tmp_path, capsys):
    """kill -9 during the rewrite leaves NAME.adding-tf-PID.partial beside the complete recording;
    the next run given that target removes it (what it was made from is the target) in one line,
    and a live writer's temporary is not touched."""
    scenario = tmp_path / "s.yaml"
    scenario.write_text(SCENARIO)
    target = tmp_path / "run.mcap"
    target.write_bytes(OLD)
    pid = _dead_pid()
    stale = temporary_path(target, ADDING_TF, pid)
    stale.write_bytes(b"\x89MCAP0\r\n a rewrite cut short")
    live = temporary_path(target, RECORDING, os.getppid())  # a live process, lock not held
    live.write_bytes(b"\x89MCAP0\r\n")
    notes = reclaim(target)
    assert notes == [
        f"removed {stale} of a dead run (pid {pid}); the recording it added /tf to is kept, "
        "complete"
    ]
    assert not stale.exists() and live.exists() and target.read_bytes() == OLD
    # and pliobot-run says it (here the scenario's node check then refuses nothing else)
    stale.write_bytes(b"\x89MCAP0\r\n")
    from pliobot_control.lab.graph.record_target import check_record_target

    check_record_target(str(target), cli.load(str(scenario)))
    assert f"pliobot-run: --record {target}: removed {stale}" in capsys.readouterr().err
    assert not stale.exists()


def test_a_recording_replaces_the_previous_file_only_when_complete(tmp_path):
    """The file under the target's name is the previous one until the new one is finished,
    then the new one; never a mixture, and no temporary is left."""
    target = tmp_path / "run.mcap"
    target.write_bytes(OLD)
    writer = McapTopicWriter(target)
    writer.add_topic(contract.YAW.name, contract.YAW.type_name)
    for k in range(3):
        writer.write(contract.YAW.name, _yaw(k), k)
        assert target.read_bytes() == OLD
    writer.finish()
    assert message_counts(target) == {contract.YAW.name: 3}
    assert stat.S_IMODE(os.stat(target).st_mode) == 0o644 & ~_umask()
    assert temporaries(target) == []


def _umask() -> int:
    mask = os.umask(0)
    os.umask(mask)
    return mask


def test_a_target_made_a_link_during_the_run_is_not_replaced(tmp_path, ros_context):
    """Someone puts a symbolic link where the recording goes while it records: the finished
    recording is not renamed onto it (that would replace the link); it is kept, complete, as
    its temporary, and the error says where."""
    from pliobot_msgs_py.recorder_node import RecorderNode

    target = tmp_path / "run.mcap"
    (tmp_path / "elsewhere").write_bytes(OLD)
    node = RecorderNode(
        context=ros_context,
        parameter_overrides=[Parameter("node.output_path", value=str(target))],
    )
    node._on_message(contract.YAW.name, False, _yaw(2.5))
    target.symlink_to(tmp_path / "elsewhere")
    node.destroy_node()
    assert _state(target) == ("link", str(tmp_path / "elsewhere"))
    assert (tmp_path / "elsewhere").read_bytes() == OLD
    kept = node.writer.temporary
    assert f"is no longer a regular file; the complete recording is kept as {kept}" in node.error
    assert [m.data for _, _, m in read_ros2_messages(kept, [contract.YAW.name])] == [2.5]


def test_a_run_killed_by_sigkill_is_recovered_by_the_next_run_saying_so(tmp_path, capsys):
    """kill -9 of pliobot-run (its recorder in its process) mid-run: the previous recording is
    byte for byte; the next run given that target recovers the dead run's temporary beside it,
    in one line, and the recovered file reads as a run (recording.load_run) of at most the
    ticks it ran."""
    from pliobot_control.lab.recording import load_run

    scenario = tmp_path / "long.yaml"
    scenario.write_text(
        "duration_s: 30.0\ncontroller: {gait: trot, trajectory: quintic}\n"
        "mission: {mode: yaw_schedule, yaw_schedule_deg: [[0.0, 0.0]]}\n"
    )
    target = tmp_path / "run.mcap"
    target.write_bytes(OLD)
    run = subprocess.Popen(
        [sys.executable, "-m", "pliobot_control.lab.graph.cli", str(scenario)]
        + ["--record", str(target)],
        stdout=subprocess.DEVNULL,
        stderr=subprocess.DEVNULL,
    )

    def written():
        found = temporaries(target)
        return found[0][0].stat().st_size if found else 0

    try:
        deadline = time.monotonic() + 240.0
        while written() < 1_000_000 and time.monotonic() < deadline and run.poll() is None:
            time.sleep(0.1)  # a chunk or two on disk; polled, bounded
        assert written() >= 1_000_000 and run.poll() is None
        run.send_signal(signal.SIGKILL)
        run.wait(timeout=60)
    finally:
        if run.poll() is None:
            run.kill()
            run.wait()
    assert target.read_bytes() == OLD
    [(partial, kind, pid)] = temporaries(target)
    assert (kind, pid) == (RECORDING, run.pid)
    short = tmp_path / "short.yaml"
    short.write_text(SCENARIO)
    from pliobot_control.lab.graph.record_target import check_record_target

    check_record_target(str(target), cli.load(str(short)))
    line = _one_line(capsys.readouterr().err)
    beside = tmp_path / f"run.recovered-{run.pid}.mcap"
    assert line.startswith(f"pliobot-run: --record {target}: recovered ")
    assert line.endswith(f"of a dead run (pid {run.pid}) into {beside}; removed its {partial.name}")
    recovered = load_run(beside)  # killed before its 30 s: a run of some ticks, cut short
    assert len(recovered.t_s) > 1 and 0.0 < recovered.t_s[-1] < 30.0
    assert (recovered.t_s == sorted(recovered.t_s)).all()
    assert target.read_bytes() == OLD and not partial.exists()
