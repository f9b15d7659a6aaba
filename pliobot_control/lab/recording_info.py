"""What a PLioBot recording holds, as `ros2 bag info` prints it, and how its run is judged.

    path = checked_recording("out/square-trot.mcap")   # NotARecording(one line, exit status)
    info = recording_info(path)                       # the JSON form (pliobot-info --json)
    print(info_text(info))                            # the text form (pliobot-info)

`checked_recording` looks at the file's type before it opens it (a FIFO is refused, never read),
then at the MCAP magic at both ends (a recording whose writer was killed has no footer), the
summary, and the project's marks: the recorder's `pliobot` metadata record and /pliobot/odom.

`recording_info` gives what rosbag2's `ros2 bag info` prints (rosbag2_py's format_bag_metadata:
files, bag size, storage id, ROS distro, duration, start, end, messages, per topic its name, type,
count and serialization format), each topic's offered QoS from its channel metadata (as rosbag2
stores it, pliobot_msgs_py.ros.rosbag2_metadata), and beside them what the recording says of its
run: the scenario (its name, file and YAML as run), the code's version and commit
(pliobot_msgs_py.provenance), the outcome pliobot-run recorded (`pliobot_outcome`), and the run's
figures judged as the report judges that scenario: `judge.summarize` of the recording against the
recorded scenario, shown through the report's rows (`report.rows.rows_for`, `upright_cells`).
Log times are sim time, so start and end are sim seconds; the wall time the recording was opened
is the recorder's `opened_utc`.
"""

from __future__ import annotations

import os
import stat
from pathlib import Path

import yaml
from mcap.exceptions import McapError
from mcap.reader import make_reader

from pliobot_control.lab.judge import BOUNDS, summarize
from pliobot_control.lab.recording import load_run
from pliobot_control.lab.report.rows import paper_family, rows_for, upright_cells
from pliobot_control.scenario import Scenario, scenario_from_dict
from pliobot_msgs_py.file_kinds import file_kind
from pliobot_msgs_py.names import (
    ODOM_TOPIC,
    OFFERED_QOS_KEY,
    OUTCOME_METADATA_NAME,
    PLIOBOT_METADATA_NAME,
    ROSBAG2_METADATA_NAME,
    TYPE_HASH_KEY,
)
from pliobot_msgs_py.yaml_files import parse_yaml_text

MCAP_MAGIC = b"\x89MCAP0\r\n"
"""The 8 bytes an MCAP file starts and ends with (the MCAP specification's magic)."""

NOT_A_FILE_STATUS = 3
NOT_MCAP_STATUS = 4
NOT_OURS_STATUS = 5
"""The exit statuses of a refused input (bag_tools.EXIT_STATUSES)."""

INDENT = 19
"""Width of the field names of `ros2 bag info` ("Topic information: ") where values begin."""
_BYTE_UNITS = ("B", "KiB", "MiB", "GiB", "TiB")


class NotARecording(Exception):
    """A file that is not a PLioBot recording: `str()` is one line naming it and why, `status`
    the exit status (NOT_A_FILE_STATUS, NOT_MCAP_STATUS, NOT_OURS_STATUS)."""

    def __init__(self, message: str, status: int):
        super().__init__(message)
        self.status = status


def checked_recording(path: str | Path) -> Path:
    """`path` if it is a finished PLioBot recording, else NotARecording (one line, the status).

    The type is read with stat() before the file is opened, so a FIFO never blocks the reader."""
    path = Path(path)
    try:
        mode = os.stat(path).st_mode
    except FileNotFoundError:
        raise NotARecording(f"{path}: no such file", NOT_A_FILE_STATUS) from None
    except OSError as error:
        raise NotARecording(
            f"{path}: cannot read it ({error.strerror or error})", NOT_A_FILE_STATUS
        ) from None
    if not stat.S_ISREG(mode):
        raise NotARecording(f"{path}: {file_kind(mode)}, not a recording file", NOT_A_FILE_STATUS)
    try:
        with open(path, "rb") as stream:
            head = stream.read(len(MCAP_MAGIC))
            size = stream.seek(0, os.SEEK_END)
            if head != MCAP_MAGIC:
                what = "an empty file" if size == 0 else "it does not start with the MCAP magic"
                raise NotARecording(f"{path}: not an MCAP file ({what})", NOT_MCAP_STATUS)
            stream.seek(max(size - len(MCAP_MAGIC), 0))
            if size < 2 * len(MCAP_MAGIC) or stream.read() != MCAP_MAGIC:
                raise NotARecording(
                    f"{path}: a truncated MCAP file (no footer: its writer did not finish it; "
                    "recover its complete chunks: python -m pliobot_msgs_py.mcap_recover "
                    f"{path} OUT.mcap)",
                    NOT_MCAP_STATUS,
                )
            stream.seek(0)
            reader = make_reader(stream)
            summary = reader.get_summary()
            if summary is None or summary.statistics is None:
                raise NotARecording(
                    f"{path}: an MCAP file without a summary section (statistics)",
                    NOT_MCAP_STATUS,
                )
            names = {record.name for record in reader.iter_metadata()}
    except OSError as error:
        raise NotARecording(
            f"{path}: cannot read it ({error.strerror or error})", NOT_A_FILE_STATUS
        ) from None
    except (McapError, ValueError, EOFError) as error:  # a damaged summary or index
        raise NotARecording(f"{path}: a damaged MCAP file ({error})", NOT_MCAP_STATUS) from None
    topics = {channel.topic for channel in summary.channels.values()}
    missing = [f"metadata record '{PLIOBOT_METADATA_NAME}'"] * (PLIOBOT_METADATA_NAME not in names)
    missing += [f"channel {ODOM_TOPIC}"] * (ODOM_TOPIC not in topics)
    if missing:
        raise NotARecording(
            f"{path}: an MCAP file, but not a PLioBot recording (no {' and no '.join(missing)})",
            NOT_OURS_STATUS,
        )
    return path


