"""Start the node graph as separate processes, without launch files.

    python -m pliobot_control.lab.start_nodes PARAMS.yaml [--record]

PARAMS.yaml holds every node's section (`pliobot-run --processes` writes one); each node also
reads the project's config/*.yaml through its defaults. Each node is the `main()` of its
executable (the same functions `[project.scripts]` installs) run by this very interpreter,
`sys.executable -P -c "from MODULE import main; main()" --ros-args --params-file PARAMS.yaml`, so
the nodes come from the installation that starts them, whether or not its bin/ is on PATH.

The sim ends the graph: at its duration (`node.duration_s`) it makes sure every reader has its
last messages and exits with status 0; the others are then stopped (SIGINT: each publishes its
input summary, the recorder last, which finishes its MCAP file). SIGINT or SIGTERM stops all
nodes the same way and exits 130 or 143. When another node exits by itself, the others are
stopped and it is named with its status or signal. Exit status: 0 when the sim ended the run,
else the node's (128 + N when killed by signal N). The children die with this process
(PR_SET_PDEATHSIG), so even a SIGKILL leaves no orphan. One graph per ROS_DOMAIN_ID on this
host: `DomainLock` (pliobot_control.lab.domain_lock) refuses a second, naming the domain and
the graph that holds it, its pid and its user.
`NodeGraph` does the same for a caller in Python (`pliobot-run --processes`).
"""

from __future__ import annotations

import argparse
import ctypes
import dataclasses
import os
import re
import signal
import subprocess
import sys
import time
from collections.abc import Callable, Sequence
from pathlib import Path

from pliobot_control.lab.domain_lock import DomainInUse, DomainLock  # noqa: F401 (their home)
from pliobot_msgs_py.names import GRAPH_OWNER_ENV, STOP_SIGNALS
from pliobot_msgs_py.names import STATE_PUBLISHER as STATE_PUBLISHER_NAME
from pliobot_msgs_py.params import ParameterError
from pliobot_msgs_py.proc_stat import STATE, stat_fields

RECORDER = ("pliobot_recorder", "pliobot_msgs_py.recorder_node")
NODES = (
    ("pliobot_controller", "pliobot_control.controller_node"),
    ("pliobot_mission", "pliobot_control.mission_node"),
    ("pliobot_sim", "pliobot_sim.sim_node"),
)
"""(node name, module with main()) in start order; the sim last: it waits for its readers."""
STATE_PUBLISHER = (STATE_PUBLISHER_NAME, "pliobot_sim.state_publisher_node")
"""Started first with `tf` (pliobot-run --tf): outside the lockstep, it waits for no one."""
SIM = "pliobot_sim"
RECORDER_NAME = RECORDER[0]
DOMAIN_IN_USE_STATUS = 8
"""Exit status of a graph that refused to start: its ROS_DOMAIN_ID is in use (docs/design.md 6)."""


DOMAIN_ID_RANGE = (0, 232)
"""The ROS_DOMAIN_IDs a graph runs on: those whose DDS ports fit on Linux (ROS 2 documentation,
"The ROS_DOMAIN_ID"; 0-101 are the safe choice)."""
_DECIMAL = re.compile(r"0|[1-9][0-9]*")


def domain_id(environ=None) -> int:
    """The ROS_DOMAIN_ID the nodes will use: 0 when unset or empty, as ROS 2 takes it. Anything
    but a plain decimal in DOMAIN_ID_RANGE is a ParameterError naming it: the middleware would
    read '0214' as octal (140), '0x8c' as hex and '141abc' as 141, so the graph would run on
    another domain than the one printed and locked, and one past 232 has no ports."""
    value = (os.environ if environ is None else environ).get("ROS_DOMAIN_ID", "")
    if value == "":
        return 0
    low, high = DOMAIN_ID_RANGE
    if not _DECIMAL.fullmatch(value) or not low <= int(value) <= high:
        raise ParameterError(
            f"ROS_DOMAIN_ID = {value!r} must be a plain decimal integer in {low}..{high}"
        )
    return int(value)


def discovery_warning(environ=None) -> str | None:
    """One line when ROS_AUTOMATIC_DISCOVERY_RANGE is not LOCALHOST (unset, ROS 2 takes SUBNET):
    then nodes on other hosts of the network see the graph and can talk to it. None otherwise."""
    value = (os.environ if environ is None else environ).get("ROS_AUTOMATIC_DISCOVERY_RANGE", "")
    if value == "LOCALHOST":
        return None
    return (
        f"warning: ROS_AUTOMATIC_DISCOVERY_RANGE is {value or 'unset (SUBNET)'}: nodes on other "
        "hosts of this network can see this graph and talk to it; set "
        "ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST to keep it on this host"
    )


