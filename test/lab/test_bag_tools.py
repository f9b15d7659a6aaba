"""pliobot-info and pliobot-plot on a real recording, and their refusals.

One short run of the graph is recorded per module (`pliobot-run` as a user runs it, on this test
session's domain, test/conftest.py): the paper's square in trot, cut to 1.5 s of sim time with a
10 deg step at 0.6 s so that its hold and its step are both judged, in a file named square-trot.yaml
so that the report's square rows judge it. What the tools print is checked against the file read
independently: counts and log times with mcap's own reader, QoS against the channel metadata and
the contract, the judged figures recomputed here from the recording's arrays with the metrics.
"""

from __future__ import annotations

import json
import os
import shutil
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
import yaml
from mcap.reader import make_reader
from mcap.writer import Writer

from pliobot_control.lab import bag_tools
from pliobot_control.lab.judge import BOUNDS, TIPPED_TILT_DEG
from pliobot_control.lab.metrics import (
    DEFAULT_BAND_FRACTION,
    DEFAULT_BAND_MIN_DEG,
    DEFAULT_STEADY_FRACTION,
    end_offset,
    feet_touching,
    setpoint_schedule,
    yaw_step_responses,
)
from pliobot_control.lab.recording import load_run
from pliobot_control.lab.report.figures import recording_figure
from pliobot_control.lab.report.rows import rows_for
from pliobot_control.scenario import SCENARIO_DIR, load_scenario
from pliobot_msgs_py.names import FOOT_NAMES
from pliobot_msgs_py.provenance import project_version
from pliobot_msgs_py.ros import contract

ROOT = Path(__file__).resolve().parents[2]
DURATION_S = 1.5
STEP = (0.6, 10.0)  # (t_s, yaw_deg): a step the trot settles in before the run ends
PNG_MAGIC = b"\x89PNG\r\n\x1a\n"
INFO_FIELDS = (
    "Files:",
    "Bag size:",
    "Storage id:",
    "ROS Distro:",
    "Duration:",
    "Start:",
    "End:",
    "Messages:",
    "Topic information:",
)
"""`ros2 bag info`'s fields in its order (rosbag2_py's format_bag_metadata)."""


def _status(name: str) -> int:
    """The documented exit status of a class of bag_tools.EXIT_STATUSES."""
    return next(s for s, (cls, _) in bag_tools.EXIT_STATUSES.items() if cls == name)


@pytest.fixture(scope="module")
def recording(tmp_path_factory) -> Path:
    folder = tmp_path_factory.mktemp("bag_tools")
    document = yaml.safe_load((SCENARIO_DIR / "square-trot.yaml").read_text())
    document["duration_s"] = DURATION_S
    document["mission"]["yaw_schedule_deg"] = [[0.0, 0.0], list(STEP)]
    scenario = folder / "square-trot.yaml"
    scenario.write_text(yaml.safe_dump(document))
    record = folder / "square-trot.mcap"
    done = subprocess.run(
        [sys.executable, "-m", "pliobot_control.lab.graph.cli", str(scenario), "--record", record],
        capture_output=True,
        text=True,
        timeout=900,
        env=dict(os.environ),
    )
    assert done.returncode == 0, done.stdout + done.stderr
    return record


def _info(path, capsys, *flags) -> tuple[int, str, str]:
    status = bag_tools.info_main([str(path), *flags])
    out = capsys.readouterr()
    return status, out.out, out.err


@pytest.fixture(scope="module")
def info(recording) -> dict:
    done = subprocess.run(
        [sys.executable, "-m", "pliobot_control.lab.bag_tools", "info", str(recording), "--json"],
        capture_output=True,
        text=True,
        timeout=600,
    )
    assert done.returncode == 0, done.stderr
    return json.loads(done.stdout)  # --json parses


def _read_independently(path):
    """(messages per topic, first and last log time, channel metadata per topic) by mcap's
    reader, message by message."""
    counts, times, metadata = {}, [], {}
    with open(path, "rb") as stream:
        reader = make_reader(stream)
        for _, channel, message in reader.iter_messages():
            counts[channel.topic] = counts.get(channel.topic, 0) + 1
            times.append(message.log_time)
        for channel in reader.get_summary().channels.values():
            counts.setdefault(channel.topic, 0)
            metadata[channel.topic] = dict(channel.metadata)
    return counts, min(times), max(times), metadata


def test_info_counts_and_duration_are_the_files(recording, info):
    counts, first, last, _ = _read_independently(recording)
    assert {t["name"]: t["count"] for t in info["topics"]} == counts
    assert info["messages"] == sum(counts.values())
    assert (info["start_log_time_ns"], info["end_log_time_ns"]) == (first, last)
    assert info["duration_s"] == (last - first) * 1e-9
    # Log times are sim time: the run's ticks 0 .. duration, 1 ms apart.
    assert info["duration_s"] == pytest.approx(DURATION_S, abs=1e-9)
    assert info["bag_size_bytes"] == recording.stat().st_size
    assert (info["storage_id"], info["profile"]) == ("mcap", "ros2")
    assert {t["serialization_format"] for t in info["topics"]} == {"cdr"}
    types = {t["name"]: t["type"] for t in info["topics"]}
    for topic in contract.TOPICS:
        if topic.name in types:
            assert types[topic.name] == topic.type_name