def _qos(text: str) -> list | None:
    """The offered profiles of a channel (rosbag2's YAML sequence), None if it has none."""
    if not text:
        return None
    try:
        return yaml.safe_load(text)
    except yaml.YAMLError:
        return None


def recorded_scenario(record: dict) -> Scenario:
    """The scenario a recording was made of, from its `pliobot` record: its YAML as run, named by
    its file's stem (the name the report judges it by). ValueError (ScenarioError) if absent or
    not a valid scenario."""
    text, file = record.get("scenario_yaml"), record.get("scenario_file", "")
    if not text:
        raise ValueError("the recording holds no scenario (nodes started without scenario_file)")
    path = Path(file) if file else None
    return scenario_from_dict(
        parse_yaml_text(text), name=path.stem if path else "scenario", path=path
    )


def judged(path: Path, scenario: Scenario) -> dict:
    """The run judged as the report judges its scenario: every `summarize` figure (`figures`),
    whether it stayed upright, and the report's rows for it (label, key, value, unit, the
    report's cell text and verdict, the paper's figure; with the bound of a bounded row)."""
    summary = summarize(load_run(path), scenario)
    upright, upright_verdict = upright_cells(summary)
    rows = []
    for row in rows_for(scenario.name):
        figure, verdict = row.cells(summary)
        bound = BOUNDS[row.family] if row.family else None
        rows.append(
            {
                "label": row.label,
                "key": row.key,
                "value": summary.get(row.key),
                "unit": row.unit,
                "figure": figure,
                "verdict": verdict,
                "paper": row.paper,
                "bound": None
                if bound is None
                else {"limit": bound.limit, "source": bound.source, "met": bound.met_by(summary)},
            }
        )
    return {
        "scenario": scenario.name,
        "rows_of": paper_family(scenario.name) if rows else None,
        "upright": {"figure": upright, "verdict": upright_verdict},
        "rows": rows,
        "figures": summary,
    }


def metadata_records(path: str | Path) -> dict[str, dict[str, str]]:
    """{name: data} of a finished MCAP file's metadata records."""
    with open(path, "rb") as stream:
        return {r.name: dict(r.metadata) for r in make_reader(stream).iter_metadata()}


def recording_info(path: str | Path) -> dict:
    """What `ros2 bag info` tells of a recording, and what the recording says of its run (module
    docstring): a JSON-ready dict. `path` must pass `checked_recording`."""
    path = Path(path)
    with open(path, "rb") as stream:
        reader = make_reader(stream)
        header = reader.get_header()
        summary = reader.get_summary()
        records = {r.name: dict(r.metadata) for r in reader.iter_metadata()}
    stats = summary.statistics
    topics = []
    for channel_id, channel in sorted(summary.channels.items()):
        schema = summary.schemas.get(channel.schema_id)
        topics.append(
            {
                "name": channel.topic,
                "type": schema.name if schema else "",
                "count": int(stats.channel_message_counts.get(channel_id, 0)),
                "serialization_format": channel.message_encoding,
                "offered_qos_profiles": _qos(channel.metadata.get(OFFERED_QOS_KEY, "")),
                "type_hash": channel.metadata.get(TYPE_HASH_KEY),
            }
        )
    ours = records.get(PLIOBOT_METADATA_NAME, {})
    start_ns, end_ns = (
        (stats.message_start_time, stats.message_end_time) if stats.message_count else (0, 0)
    )
    info = {
        "file": str(path),
        "bag_size_bytes": path.stat().st_size,
        "storage_id": "mcap",
        "profile": header.profile,
        "ros_distro": records.get(ROSBAG2_METADATA_NAME, {}).get("ROS_DISTRO", "unknown"),
        "duration_s": (end_ns - start_ns) * 1e-9,
        "start_sim_time_s": start_ns * 1e-9,
        "end_sim_time_s": end_ns * 1e-9,
        "start_log_time_ns": int(start_ns),
        "end_log_time_ns": int(end_ns),
        "opened_utc": ours.get("opened_utc"),
        "messages": int(stats.message_count),
        "topics": topics,
        "provenance": {"version": ours.get("version"), "commit": ours.get("commit")},
        "scenario": None,
        "outcome": records.get(OUTCOME_METADATA_NAME),
        "judged": None,
    }
    try:
        scenario = recorded_scenario(ours)
    except ValueError as error:
        info["judged"] = {"error": str(error)}
        return info
    info["scenario"] = {
        "name": scenario.name,
        "file": ours.get("scenario_file"),
        "description": scenario.description,
        "mission_mode": scenario.mission.mode,
        "duration_s": scenario.duration_s,
    }
    try:
        info["judged"] = judged(path, scenario)
    except Exception as error:  # a damaged message, a run too short to judge: said, not raised
        info["judged"] = {"error": f"cannot judge the run: {type(error).__name__}: {error}"}
    return info


