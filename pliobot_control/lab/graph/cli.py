"""`pliobot-run SCENARIO [--record FILE.mcap] [--processes] [--live [PORT]] [--domain-id N]
[--ros-args ...]`: run a scenario end to end.

By default the four nodes (sim, controller, mission, recorder) share one process and one
`EventsExecutor` (`in_process`; about five times the lockstep rate of `SingleThreadedExecutor`
here, see docs/design.md section 2). With `--processes` each node is its own process
(`processes`), started through this interpreter by `start_nodes.NodeGraph` from one generated
parameter file; this process then only watches the state and `/diagnostics`, and a node that
exits early is named with its status or signal. The same node classes serve both.

A run is exact or it says why not (docs/design.md section 6): its summary lists the inputs the
nodes refused or ignored (foreign traffic, by node), the waits past a timeout, a recording's
missing messages, and the exit status names the gravest class (`outcome.EXIT_STATUSES`). A
progress watchdog (`watchdog`: `--stall-s` of wall time without a tick) ends a stalled run
naming the node that stopped answering. SIGINT, SIGTERM and SIGHUP stop every node, finish the
recording, print the summary so far and exit 130 / 143 / 129. One graph per ROS_DOMAIN_ID: a second
is refused at start-up (start_nodes.DomainLock).

What a ROS user expects of the command (docs/design.md section 2): the ROS_DOMAIN_ID is printed
first (`--domain-id N` chooses it); progress in sim time follows (`watchdog.Progress`: a bar on a
terminal, a flushed line per tenth when piped); `--ros-args ...` is checked by rcl and given to
every node. `--record` ends with `complete_recording`: /tf, /tf_static and the 3D scene added to
the finished file (pliobot_control.lab.visual_channels, docs/decisions.md#tf-after-the-run).
`--live [PORT]` serves the run on a Foxglove WebSocket on localhost (pliobot_control.lab.live),
a reader only: the result is bit-identical with it (test/lab/test_cli.py). `--tf` adds the state
publisher (pliobot_sim.state_publisher_node, its own process with `--processes`): /tf and
/tf_static on the domain, also a reader only (test/sim/test_state_publisher.py).
"""

from __future__ import annotations

import argparse
import math
import os
import signal
import socket
import sys
import textwrap
from collections.abc import Sequence

import rclpy
from rclpy.context import Context

from pliobot_control.lab.graph.in_process import run_in_process
from pliobot_control.lab.graph.node_params import load, scenario_sim_config
from pliobot_control.lab.graph.outcome import EXIT_STATUSES, outcome_metadata
from pliobot_control.lab.graph.processes import run_processes
from pliobot_control.lab.graph.record_target import check_record_target
from pliobot_control.lab.graph.watchdog import FIRST_TICK_ALLOWANCE_S, Progress
from pliobot_control.lab.live import DEFAULT_PORT, LIVE_HOST, LiveUnavailable
from pliobot_control.lab.start_nodes import (
    DOMAIN_ID_RANGE,
    DOMAIN_IN_USE_STATUS,
    DomainInUse,
    discovery_warning,
    domain_id,
)
from pliobot_control.lab.visual_channels import add_visual_channels
from pliobot_control.scenario import Scenario, ScenarioError, scenario_names
from pliobot_msgs_py.mcap_target import StoppedBySignal
from pliobot_msgs_py.names import OUTCOME_METADATA_NAME, STOP_SIGNALS
from pliobot_msgs_py.params import ParameterError
from pliobot_msgs_py.quiet import quiet_fds
from pliobot_msgs_py.ros.tf_message import MissingTypeSupport, tf_message_class
from pliobot_msgs_py.yaml_files import check_params_files, utf8_path


def complete_recording(
    record, scenario: Scenario, outcome: dict[str, str] | None = None
) -> dict[str, int]:
    """Add /tf, /tf_static and /pliobot/scene to a finished recording of `scenario`
    (pliobot_control.lab.visual_channels, after the run, off the lockstep loop), and `outcome`
    (outcome.outcome_metadata) as its `pliobot_outcome` record; the sim's /robot_description is
    already in it. Returns the messages added per topic."""
    return add_visual_channels(
        record,
        config=scenario_sim_config(scenario),
        metadata={OUTCOME_METADATA_NAME: outcome} if outcome else None,
    )


def check_live_port(port: int) -> None:
    """ParameterError of one line if `port` on localhost is taken, before anything starts (the
    live server binds it again when the run starts: a port taken in between ends the run with
    the same line, pliobot_control.lab.live.LiveUnavailable)."""
    with socket.socket() as probe:
        probe.setsockopt(socket.SOL_SOCKET, socket.SO_REUSEADDR, 1)  # as a server binds
        try:
            probe.bind((LIVE_HOST, port))
        except OSError as error:
            raise ParameterError(
                f"--live {port}: the port is taken on {LIVE_HOST} ({error.strerror}); choose "
                "another, or --live 0 for any free one"
            ) from None