def _start_node() -> None:
    """In a node's child before exec: `_die_with_parent`, and the stop signals blocked, so one
    that comes while the node's Python imports its modules waits, pending, until run_node has its
    handlers (pliobot_msgs_py.names.STOP_SIGNALS; a blocked signal stays pending across exec)."""
    signal.pthread_sigmask(signal.SIG_BLOCK, STOP_SIGNALS)
    _die_with_parent()


def _die_with_parent() -> None:
    """In the child before exec: SIGTERM when the parent dies (Linux PR_SET_PDEATHSIG), so a
    killed runner leaves no orphaned node."""
    try:
        ctypes.CDLL(None, use_errno=True).prctl(1, signal.SIGTERM)  # PR_SET_PDEATHSIG = 1
    except (OSError, AttributeError):
        pass


def node_command(
    module: str, params_file: str | Path, python: str = sys.executable, ros_args: Sequence[str] = ()
) -> list[str]:
    """The command line that runs one node with its parameters, then `ros_args` (the user's own
    `--ros-args ...`, passed through)."""
    # -P: no current directory on sys.path, as for an installed executable, so a checkout in
    # the working directory cannot shadow the installation the caller runs from.
    return [
        python,
        "-P",
        "-c",
        f"from {module} import main; main()",
        "--ros-args",
        "--params-file",
        str(params_file),
        *ros_args,
    ]


STOPPED_STATES = frozenset("Tt")
"""/proc/PID/stat states of a process that does not run until SIGCONT: stopped by a signal (T)
or by a tracer (t) (proc(5))."""


def process_stopped(pid: int) -> bool:
    """Whether process `pid` is stopped (STOPPED_STATES); False when /proc cannot say (no such
    process, no /proc)."""
    fields = stat_fields(pid)
    return fields is not None and fields[STATE] in STOPPED_STATES


STOPPED_FROM_OUTSIDE = "was stopped by a signal (SIGHUP, SIGINT or SIGTERM) from outside the run"
"""A node that exits 0 while the run goes on: its executables exit 0 only at a stop signal (the
sim also at its duration), and the runner sends none before the run's end."""


def describe_status(status: int) -> str:
    """'exited with status 2', or 'was killed by SIGKILL' for a negative Popen returncode."""
    if status < 0:
        try:
            return f"was killed by {signal.Signals(-status).name}"
        except ValueError:
            return f"was killed by signal {-status}"
    return f"exited with status {status}"


def shell_status(status: int) -> int:
    return 128 - status if status < 0 else status