def test_info_qos_is_the_channel_metadata_and_the_contracts(recording, info, capsys):
    _, _, _, metadata = _read_independently(recording)
    status, text, _ = _info(recording, capsys)
    assert status == 0
    lines = text.splitlines()
    for topic in info["topics"]:
        recorded = yaml.safe_load(metadata[topic["name"]]["offered_qos_profiles"])
        assert topic["offered_qos_profiles"] == recorded
        assert topic["type_hash"] == metadata[topic["name"]]["topic_type_hash"]
        (profile,) = recorded
        if topic["name"] in contract.TOPICS_BY_NAME:
            qos = contract.TOPICS_BY_NAME[topic["name"]].qos
            assert profile["depth"] == qos.depth
            assert profile["durability"] == qos.durability.name.lower()
        # the text: the topic's line, then its QoS with each policy as recorded
        k = next(i for i, line in enumerate(lines) if f"Topic: {topic['name']} |" in line)
        assert f"| Count: {topic['count']} |" in lines[k]
        for key in ("history", "depth", "reliability", "durability", "liveliness"):
            assert f"{key} {profile[key]}," in lines[k + 1]


def test_info_text_has_ros2_bag_infos_layout_and_the_runs_story(recording, info, capsys):
    status, text, err = _info(recording, capsys)
    assert (status, err) == (0, "")
    lines = text.splitlines()
    fields = [line.split(":")[0] + ":" for line in lines if line[:1].strip()]
    assert fields[: len(INFO_FIELDS)] == list(INFO_FIELDS)
    assert f"Messages:          {info['messages']}" in lines
    assert info["scenario"]["name"] == "square-trot"
    assert info["scenario"]["file"] == str(recording.with_suffix(".yaml"))
    assert info["provenance"]["version"] == project_version()
    assert info["provenance"]["commit"]
    assert (info["outcome"]["exit_status"], info["outcome"]["exit_class"]) == ("0", "completed")
    assert int(info["outcome"]["ticks"]) == round(DURATION_S * 1000)
    assert any(line.startswith("Outcome:           exit status 0 (completed)") for line in lines)
    assert any(line.startswith("Scenario:          square-trot") for line in lines)


def test_info_judges_the_run_as_the_metrics_do_on_the_recording(recording, info):
    """The report's square rows, recomputed here from the recording's arrays."""
    run = load_run(recording)
    schedule = setpoint_schedule(run.setpoint_t_s, run.yaw_setpoint_rad)
    assert [s[1] for s in schedule] == pytest.approx([0.0, STEP[1]])
    steps = yaw_step_responses(
        run.t_s,
        run.yaw_rad,
        schedule,
        DEFAULT_BAND_FRACTION,
        DEFAULT_BAND_MIN_DEG,
        DEFAULT_STEADY_FRACTION,
    )
    worst = max(step.steady_state_error_deg for step in steps)
    dx, dy, _ = end_offset(run.x_m, run.y_m)
    upright = bool(np.degrees(run.tilt_rad).max() <= TIPPED_TILT_DEG)
    judged = info["judged"]
    rows = {row["key"]: row for row in judged["rows"]}
    assert list(rows) == [row.key for row in rows_for("square-trot")]
    assert rows["max_steady_state_error_deg"]["value"] == pytest.approx(worst, rel=1e-12)
    assert rows["end_offset_x_cm"]["value"] == pytest.approx(dx * 100, rel=1e-12)
    assert rows["end_offset_y_cm"]["value"] == pytest.approx(dy * 100, rel=1e-12)
    bound = rows["max_steady_state_error_deg"]["bound"]
    assert bound["limit"] == BOUNDS["square"].limit
    assert bound["met"] == (upright and abs(worst) <= BOUNDS["square"].limit)
    assert rows["max_steady_state_error_deg"]["verdict"] == ("meets" if bound["met"] else "misses")
    assert judged["upright"]["verdict"] == ("meets" if upright else "misses")
    assert judged["figures"]["duration_s"] == pytest.approx(run.t_s[-1] - run.t_s[0])


def test_plot_writes_a_png_beside_the_recording_or_where_asked(recording, tmp_path, capsys):
    copy = tmp_path / "copy.mcap"
    shutil.copyfile(recording, copy)
    assert bag_tools.plot_main([str(copy)]) == 0
    out = capsys.readouterr().out.splitlines()
    beside = tmp_path / "copy.png"
    assert len(out) == 1 and str(beside) in out[0]
    asked = tmp_path / "elsewhere.png"
    assert bag_tools.plot_main([str(recording), "-o", str(asked)]) == 0
    for png in (beside, asked):
        data = png.read_bytes()
        assert data[: len(PNG_MAGIC)] == PNG_MAGIC and len(data) > len(PNG_MAGIC)