def split_ros_args(argv: Sequence[str]) -> tuple[list[str], list[str]]:
    """(pliobot-run's own arguments, `--ros-args ...` for the nodes, from that flag on)."""
    argv = list(argv)
    if "--ros-args" not in argv:
        return argv, []
    at = argv.index("--ros-args")
    return argv[:at], argv[at:]


def check_ros_args(ros_args: Sequence[str]) -> None:
    """ParameterError of one line if rcl refuses `ros_args` (parsed by an rclpy init that starts
    no node)."""
    if not ros_args:
        return
    probe = Context()
    try:
        with quiet_fds((2,)):  # rcl logs its own multi-line complaint; ours is one line
            rclpy.init(
                args=["pliobot-run", *ros_args],
                context=probe,
                signal_handler_options=rclpy.SignalHandlerOptions.NO,
            )
    except Exception as error:  # rclpy's RCLError or ValueError, whichever rcl raises
        text = (str(error).strip().splitlines() or [type(error).__name__])[0]
        text = text.removeprefix("failed to initialize rcl: ").split(", at /")[0]
        raise ParameterError(
            f"--ros-args {' '.join(ros_args[1:])}: refused by rcl ({text})"
        ) from None
    finally:
        rclpy.try_shutdown(context=probe)


def main(argv=None, stop: list[int] | None = None) -> int:
    """The command (`argv`: its arguments, default sys.argv's). `stop`: the stop signals noted
    since the process began (pliobot_control.lab.graph.entry, the console script's); the run
    appends its own to it."""
    stop = [] if stop is None else stop
    own_args, ros_args = split_ros_args(sys.argv[1:] if argv is None else argv)
    parser = argparse.ArgumentParser(
        prog="pliobot-run",
        formatter_class=argparse.RawDescriptionHelpFormatter,
        usage="pliobot-run [-h] SCENARIO [options] [--ros-args ARGS...]",
        description=(
            "Run a scenario end to end: the simulated robot (pliobot-sim), its controller\n"
            "(pliobot-controller) and the scenario's mission (pliobot-mission), with --record the\n"
            "recorder (pliobot-record), in lockstep on one ROS_DOMAIN_ID; then print the run's\n"
            "summary and exit with its status.\n\n"
            "The nodes share this process unless --processes gives each its own. The run prints\n"
            "its ROS_DOMAIN_ID first, for `ros2 topic echo` or Foxglove to join it; --live serves\n"
            "it on a Foxglove WebSocket, --record writes an MCAP file to open in Foxglove."
        ),
        epilog="\n".join(
            [
                "scenarios (config/scenarios/; or the path of a YAML file of your own):",
                textwrap.fill(
                    ", ".join(scenario_names()),
                    96,
                    initial_indent="  ",
                    subsequent_indent="  ",
                    break_on_hyphens=False,
                ),
                "",
                "examples:",
                "  pliobot-run straight",
                "  pliobot-run square --record out/square.mcap",
                "  pliobot-run path-circle --processes --live",
                "",
                "--ros-args and what follows go to every node (log levels, remappings, "
                "parameters the",
                "run does not set itself).",
                "",
                "exit statuses (where several apply, the gravest):",
                *(
                    textwrap.fill(
                        f"{code:<4}{name}: {meaning}",
                        96,
                        initial_indent="  ",
                        subsequent_indent="      ",
                        break_on_hyphens=False,
                    )
                    for code, (name, meaning) in EXIT_STATUSES.items()
                ),
            ]
        ),
    )
    parser.add_argument(
        "scenario", help="a name in config/scenarios/ (listed below) or a path to a YAML file"
    )
    parser.add_argument(
        "--record",
        metavar="FILE.mcap",
        help="record every contract topic, then add /tf, /tf_static and the scene to the file",
    )
    parser.add_argument(
        "--processes", action="store_true", help="run each node in a process of its own"
    )
    parser.add_argument(
        "--tf",
        action="store_true",
        help="also start the state publisher (pliobot-state-publisher): /tf and /tf_static on "
        "the domain for RViz2, a tf2 listener or Foxglove; the result does not change with it",
    )
    parser.add_argument("--gui", action="store_true", help="show the pybullet GUI")
    parser.add_argument(
        "--live",
        metavar="PORT",
        nargs="?",
        type=int,
        const=DEFAULT_PORT,
        default=None,
        help="serve the run on a Foxglove WebSocket on localhost "
        f"(default port {DEFAULT_PORT}; needs the live extra: pip install .[live])",
    )
    parser.add_argument(
        "--domain-id",
        metavar="N",
        type=int,
        default=None,
        help="the ROS_DOMAIN_ID to run on (default: the environment's, else 0)",
    )
    parser.add_argument(
        "--max-wall-s",
        metavar="S",
        type=float,
        default=3600.0,
        help="end the run after this much wall time (default 3600)",
    )
    parser.add_argument(
        "--stall-s",
        metavar="S",
        type=float,
        default=30.0,
        help="end a run that makes no tick for this much wall time, naming the "
        "node that stopped answering (default 30; the first tick is "
        f"granted {FIRST_TICK_ALLOWANCE_S:g} s more for discovery)",
    )
    args = parser.parse_args(own_args)
    try:
        scenario = load(args.scenario)
        if args.record:
            utf8_path(args.record, "--record")
            check_record_target(args.record, scenario, ros_args)
        if args.gui and not (os.environ.get("DISPLAY") or os.environ.get("WAYLAND_DISPLAY")):
            raise ParameterError(
                "--gui: there is no display to show pybullet's GUI on (DISPLAY is not set)"
            )
        for name in ("max_wall_s", "stall_s"):
            if not math.isfinite(getattr(args, name)) or getattr(args, name) <= 0:
                raise ParameterError(
                    f"--{name.replace('_', '-')} = {getattr(args, name)!r} "
                    "must be a positive number of seconds"
                )
        if args.domain_id is not None:
            low, high = DOMAIN_ID_RANGE
            if not low <= args.domain_id <= high:
                raise ParameterError(f"--domain-id = {args.domain_id} must be in {low}..{high}")
            os.environ["ROS_DOMAIN_ID"] = str(args.domain_id)
        domain_id()  # the environment's, refused unless the middleware reads it as printed
        if args.live is not None and not 0 <= args.live <= 65535:
            raise ParameterError(
                f"--live = {args.live} must be a TCP port, 0..65535 (0: any free one)"
            )
        if args.live:
            check_live_port(args.live)
        check_params_files(ros_args)  # before rcl, whose reader blocks on a FIFO
        check_ros_args(ros_args)
        if args.tf:
            tf_message_class()  # MissingTypeSupport: how to build tf2_msgs
    except (ScenarioError, ParameterError, MissingTypeSupport) as error:
        print(f"pliobot-run: {error}", file=sys.stderr)
        return 2

    def on_signal(signum, _frame):
        if not stop:
            print(
                f"pliobot-run: {signal.Signals(signum).name}: stopping every node", file=sys.stderr
            )
        stop.append(signum)

    previous = {sig: signal.signal(sig, on_signal) for sig in STOP_SIGNALS}
    if stop:  # before the run: nothing to stop yet
        for sig, handler in previous.items():
            signal.signal(sig, handler)
        print(
            f"pliobot-run: {signal.Signals(stop[0]).name} before the run started: nothing started",
            file=sys.stderr,
        )
        return 128 + stop[0]
    progress = Progress()
    warning = discovery_warning()
    if warning:
        print(f"pliobot-run: {warning}", file=sys.stderr, flush=True)
    try:
        domain = domain_id()
        print(
            f"pliobot-run: {scenario.name} ({scenario.duration_s:g} s sim time, "
            f"{'one process per node' if args.processes else 'all nodes in one process'}) on "
            f"ROS_DOMAIN_ID {domain} (join it: ROS_DOMAIN_ID={domain} "
            "ROS_AUTOMATIC_DISCOVERY_RANGE="
            f"{os.environ.get('ROS_AUTOMATIC_DISCOVERY_RANGE', 'SUBNET')})",
            flush=True,
        )
        if args.processes:
            summary = run_processes(
                scenario,
                args.record,
                args.gui,
                progress=progress,
                max_wall_s=args.max_wall_s,
                stall_s=args.stall_s,
                stop=stop,
                live_port=args.live,
                ros_args=ros_args,
                tf=args.tf,
            )
        else:
            summary, _ = run_in_process(
                scenario,
                args.record,
                args.gui,
                progress=progress,
                max_wall_s=args.max_wall_s,
                stall_s=args.stall_s,
                stop=stop,
                live_port=args.live,
                ros_args=ros_args,
                tf=args.tf,
            )
    except DomainInUse as error:
        progress.close()
        print(f"pliobot-run: {error}", file=sys.stderr)
        return DOMAIN_IN_USE_STATUS
    except LiveUnavailable as error:
        progress.close()
        print(f"pliobot-run: --live: {error}", file=sys.stderr)
        return 2
    finally:
        for sig, handler in previous.items():
            signal.signal(sig, handler)
    progress.close()
    if summary.record and summary.recorded is not None and not summary.record_error:
        try:
            summary.visual = complete_recording(summary.record, scenario, outcome_metadata(summary))
        except StoppedBySignal as error:  # the recording stays, complete, without /tf
            summary.signal = error.signum
            print(
                f"pliobot-run: {signal.Signals(error.signum).name} while adding /tf and the scene: "
                f"{summary.record} is the run's complete recording without them",
                file=sys.stderr,
            )
        except (OSError, ValueError) as error:
            summary.record_error = f"adding /tf and the scene: {error}"
    print(summary.text(), flush=True)
    return summary.status


if __name__ == "__main__":
    sys.exit(main())