@dataclasses.dataclass
class NodeGraph:
    """The nodes as child processes of this one, in one process group of their own (a terminal's
    Ctrl-C reaches this process, which stops them in order).

    `nodes` is a sequence of (name, argv); `NodeGraph.from_params(...)` builds the project's.
    `run_node_children`: every child is a node executable of this project, which unblocks the
    stop signals once its handlers exist (pliobot_msgs_py.ros.node_main.run_node), so they are
    started blocked (`_start_child`); any other command is started with them as they are."""

    nodes: Sequence[tuple[str, Sequence[str]]]
    env: dict | None = None
    processes: dict = dataclasses.field(default_factory=dict)
    run_node_children: bool = False

    @classmethod
    def from_params(
        cls,
        params_file: str | Path,
        record: bool = False,
        env: dict | None = None,
        python: str = sys.executable,
        ros_args: Sequence[str] = (),
        tf: bool = False,
    ) -> NodeGraph:
        chosen = ((STATE_PUBLISHER,) if tf else ()) + ((RECORDER,) if record else ()) + NODES
        return cls(
            [
                (name, node_command(module, params_file, python, ros_args))
                for name, module in chosen
            ],
            env=env,
            run_node_children=True,
        )

    def start(self) -> NodeGraph:
        group = 0  # the first child leads a new process group; the others join it
        # The children know each other as this process's children, not by name alone
        # (pliobot_msgs_py.ros.membership).
        env = {**(os.environ if self.env is None else self.env), GRAPH_OWNER_ENV: str(os.getpid())}
        for name, argv in self.nodes:
            process = subprocess.Popen(
                list(argv),
                env=env,
                process_group=group,
                preexec_fn=_start_node if self.run_node_children else _die_with_parent,
            )
            group = group or process.pid
            self.processes[name] = process
        return self

    def ended(self) -> dict[str, int]:
        """{name: returncode} of the nodes that have exited so far."""
        return {name: p.returncode for name, p in self.processes.items() if p.poll() is not None}

    def stop(
        self, timeout_s: float = 30.0, while_waiting: Callable[[], None] | None = None
    ) -> dict[str, int]:
        """SIGINT to every node still running, the recorder last (once the others have exited:
        it records their last words), each group given up to `timeout_s`, then SIGKILL what is
        left; `while_waiting()` is called between polls (a caller spinning its own node).
        Returns {name: returncode} of all."""
        groups = (
            [n for n in self.processes if n != RECORDER_NAME],
            [n for n in self.processes if n == RECORDER_NAME],
        )
        for names in groups:
            running = [self.processes[n] for n in names if self.processes[n].poll() is None]
            for process in running:
                process.send_signal(signal.SIGCONT)  # a stopped node could not answer SIGINT
                process.send_signal(signal.SIGINT)
            deadline = time.monotonic() + timeout_s
            while any(p.poll() is None for p in running) and time.monotonic() < deadline:
                if while_waiting is not None:
                    while_waiting()
                else:
                    time.sleep(0.02)
            for process in running:
                if process.poll() is None:
                    process.kill()
                process.wait()
        return {name: p.returncode for name, p in self.processes.items()}

    def stopped(self) -> set[str]:
        """The nodes whose process is stopped by a signal (SIGSTOP, SIGTSTP) or a tracer, from
        /proc; the empty set where /proc does not say (the watchdog then names the node from
        the topics alone)."""
        return {
            name
            for name, process in self.processes.items()
            if process.poll() is None and process_stopped(process.pid)
        }

    def sim_ended_the_run(self) -> bool:
        """The sim exited with status 0: it reached its duration (or was stopped)."""
        sim = self.processes.get(SIM)
        return sim is not None and sim.poll() == 0

    def failure(self) -> str | None:
        """'pliobot_controller exited with status 2' (joined by '; ') for the nodes that have
        exited (the sim ending the run with status 0 aside), None while all run."""
        ended = {
            name: status
            for name, status in self.ended().items()
            if not (name == SIM and status == 0)
        }
        if not ended:
            return None
        return "; ".join(
            f"{name} " + (STOPPED_FROM_OUTSIDE if status == 0 else describe_status(status))
            for name, status in ended.items()
        )


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(prog="start_nodes", description=__doc__.splitlines()[0])
    parser.add_argument("params", help="ROS parameter file with a section per node")
    parser.add_argument("--record", action="store_true", help="also start the recorder")
    args = parser.parse_args(argv)
    if not Path(args.params).is_file():
        parser.error(f"no parameter file {args.params}")
    stop = []

    def on_signal(signum, _frame):
        stop.append(signum)

    try:
        domain = domain_id()
    except ParameterError as error:
        print(f"start_nodes: {error}", file=sys.stderr)
        return 2
    previous = {sig: signal.signal(sig, on_signal) for sig in (signal.SIGINT, signal.SIGTERM)}
    lock = DomainLock(domain, f"start_nodes {args.params}")
    try:
        lock.acquire()
    except DomainInUse as error:
        print(f"start_nodes: {error}", file=sys.stderr)
        return DOMAIN_IN_USE_STATUS
    graph = NodeGraph.from_params(args.params, args.record, env=dict(os.environ))
    try:
        graph.start()
        while not stop and not graph.ended():
            time.sleep(0.05)
    finally:
        first = graph.ended()
        statuses = graph.stop()
        lock.release()
        for sig, handler in previous.items():
            signal.signal(sig, handler)
    if stop:
        print(f"start_nodes: {signal.Signals(stop[0]).name}; stopped every node", file=sys.stderr)
        return 128 + stop[0]
    if first:
        for name, status in first.items():
            if name == SIM and status == 0:
                print(f"start_nodes: {name} ended the run; stopped the others", file=sys.stderr)
                return 0
            print(
                f"start_nodes: {name} {describe_status(status)}; stopped the others",
                file=sys.stderr,
            )
        return shell_status(next(iter(first.values())))
    return next((shell_status(s) for s in statuses.values() if s != 0), 0)


if __name__ == "__main__":
    sys.exit(main())
