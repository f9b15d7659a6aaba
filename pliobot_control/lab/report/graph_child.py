"""The report's graph runs, each forked from one server process that has already loaded the
node graph: `python -m pliobot_control.lab.graph.cli FILE --record FILE.mcap` without its start-up.

    server = GraphRunServer()                       # once per suite
    process = server.start([str(scenario), "--record", str(record)], log_path, env)
    process.join(); process.exitcode                # pliobot-run's exit status

A fresh interpreter spends about 2 s of CPU before a run's first tick: ~1.2 s importing rclpy,
numba and the nodes, ~0.8 s loading the simulator's and the controller's compiled kernels from
numba's cache. The suite's 27 graph runs paid it 27 times. Here a multiprocessing fork server
(started by exec, not forked from the report's threads) imports graph_server_preload once: the
imports, then one short core run in each leg model (`warm`), which loads every kernel a run uses
and closes its pybullet client. Each graph run is then a fork of that server: no ROS context, no
DDS participant and no pybullet client exist before the fork, so the child starts as a fresh
process would (its own ROS domain from `env`, its output in its own log), only warm.
"""

from __future__ import annotations

import dataclasses
import multiprocessing
import os
import sys

from pliobot_control.lab.graph import cli
from pliobot_control.lab.core_loop import run_core
from pliobot_control.scenario import load_scenario

WARM_SCENARIO = "straight-trot"
"""The scenario whose first ticks `warm` runs: closed-loop, so the mission, the PID and the
controller's pair kernel are all called."""
WARM_DURATION_S = 0.005
"""Sim time of the warm-up runs: five control ticks, enough to call every kernel once."""
WARM_LEG_MODELS = ("piezo", "rigid")
PRELOAD = "pliobot_control.lab.report.graph_server_preload"
"""The module the fork server imports before its first fork (it calls `warm`)."""


def warm() -> None:
    """One short core run per leg model: every compiled kernel loaded into this process."""
    scenario = load_scenario(WARM_SCENARIO)
    for leg in WARM_LEG_MODELS:
        run_core(dataclasses.replace(scenario, duration_s=WARM_DURATION_S,
                                     sim={**scenario.sim, "sim.leg_compliance": leg}))


def _run(argv: list[str], log_path: str, env: dict[str, str]) -> None:
    """In the forked child: `env` set, stdout and stderr (Python's and the C libraries') into
    `log_path`, then pliobot-run's main; its status is the process's exit code."""
    os.environ.update(env)
    fd = os.open(log_path, os.O_WRONLY | os.O_CREAT | os.O_TRUNC, 0o644)
    for stream in (1, 2):
        os.dup2(fd, stream)
    os.close(fd)
    sys.exit(cli.main(argv))


def warm_context() -> multiprocessing.context.BaseContext:
    """multiprocessing's forkserver context, its server (one per process that uses it) preloading
    PRELOAD: every process started through it is forked warm. Its callers' main module must be
    safe to import (multiprocessing's rule for the forkserver and spawn methods)."""
    context = multiprocessing.get_context("forkserver")
    context.set_forkserver_preload([PRELOAD])
    return context


class GraphRunServer:
    """Graph runs forked from a server that imported PRELOAD (and so ran `warm`) once."""

    def __init__(self):
        self._context = warm_context()

    def start(self, argv: list[str], log_path, env: dict[str, str]) -> multiprocessing.Process:
        """pliobot-run `argv` in a forked child, started; join it for its exit code."""
        process = self._context.Process(target=_run, args=(list(argv), str(log_path), dict(env)),
                                        name=f"pliobot-run {' '.join(argv)}")
        process.start()
        return process
