"""`pliobot-info` and `pliobot-plot`: a recording's tools outside Python (no rosbag2 here).

    pliobot-info out/square-trot.mcap [--json]     # what `ros2 bag info` prints, the scenario,
                                                   # the code, the outcome, the judged figures
    pliobot-plot out/square-trot.mcap [-o FILE.png]   # path, yaw and setpoint, foot contacts
    python -m pliobot_control.lab.bag_tools info|plot FILE ...   # the same, from a checkout

pliobot-info reads the recording (pliobot_control.lab.recording_info) and prints it in the
layout of `ros2 bag info`, each topic's offered QoS under it, then the scenario, the version and
commit, the outcome pliobot-run recorded and the run judged as the report judges its scenario;
`--json` prints the same as one JSON object. pliobot-plot draws the figure of any recording
(pliobot_control.lab.report.figures.recording_figure) to FILE.png beside the recording, or to
`-o`, and says where in one line. Both refuse a file that is not a PLioBot recording in one line
on stderr with an exit status of `EXIT_STATUSES`, no traceback; a FIFO is refused by its type,
never opened.
"""

from __future__ import annotations

import argparse
import json
import os
import sys
from collections.abc import Sequence
from pathlib import Path

from pliobot_control.lab.recording import load_run
from pliobot_control.lab.recording_info import (
    NOT_A_FILE_STATUS,
    NOT_MCAP_STATUS,
    NOT_OURS_STATUS,
    NotARecording,
    checked_recording,
    info_text,
    metadata_records,
    recorded_scenario,
    recording_info,
)
from pliobot_control.lab.report.figures import recording_figure, save_figure
from pliobot_control.scenario import Scenario
from pliobot_msgs_py.names import PLIOBOT_METADATA_NAME

USAGE_STATUS = 2
OUTPUT_STATUS = 6

EXIT_STATUSES = {
    0: ("done", "the recording was read (pliobot-info) or its figure written (pliobot-plot)"),
    USAGE_STATUS: ("bad command line", "an unknown option or a missing FILE (argparse's usage)"),
    NOT_A_FILE_STATUS: (
        "not a file",
        "FILE is missing, a directory, a FIFO, a socket or a device, or cannot be read",
    ),
    NOT_MCAP_STATUS: (
        "not a finished MCAP file",
        "FILE is not MCAP, is empty, truncated (a writer killed before its footer) or damaged",
    ),
    NOT_OURS_STATUS: (
        "not a PLioBot recording",
        f"an MCAP file without the recorder's '{PLIOBOT_METADATA_NAME}' metadata record "
        "or the /pliobot/odom channel",
    ),
    OUTPUT_STATUS: ("cannot write the figure", "-o is a directory, or its folder is missing"),
}
"""The exit statuses of both commands: {status: (class, what it means)}."""


def _epilog() -> str:
    return "exit statuses:\n" + "\n".join(
        f"  {status:>3}  {name}: {text}" for status, (name, text) in EXIT_STATUSES.items()
    )


def _parser(prog: str, description: str) -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog=prog,
        description=description,
        epilog=_epilog(),
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    parser.add_argument("file", metavar="FILE.mcap", help="a recording of pliobot-run --record")
    return parser


def _refused(prog: str, error: Exception, status: int) -> int:
    print(f"{prog}: {error}", file=sys.stderr)
    return status


def info_main(argv: Sequence[str] | None = None) -> int:
    """pliobot-info FILE.mcap [--json]; returns the exit status."""
    parser = _parser(
        "pliobot-info",
        "Print what a recording holds, as `ros2 bag info` does (files, bag size, storage id,\n"
        "duration, start and end in sim time, messages, per topic its type, count,\n"
        "serialization format and offered QoS), then its scenario, the code's version and\n"
        "commit, the run's recorded outcome and its figures judged as the report judges\n"
        "that scenario.",
    )
    parser.add_argument("--json", action="store_true", help="print it as one JSON object")
    args = parser.parse_args(argv)
    try:
        path = checked_recording(args.file)
    except NotARecording as error:
        return _refused("pliobot-info", error, error.status)
    info = recording_info(path)
    print(json.dumps(info, indent=2) if args.json else info_text(info), flush=True)
    return 0


def default_output(path: Path) -> Path:
    """Where pliobot-plot writes without -o: the recording's name with .png, beside it."""
    return path.with_suffix(".png")


def _output_problem(out: Path) -> str | None:
    if out.is_dir():
        return f"-o {out}: is a directory; give a file name (.png)"
    parent = out.parent if str(out.parent) else Path(".")
    if not parent.is_dir():
        return f"-o {out}: its folder {parent} does not exist"
    if not os.access(parent, os.W_OK):
        return f"-o {out}: its folder {parent} is not writable"
    return None


def plot_main(argv: Sequence[str] | None = None) -> int:
    """pliobot-plot FILE.mcap [-o FILE.png]; returns the exit status."""
    parser = _parser(
        "pliobot-plot",
        "Draw a recording's path (x-y), its yaw against the setpoint over time and its\n"
        "feet's ground contacts (a gait diagram), the figure of scripts/demo's run for any\n"
        "recording; the format follows -o's suffix (png, svg, pdf).",
    )
    parser.add_argument("-o", "--output", type=Path, help="the figure (default: FILE.png)")
    args = parser.parse_args(argv)
    try:
        path = checked_recording(args.file)
    except NotARecording as error:
        return _refused("pliobot-plot", error, error.status)
    out = args.output or default_output(path)
    problem = _output_problem(out)
    if problem:
        return _refused("pliobot-plot", problem, OUTPUT_STATUS)
    try:
        run = load_run(path)
    except Exception as error:  # a message the reader cannot decode: one line, not a traceback
        return _refused("pliobot-plot", f"{path}: cannot read its run ({error})", NOT_MCAP_STATUS)
    scenario = _scenario(path)
    name = scenario.name if scenario else path.stem
    try:
        save_figure(recording_figure(run, name, scenario), out)
    except (OSError, ValueError) as error:
        return _refused("pliobot-plot", f"-o {out}: cannot write it ({error})", OUTPUT_STATUS)
    print(f"pliobot-plot: wrote {out} (path, yaw, foot contacts of {name})", flush=True)
    return 0


def _scenario(path: Path) -> Scenario | None:
    """The recorded scenario (its name titles the figure, its gait period sets the contacts'
    window), None if the recording holds none."""
    try:
        return recorded_scenario(metadata_records(path).get(PLIOBOT_METADATA_NAME, {}))
    except ValueError:
        return None


COMMANDS = {"info": info_main, "plot": plot_main}


def main(argv: Sequence[str] | None = None) -> int:
    """`python -m pliobot_control.lab.bag_tools info|plot ...`: the two commands from a checkout."""
    argv = list(sys.argv[1:] if argv is None else argv)
    if not argv or argv[0] not in COMMANDS:
        print(
            "usage: python -m pliobot_control.lab.bag_tools info|plot FILE.mcap ...",
            file=sys.stderr,
        )
        return USAGE_STATUS
    return COMMANDS[argv[0]](argv[1:])


if __name__ == "__main__":
    sys.exit(main())