def test_the_figure_has_the_path_the_yaw_and_the_gait_diagram(recording):
    run = load_run(recording)
    fig = recording_figure(run, "square-trot")  # whole run: every contact sample drawn
    try:
        path_ax, yaw_ax, feet_ax = fig.axes
        assert "path" in path_ax.get_title() and "yaw" == yaw_ax.get_title()
        np.testing.assert_array_equal(path_ax.lines[0].get_xdata(), run.x_m * 100)
        np.testing.assert_array_equal(
            yaw_ax.lines[0].get_ydata(), np.degrees(np.unwrap(run.yaw_rad))
        )
        np.testing.assert_array_equal(yaw_ax.lines[1].get_xdata(), run.setpoint_t_s)
        assert "foot contacts" in feet_ax.get_title()
        bars = feet_ax.collections
        assert len(bars) == len(FOOT_NAMES)
        touching = feet_touching(run.foot_normal_force_n)
        dt = np.diff(run.contacts_t_s)
        for foot, bar in enumerate(bars):
            # each bar spans its touching samples up to the next sample: the touching time
            widths = [np.ptp(p.vertices[:, 0]) for p in bar.get_paths()]
            expected = dt[touching[:-1, foot]].sum() + touching[-1, foot] * dt[-1]
            assert sum(widths) == pytest.approx(expected, rel=1e-9)
    finally:
        fig.clf()
    window = recording_figure(run, "square-trot", load_scenario("square-trot"))
    try:
        assert window.axes[2].get_xlim()[0] > run.contacts_t_s[0]  # the last cycles only
    finally:
        window.clf()


def _foreign_mcap(path: Path) -> Path:
    """A finished MCAP file of someone else's: one channel, no pliobot record."""
    with open(path, "wb") as stream:
        writer = Writer(stream)
        writer.start(profile="ros2", library="test")
        schema = writer.register_schema("std_msgs/msg/String", "ros2msg", b"string data")
        channel = writer.register_channel("/chatter", "cdr", schema)
        writer.add_message(channel, log_time=1, data=b"\x00\x01\x00\x00", publish_time=1)
        writer.finish()
    return path


def _refused_inputs(recording, tmp_path) -> dict:
    text = tmp_path / "notes.mcap"
    text.write_text("not a recording\n")
    empty = tmp_path / "empty.mcap"
    empty.write_bytes(b"")
    truncated = tmp_path / "truncated.mcap"
    truncated.write_bytes(recording.read_bytes()[: recording.stat().st_size // 2])
    folder = tmp_path / "folder.mcap"
    folder.mkdir()
    return {
        "missing": (tmp_path / "missing.mcap", "not a file"),
        "directory": (folder, "not a file"),
        "text": (text, "not a finished MCAP file"),
        "empty": (empty, "not a finished MCAP file"),
        "truncated": (truncated, "not a finished MCAP file"),
        "foreign": (_foreign_mcap(tmp_path / "foreign.mcap"), "not a PLioBot recording"),
    }


@pytest.mark.parametrize("command", ["info", "plot"])
def test_each_refusal_is_one_line_and_its_status(recording, tmp_path, capsys, command):
    main = bag_tools.COMMANDS[command]
    for case, (path, status_class) in _refused_inputs(recording, tmp_path).items():
        status = main([str(path)])
        out = capsys.readouterr()
        lines = out.err.splitlines()
        assert status == _status(status_class), (case, out.err)
        assert len(lines) == 1 and lines[0].startswith(f"pliobot-{command}: {path}"), case
        assert out.out == ""
    assert not list(tmp_path.glob("*.png"))  # nothing drawn for a refused file


@pytest.mark.parametrize("command", ["info", "plot"])
def test_a_fifo_is_refused_by_its_type_without_being_opened(tmp_path, command):
    """Opening a FIFO for reading blocks until a writer comes; none does here, so a tool that
    opened it would never return (subprocess's timeout would end this test as an error)."""
    fifo = tmp_path / "pipe.mcap"
    os.mkfifo(fifo)
    done = subprocess.run(
        [sys.executable, "-m", "pliobot_control.lab.bag_tools", command, str(fifo)],
        capture_output=True,
        text=True,
        timeout=600,
    )
    assert done.returncode == _status("not a file")
    assert done.stderr.splitlines() == [f"pliobot-{command}: {fifo}: a FIFO, not a recording file"]


def test_plot_refuses_an_output_it_cannot_write(recording, tmp_path, capsys):
    for out, why in ((tmp_path, "is a directory"), (tmp_path / "no" / "f.png", "does not exist")):
        assert bag_tools.plot_main([str(recording), "-o", str(out)]) == _status(
            "cannot write the figure"
        )
        lines = capsys.readouterr().err.splitlines()
        assert len(lines) == 1 and why in lines[0]


def test_the_exit_statuses_are_in_each_commands_help(capsys):
    for main in bag_tools.COMMANDS.values():
        with pytest.raises(SystemExit) as done:
            main(["--help"])
        assert done.value.code == 0
        text = capsys.readouterr().out
        for status, (name, _) in bag_tools.EXIT_STATUSES.items():
            assert f"{status:>3}  {name}:" in text