def file_size(size: int) -> str:
    """Bytes as `ros2 bag info` prints them: B, then KiB, MiB, ... with one decimal."""
    value, unit = float(size), 0
    while value >= 1024 and unit < len(_BYTE_UNITS) - 1:
        value, unit = value / 1024, unit + 1
    return f"{value:.0f} B" if unit == 0 else f"{value:.1f} {_BYTE_UNITS[unit]}"


def _duration(value) -> str:
    """A rosbag2 duration ({sec, nsec}) in seconds."""
    sec, nsec = int(value.get("sec", 0)), int(value.get("nsec", 0))
    return f"{sec} s" if nsec == 0 else f"{sec}.{nsec:09d} s"


def _policy(value) -> str:
    """A policy's value as rosbag2's YAML spells it (booleans lower case)."""
    if isinstance(value, dict):
        return _duration(value)
    return ("true" if value else "false") if isinstance(value, bool) else str(value)


def qos_text(profiles: list | None) -> str:
    """One line of a channel's offered QoS: each profile's policies, `key value`."""
    if not profiles:
        return "none recorded"
    return "; ".join(
        ", ".join(f"{key} {_policy(value)}" for key, value in profile.items())
        for profile in profiles
    )


def _field(name: str, lines: list[str]) -> list[str]:
    pad = " " * INDENT
    return [f"{name + ':':<{INDENT}}{lines[0]}", *(pad + line for line in lines[1:])]


def info_text(info: dict) -> str:
    """The text form: `ros2 bag info`'s fields and layout, each topic's QoS under it, then the
    scenario, the code, the outcome and the judged figures."""
    out = [""]
    out += _field("Files", [info["file"]])
    out += _field("Bag size", [file_size(info["bag_size_bytes"])])
    out += _field("Storage id", [info["storage_id"]])
    out += _field("ROS Distro", [info["ros_distro"]])
    out += _field("Duration", [f"{info['duration_s']:.9f}s"])
    opened = f" (recording opened {info['opened_utc']})" if info["opened_utc"] else ""
    out += _field("Start", [f"{info['start_sim_time_s']:.9f} s sim time{opened}"])
    out += _field("End", [f"{info['end_sim_time_s']:.9f} s sim time"])
    out += _field("Messages", [str(info["messages"])])
    topic_lines = []
    for t in info["topics"]:
        topic_lines.append(
            f"Topic: {t['name']} | Type: {t['type']} | Count: {t['count']} | "
            f"Serialization Format: {t['serialization_format']}"
        )
        topic_lines.append(f"  Offered QoS: {qos_text(t['offered_qos_profiles'])}")
    out += _field("Topic information", topic_lines or [""])
    scenario = info["scenario"]
    if scenario:
        lines = [f"{scenario['name']} ({scenario['mission_mode']}, {scenario['duration_s']:g} s)"]
        lines.append(f"from {scenario['file']}; its YAML as run is in the recording")
        if scenario["description"]:
            lines.append(scenario["description"])
    else:
        lines = ["not recorded"]
    out += _field("Scenario", lines)
    prov = info["provenance"]
    out += _field("Code", [f"pliobot {prov['version']}, commit {prov['commit']}"])
    outcome = info["outcome"]
    if outcome:
        line = (
            f"exit status {outcome['exit_status']} ({outcome['exit_class']}): {outcome['reason']}"
        )
        line += (
            f"; {outcome['ticks']} ticks, {float(outcome['sim_time_s']):.3f} s sim time, "
            f"{float(outcome['wall_time_s']):.2f} s wall time"
        )
        out += _field("Outcome", [line])
    else:
        out += _field("Outcome", ["not recorded (pliobot-run records it)"])
    out += _field("Judged", _judged_lines(info["judged"]))
    return "\n".join(out)


def _judged_lines(judged_info: dict | None) -> list[str]:
    if not judged_info or "error" in judged_info:
        return [judged_info["error"] if judged_info else "not judged"]
    lines = [
        f"stays upright: {judged_info['upright']['figure']}: {judged_info['upright']['verdict']}"
    ]
    if not judged_info["rows"]:
        lines.append(
            f"the report has no rows for {judged_info['scenario']}; --json has every figure"
        )
    for row in judged_info["rows"]:
        verdict = f": {row['verdict']}" if row["verdict"] else ""
        lines.append(f"{row['label']}: {row['figure']} (paper: {row['paper']}){verdict}")
    return lines
