"""Start the node graph as separate processes, without launch files.

    python -m pliobot_control.lab.start_nodes PARAMS.yaml [--record]

PARAMS.yaml holds every node's section (`pliobot-run --processes` writes one); each node also
reads the project's config/*.yaml through its defaults. Each node is the `main()` of its
executable (the same functions `[project.scripts]` installs) run by this very interpreter,
`sys.executable -P -c "from MODULE import main; main()" --ros-args --params-file PARAMS.yaml`, so
the nodes come from the installation that starts them, whether or not its bin/ is on PATH.

SIGINT or SIGTERM stops all nodes (SIGINT to each: the recorder finishes its MCAP file). When a
node exits by itself, the others are stopped and it is named with its status. Exit status: that
node's (128 + N when killed by signal N), else the first non-zero status of a stopped node, else 0.
`NodeGraph` does the same for a caller in Python (`pliobot-run --processes`).
"""

from __future__ import annotations

import argparse
import dataclasses
import os
import signal
import subprocess
import sys
import time
from pathlib import Path
from typing import Sequence

RECORDER = ("pliobot_recorder", "pliobot_msgs_py.recorder_node")
NODES = (("pliobot_controller", "pliobot_control.controller_node"),
         ("pliobot_mission", "pliobot_control.mission_node"),
         ("pliobot_sim", "pliobot_sim.sim_node"))
"""(node name, module with main()) in start order; the sim last: it waits for its readers."""


def node_command(module: str, params_file: str | Path, python: str = sys.executable) -> list[str]:
    """The command line that runs one node with its parameters."""
    # -P: no current directory on sys.path, as for an installed executable, so a checkout in
    # the working directory cannot shadow the installation the caller runs from.
    return [python, "-P", "-c", f"from {module} import main; main()",
            "--ros-args", "--params-file", str(params_file)]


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

    `nodes` is a sequence of (name, argv); `NodeGraph.from_params(...)` builds the project's."""

    nodes: Sequence[tuple[str, Sequence[str]]]
    env: dict | None = None
    processes: dict = dataclasses.field(default_factory=dict)

    @classmethod
    def from_params(cls, params_file: str | Path, record: bool = False, env: dict | None = None,
                    python: str = sys.executable) -> "NodeGraph":
        chosen = ((RECORDER,) if record else ()) + NODES
        return cls([(name, node_command(module, params_file, python)) for name, module in chosen],
                   env=env)

    def start(self) -> "NodeGraph":
        group = 0  # the first child leads a new process group; the others join it
        for name, argv in self.nodes:
            process = subprocess.Popen(list(argv), env=self.env, process_group=group)
            group = group or process.pid
            self.processes[name] = process
        return self

    def ended(self) -> dict[str, int]:
        """{name: returncode} of the nodes that have exited so far."""
        return {name: p.returncode for name, p in self.processes.items() if p.poll() is not None}

    def stop(self, timeout_s: float = 30.0) -> dict[str, int]:
        """SIGINT to every node still running, wait up to `timeout_s` for all, then SIGKILL what
        is left; returns {name: returncode} of all."""
        for process in self.processes.values():
            if process.poll() is None:
                process.send_signal(signal.SIGINT)
        deadline = time.monotonic() + timeout_s
        for process in self.processes.values():
            try:
                process.wait(timeout=max(0.0, deadline - time.monotonic()))
            except subprocess.TimeoutExpired:
                process.kill()
                process.wait()
        return {name: p.returncode for name, p in self.processes.items()}

    def failure(self) -> str | None:
        """'pliobot_controller exited with status 2' (joined by '; ') for the nodes that have
        exited, None while all run."""
        ended = self.ended()
        if not ended:
            return None
        return "; ".join(f"{name} {describe_status(status)}" for name, status in ended.items())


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

    previous = {sig: signal.signal(sig, on_signal) for sig in (signal.SIGINT, signal.SIGTERM)}
    graph = NodeGraph.from_params(args.params, args.record, env=dict(os.environ))
    try:
        graph.start()
        while not stop and not graph.ended():
            time.sleep(0.05)
    finally:
        first = graph.ended()
        statuses = graph.stop()
        for sig, handler in previous.items():
            signal.signal(sig, handler)
    if first:
        for name, status in first.items():
            print(f"start_nodes: {name} {describe_status(status)}; stopped the others",
                  file=sys.stderr)
        return shell_status(next(iter(first.values())))
    return next((shell_status(s) for s in statuses.values() if s != 0), 0)


if __name__ == "__main__":
    sys.exit(main())
