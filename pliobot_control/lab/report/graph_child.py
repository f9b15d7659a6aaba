"""The report's graph runs, each forked from one server process that has already loaded the
node graph: `python -m pliobot_control.lab.graph.cli FILE --record FILE.mcap` without its start-up.

    results = run_suite(suite.PAPER_SUITE, Path("out"), jobs=2)   # {"piezo": {name: result}}

`run_suite` writes each scenario in each leg model (DIR/NAME.LEG.yaml) and runs it through one
GraphRunServer, which a single run can use alone:

    server = GraphRunServer()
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
import time
from pathlib import Path

import yaml

from pliobot_control.lab.core_loop import run_core
from pliobot_control.lab.graph import cli
from pliobot_control.lab.graph.outcome import EXACT_DATA_STATUSES, EXIT_STATUSES
from pliobot_control.lab.report.suite import GRAPH_LEG_MODELS
from pliobot_control.scenario import load_scenario, resolve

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
        run_core(
            dataclasses.replace(
                scenario,
                duration_s=WARM_DURATION_S,
                sim={**scenario.sim, "sim.leg_compliance": leg},
            )
        )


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
        process = self._context.Process(
            target=_run,
            args=(list(argv), str(log_path), dict(env)),
            name=f"pliobot-run {' '.join(argv)}",
        )
        process.start()
        return process


def run_file(name: str, leg_model: str, out_dir: Path, duration_s: float | None = None) -> Path:
    """DIR/NAME.LEG.yaml: scenario `name` with its leg model named (`sim.leg_compliance`), and
    with `duration_s` if given (quick checks)."""
    document = yaml.safe_load(resolve(name).read_text())
    sim = document.setdefault("sim", {}) or {}
    document["sim"] = sim
    sim.setdefault("sim", {})["leg_compliance"] = leg_model
    if duration_s is not None:
        document["duration_s"] = duration_s
    path = out_dir / f"{Path(name).stem}.{leg_model}.yaml"
    path.write_text(yaml.safe_dump(document))
    return path


def run_suite(
    names,
    out_dir: Path,
    jobs: int = 2,
    progress=print,
    duration_s: float | None = None,
    leg_models=GRAPH_LEG_MODELS,
    finished=None,
) -> dict[str, dict[str, dict]]:
    """Run each scenario in each leg model as `pliobot-run DIR/NAME.LEG.yaml --record
    DIR/NAME.LEG.mcap` (its output in DIR/NAME.LEG.log), each its own process forked warm
    (GraphRunServer), `jobs` at a time; {leg model: {name: returncode, wall_s, record,
    scenario}} in the order of `leg_models` and `names`; `finished(leg, name, result)`, if given,
    is called as each run ends (in completion order). `duration_s` shortens every run. With
    one job every run uses the caller's ROS_DOMAIN_ID (one graph at a time on it); with more,
    run k uses domain (ROS_DOMAIN_ID + 1 + k) % 100 + 1, which another graph on the machine
    must not be using."""
    out_dir.mkdir(parents=True, exist_ok=True)
    base_domain = int(os.environ.get("ROS_DOMAIN_ID", "10"))
    pending = [(name, leg) for name in names for leg in leg_models]
    pending = list(enumerate(pending))
    server = GraphRunServer()
    running: dict[tuple, tuple] = {}
    results: dict[tuple, dict] = {}
    while pending or running:
        while pending and len(running) < jobs:
            index, (name, leg) = pending.pop(0)
            domain = base_domain if jobs == 1 else (base_domain + 1 + index) % 100 + 1
            env = dict(
                os.environ, ROS_DOMAIN_ID=str(domain), ROS_AUTOMATIC_DISCOVERY_RANGE="LOCALHOST"
            )
            source = run_file(name, leg, out_dir, duration_s)
            record = source.with_suffix(".mcap")
            process = server.start(
                [str(source), "--record", str(record)], source.with_suffix(".log"), env
            )
            running[(name, leg)] = (process, time.monotonic(), record, source)
        for key, (process, start, record, source) in list(running.items()):
            if process.exitcode is None:
                continue
            process.join()
            del running[key]
            wall = time.monotonic() - start
            results[key] = {
                "returncode": process.exitcode,
                "wall_s": wall,
                "record": str(record),
                "scenario": str(source),
            }
            if progress:
                rc = process.exitcode
                status = (
                    "ok"
                    if rc == 0
                    else f"ok ({EXIT_STATUSES[rc][0]})"
                    if rc in EXACT_DATA_STATUSES
                    else f"FAILED ({rc})"
                )
                progress(f"[report] {source.stem:28s} {status:12s} {wall:7.1f} s wall")
            if finished:
                name, leg = key
                finished(leg, name, results[key])
        time.sleep(0.2)
    # suite order, not completion order
    return {leg: {name: results[(name, leg)] for name in names} for leg in leg_models}
