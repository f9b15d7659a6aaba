"""Benchmark (not a test): real-time factor of the node graph in-process and with --processes,
and the recording's size per sim second. Prints tables; asserts nothing.

    python test/benchmarks/bench_graph.py [--scenario straight-trot] [--sim-s 2.0] [--repeats 3]
        [--modes "in-process,processes"] [--baseline PATH ...] [--floor] [--profile]

`--baseline PATH` (repeatable): a checkout of another commit (a git worktree, or an exported
tree) run side by side: every repeat runs each mode once for each baseline and once for this
tree, alternately (the order reversed every other repeat), each in a fresh child interpreter
with that tree first on its path (`PYTHONPATH=PATH`, this venv), so all share the machine's
load; the table gives the median real-time factors and their ratios (this tree / baseline),
then each repeat's ratio of the two runs side by side (with `--json`, under "ratios").
The child finds the runner where that commit has it (`pliobot_control.lab.graph.in_process`,
the older `pliobot_control.lab.graph` or `pliobot_control.runner`) and the scenario in that
tree's config/scenarios/, and does one short untimed in-process run first (numba's cache,
imports).

`--floor`: the cost of the messages a tick must carry, measured alone: three nodes named like
the graph's, in one process on one EventsExecutor as `pliobot-run` runs them, pass the per-tick
messages in lockstep (the sim's clock and five state messages, the mission's setpoint, the
controller's rates; every reader the graph has, each an identified subscription, and the
controller's and mission's sim-time clocks, set from the stamps they take) as fixed-layout CDR
bytes, with no simulation and no control law; with `+ reader`, a fourth node reads every per-tick
topic as the recorder does (taken in batches, in publication order, without writing).

`--profile`: one in-process run under cProfile, its time by part (the simulator, the control
law, publishing, the executor, the nodes' Python) and the functions that take the most.
"""

from __future__ import annotations

import argparse
import cProfile
import json
import os
import pstats
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import yaml
from _trees import commit_of

os.environ.setdefault("ROS_DOMAIN_ID", str(os.getpid() % 100 + 1))
os.environ["ROS_AUTOMATIC_DISCOVERY_RANGE"] = "LOCALHOST"

MODES = ("in-process", "in-process + record", "processes", "processes + record")
HERE = Path(__file__).resolve()


def _runner():
    """(load, run_in_process, run_processes, resolve) of the tree first on sys.path."""
    import pliobot_control

    package = Path(pliobot_control.__file__).parent
    if (package / "lab" / "graph" / "in_process.py").is_file():
        from pliobot_control.lab.graph.in_process import run_in_process
        from pliobot_control.lab.graph.node_params import load
        from pliobot_control.lab.graph.processes import run_processes
    elif (package / "lab" / "graph.py").is_file():  # a commit before the runner's split
        from pliobot_control.lab.graph import load, run_in_process, run_processes
    else:  # an older commit: the runner before the lab package
        from pliobot_control.runner import load, run_in_process, run_processes
    from pliobot_control.scenario import resolve

    return load, run_in_process, run_processes, resolve


def _check_tree(tree: Path) -> None:
    """Every project module this interpreter loaded comes from `tree` (an editable install of
    another tree must not stand in for a module the tree lacks)."""
    strays = sorted(
        name
        for name, module in sys.modules.items()
        if name.split(".")[0] in ("pliobot_control", "pliobot_sim", "pliobot_msgs_py")
        and getattr(module, "__file__", None)
        and not Path(module.__file__).resolve().is_relative_to(tree)
    )
    if strays:
        raise SystemExit(f"modules not from {tree}: {', '.join(strays[:5])}")


def _scenario(name: str, sim_s: float, tmp: Path):
    load, _, _, resolve = _runner()
    document = yaml.safe_load(resolve(name).read_text())
    document["duration_s"] = sim_s
    path = tmp / f"{name}.yaml"
    path.write_text(yaml.safe_dump(document))
    return load(path)


def run_mode(scenario, mode: str, tmp: Path) -> tuple[float, float | None]:
    """(real-time factor, MB per sim second or None) of one run of `scenario` in `mode`."""
    _, run_in_process, run_processes, _ = _runner()
    record = (
        tmp / ("r.mcap" if mode.startswith("in-process") else "p.mcap")
        if mode.endswith("record")
        else None
    )
    if mode.startswith("in-process"):
        summary, _ = run_in_process(scenario, str(record) if record else None, progress=None)
    else:
        summary = run_processes(scenario, str(record) if record else None, progress=None)
    if not summary.completed:
        raise SystemExit(f"{mode}: run failed: {summary.reason}")
    size = record.stat().st_size / summary.sim_time_s / 1e6 if record else None
    return summary.real_time_factor, size


def child(args) -> None:
    """One timed run in this interpreter (the tree first on sys.path); prints JSON."""
    tmp = Path(tempfile.mkdtemp(prefix="bench-graph-"))
    if args.mode.startswith("in-process"):
        _, run_in_process, _, _ = _runner()
        run_in_process(_scenario(args.scenario, 0.1, tmp), None, progress=None)  # warm-up
    rtf, size = run_mode(_scenario(args.scenario, args.sim_s, tmp), args.mode, tmp)
    _check_tree(Path.cwd().resolve())
    print(json.dumps({"rtf": rtf, "size": size}))


def run_child(tree: Path, args, mode: str) -> dict:
    # this venv's console scripts first on PATH: an older tree starts its node processes by
    # name (pliobot-sim, ...), which then load that tree's modules through PYTHONPATH
    path = os.pathsep.join([str(Path(sys.executable).parent), os.environ.get("PATH", "")])
    env = dict(
        os.environ, PYTHONPATH=str(tree), PATH=path, ROS_DOMAIN_ID=os.environ["ROS_DOMAIN_ID"]
    )
    command = [
        sys.executable,
        str(HERE),
        "--child",
        "--mode",
        mode,
        "--scenario",
        args.scenario,
        "--sim-s",
        str(args.sim_s),
    ]
    done = subprocess.run(command, cwd=tree, env=env, capture_output=True, text=True)
    if done.returncode:
        raise SystemExit(f"{tree} {mode}: exit {done.returncode}\n{done.stderr[-2000:]}")
    return json.loads(done.stdout.strip().splitlines()[-1])


def side_by_side(args, modes: list[str]) -> None:
    ours = HERE.parents[2]
    bases = [Path(b).resolve() for b in args.baseline]
    trees = {
        f"baseline {i + 1}" if len(bases) > 1 else "baseline": base for i, base in enumerate(bases)
    }
    trees["this tree"] = ours
    results = {(who, mode): [] for who in trees for mode in modes}
    for repeat in range(args.repeats):
        for mode in modes:
            order = list(trees.items()) if repeat % 2 == 0 else list(trees.items())[::-1]
            for who, tree in order:
                results[(who, mode)].append(run_child(tree, args, mode))
                print(
                    f"  repeat {repeat + 1}/{args.repeats} {mode:20s} {who:10s} RTF "
                    f"{results[(who, mode)][-1]['rtf']:.3f}",
                    flush=True,
                )
    print(
        f"\nscenario {args.scenario}, {args.sim_s:g} s sim time, median of {args.repeats} "
        "runs each, the trees alternating, each run in a fresh interpreter"
    )
    for who, tree in trees.items():
        print(f"  {who:10s} {tree} ({commit_of(tree)})")
    median = {key: statistics.median(r["rtf"] for r in runs) for key, runs in results.items()}
    header = (
        f"{'mode':22s}"
        + "".join(f" {who:>10s}" for who in trees)
        + "".join(f" {'/ ' + who:>12s}" for who in trees if who != "this tree")
        + f" {'MB/sim s':>9s}"
    )
    print(header)
    for mode in modes:
        sizes = [r["size"] for r in results[("this tree", mode)] if r["size"] is not None]
        line = f"{mode:22s}" + "".join(f" {median[(who, mode)]:10.3f}" for who in trees)
        line += "".join(
            f" {median[('this tree', mode)] / median[(who, mode)]:11.2f}x"
            for who in trees
            if who != "this tree"
        )
        line += f" {statistics.median(sizes):9.3f}" if sizes else f" {'-':>9s}"
        print(line)
    paired = {
        (who, mode): paired_ratios(results[("this tree", mode)], results[(who, mode)])
        for who in trees
        if who != "this tree"
        for mode in modes
    }
    print("ratio per repeat (this tree / baseline, runs of one repeat paired), min / median / max:")
    for (who, mode), ratios in paired.items():
        print(
            f"  {mode:22s} {who:10s} {min(ratios):.2f} / {statistics.median(ratios):.2f} / "
            f"{max(ratios):.2f}x"
        )
    if args.json and len(bases) == 1:
        args.json.write_text(
            json.dumps(
                {
                    "baseline": commit_of(bases[0]),
                    "this": commit_of(ours),
                    "scenario": args.scenario,
                    "sim_s": args.sim_s,
                    "rows": {
                        mode: {
                            "baseline": median[("baseline", mode)],
                            "this": median[("this tree", mode)],
                            "ratios": paired[("baseline", mode)],
                        }
                        for mode in modes
                    },
                },
                indent=1,
            )
        )
    print(
        "spread (min-max RTF): "
        + "; ".join(
            f"{mode} "
            + ", ".join(
                f"{who} {min(r['rtf'] for r in results[(who, mode)]):.2f}-"
                f"{max(r['rtf'] for r in results[(who, mode)]):.2f}"
                for who in trees
            )
            for mode in modes
        )
    )


def paired_ratios(ours: list[dict], theirs: list[dict]) -> list[float]:
    """This tree's real-time factor over the baseline's, repeat by repeat: the two ran next to
    each other, so each ratio saw one load of the machine (their spread is the benchmark's
    own, which the ratio of two medians hides)."""
    return [mine["rtf"] / base["rtf"] for mine, base in zip(ours, theirs)]


def here_only(args, modes: list[str]) -> None:
    tmp = Path(tempfile.mkdtemp(prefix="bench-graph-"))
    scenario = _scenario(args.scenario, args.sim_s, tmp)
    _, run_in_process, _, _ = _runner()
    run_in_process(_scenario(args.scenario, 0.1, tmp), None, progress=None)  # warm-up
    rows = []
    for mode in modes:
        runs = [run_mode(scenario, mode, tmp) for _ in range(args.repeats)]
        rtfs = [r for r, _ in runs]
        sizes = [s for _, s in runs if s is not None]
        rows.append(
            (
                mode,
                statistics.median(rtfs),
                min(rtfs),
                max(rtfs),
                statistics.median(sizes) if sizes else None,
            )
        )
    print(f"scenario {args.scenario}, {args.sim_s:g} s sim time, median of {args.repeats}")
    print(f"{'mode':22s} {'RTF median':>10s} {'min':>6s} {'max':>6s} {'MB per sim s':>13s}")
    for label, med, lo, hi, size in rows:
        size_text = f"{size:13.3f}" if size is not None else f"{'-':>13s}"
        print(f"{label:22s} {med:10.2f} {lo:6.2f} {hi:6.2f} {size_text}")


# --- the floor: the per-tick messages alone ---------------------------------------------------
def floor_us_per_tick(
    ticks: int, reader: bool, identified: bool = True, sim_time: str = "stamps"
) -> float:
    """Wall time per tick of the graph's per-tick messages alone (module docstring).
    `identified`: each reader an identified subscription (pliobot_msgs_py.ros.senders), as the
    graph's; else a plain rclpy raw subscription. `sim_time`: the controller's and mission's
    (and the reader's) use_sim_time clocks, "stamps" as the graph sets them (from the stamps
    taken, pliobot_msgs_py.ros.sim_time), "rclpy" each with rclpy's TimeSource and its /clock
    subscription (the graph before), "" none."""
    import numpy as np
    import rclpy
    from rclpy.context import Context
    from rclpy.experimental import EventsExecutor
    from rclpy.parameter import Parameter
    from rclpy.qos import QoSProfile

    from pliobot_msgs_py import graph_cdr
    from pliobot_msgs_py.cdr import STAMP_FIRST_TYPES, cdr_leading_stamp_ns
    from pliobot_msgs_py.recorder_node import TAKE_PERIOD_S
    from pliobot_msgs_py.ros import contract
    from pliobot_msgs_py.ros.senders import identified_subscription, take_in_arrival_order
    from pliobot_msgs_py.ros.sim_time import StampClock

    context = Context()
    rclpy.init(context=context, signal_handler_options=rclpy.SignalHandlerOptions.NO)
    executor = EventsExecutor(context=context)
    clock_mode, sim_time = sim_time, [Parameter("use_sim_time", value=bool(sim_time))]
    clock_readers = 1 + (2 + reader if clock_mode == "rclpy" else 0) + reader
    names = contract.GRAPH_NODES
    sim = rclpy.create_node(names["sim"], context=context)
    controller = rclpy.create_node(
        names["controller"], context=context, parameter_overrides=sim_time
    )
    mission = rclpy.create_node(names["mission"], context=context, parameter_overrides=sim_time)
    nodes = [sim, controller, mission]
    if reader:
        nodes.append(
            rclpy.create_node(names["recorder"], context=context, parameter_overrides=sim_time)
        )
    for node in nodes:
        executor.add_node(node)
    clocks = {node: StampClock(node) if clock_mode == "stamps" else None for node in nodes}
    advance = {
        node: clock.advance if clock else (lambda stamp_ns: None) for node, clock in clocks.items()
    }
    state_topics = (
        contract.CLOCK,
        contract.ODOM,
        contract.POSE,
        contract.YAW,
        contract.ACTUATOR_STATES,
        contract.FOOT_CONTACTS,
    )
    pubs = {t.name: sim.create_publisher(t.msg_type, t.name, t.qos) for t in state_topics}
    rates_pub = controller.create_publisher(
        contract.ACTUATOR_RATES.msg_type, contract.ACTUATOR_RATES.name, contract.ACTUATOR_RATES.qos
    )
    setpoint_pub = mission.create_publisher(
        contract.YAW_SETPOINT.msg_type, contract.YAW_SETPOINT.name, contract.YAW_SETPOINT.qos
    )
    ts_ns = 1_000_000
    clock, odom, pose, yaw = graph_cdr.CLOCK, graph_cdr.ODOM, graph_cdr.POSE, graph_cdr.YAW
    states, feet = graph_cdr.ACTUATOR_STATES, graph_cdr.FOOT_CONTACTS
    rates, setpoint = graph_cdr.ACTUATOR_RATES, graph_cdr.YAW_SETPOINT
    rng = np.random.default_rng(0)
    run = {"tick": 0, "done": False, "inputs": {}}

    def publish_state(tick: int) -> None:
        stamp = tick * ts_ns
        values = rng.normal(size=40).tolist()
        pubs["/pliobot/odom"].publish(odom.encode(stamp, values[:7], values[7:13]))
        pubs["/pliobot/actuator_states"].publish(
            states.encode(stamp, values[13:21], values[21:29], values[29:37])
        )
        pubs["/pliobot/pose"].publish(pose.encode(stamp, values[:7]))
        pubs["/pliobot/yaw"].publish(yaw.encode(values[37]))
        pubs["/pliobot/foot_contacts"].publish(feet.encode(stamp, values[:4], values[4:8]))

    def on_rates(data: bytes) -> None:  # the sim: the next clock, then the state
        stamp, _ = rates.read(data)
        tick = stamp // ts_ns + 1
        run["tick"] = tick
        if tick > ticks:
            run["done"] = True
            return
        pubs["/clock"].publish(clock.encode(tick * ts_ns))
        publish_state(tick)

    def on_input(kind: str, data: bytes) -> None:  # the controller: answer odom + states + setpoint
        stamp = cdr_leading_stamp_ns(data)
        if kind == "odom":
            advance[controller](stamp)
        got = run["inputs"].setdefault(stamp, set())
        got.add(kind)
        if len(got) == 3:
            del run["inputs"][stamp]
            rates_pub.publish(rates.encode(stamp, [0.0] * 8))

    def on_clock(data: bytes) -> None:  # the mission: the setpoint of the tick
        stamp = cdr_leading_stamp_ns(data)
        advance[mission](stamp)
        setpoint_pub.publish(setpoint.encode(stamp, 0.0, 0.0, 0.1))

    foreign = lambda source: None  # noqa: E731

    def subscribe(node, topic, callback, wake=True):
        if identified:
            return identified_subscription(
                node, topic, callback, foreign, senders=contract.senders_of(topic), wake=wake
            )
        else:
            node.create_subscription(
                topic.msg_type,
                topic.name,
                callback,
                QoSProfile(
                    history=topic.qos.history,
                    depth=1000,
                    reliability=topic.qos.reliability,
                    durability=topic.qos.durability,
                ),
                raw=True,
            )

    subscribe(sim, contract.ACTUATOR_RATES, on_rates)
    for topic, kind in (
        (contract.ODOM, "odom"),
        (contract.ACTUATOR_STATES, "states"),
        (contract.YAW_SETPOINT, "setpoint"),
    ):
        subscribe(controller, topic, lambda data, kind=kind: on_input(kind, data))
    subscribe(mission, contract.CLOCK, on_clock)
    if reader:
        # as the recorder reads: every per-tick topic, taken every TAKE_PERIOD_S in publication
        # order (identified readers), its clock from every stamp it takes
        batch = [
            subscribe(
                nodes[3],
                topic,
                (lambda data: advance[nodes[3]](cdr_leading_stamp_ns(data)))
                if topic.type_name in STAMP_FIRST_TYPES
                else (lambda data: None),
                wake=False,
            )
            for topic in contract.PER_TICK_TOPICS
        ]
        if identified:
            nodes[3].create_timer(TAKE_PERIOD_S, lambda: take_in_arrival_order(batch))
    deadline = time.monotonic() + 10.0  # discovery: every reader matched
    wanted = {
        "/clock": clock_readers,
        "/pliobot/odom": 1 + reader,
        "/pliobot/actuator_states": 1 + reader,
    }
    while (
        time.monotonic() < deadline
        and not all(pubs[t].get_subscription_count() >= n for t, n in wanted.items())
        or rates_pub.get_subscription_count() < 1 + reader
        or setpoint_pub.get_subscription_count() < 1 + reader
    ):
        executor.spin_once(timeout_sec=0.05)
    for _ in range(40):  # and every sender named by discovery
        executor.spin_once(timeout_sec=0.025)
    start = time.monotonic()
    pubs["/clock"].publish(clock.encode(0))
    publish_state(0)
    while not run["done"] and time.monotonic() - start < 600:
        executor.spin_once(timeout_sec=1.0)
    wall = time.monotonic() - start
    ticks_done = run["tick"]
    executor.shutdown()
    for node in nodes:
        node.destroy_node()
    rclpy.try_shutdown(context=context)
    return wall / max(ticks_done, 1) * 1e6


FLOOR_CASES = (
    ("as the graph: identified readers, stamp clocks", dict(reader=False)),
    ("  + a reader of every per-tick topic (recording)", dict(reader=True)),
    ("identified readers, rclpy's time-source clocks", dict(reader=False, sim_time="rclpy")),
    ("identified readers, no sim-time clocks", dict(reader=False, sim_time="")),
    (
        "plain rclpy raw readers, no sim-time clocks",
        dict(reader=False, identified=False, sim_time=""),
    ),
)


def floor(args) -> None:
    ticks = round(args.sim_s * 1000)
    results = {label: [] for label, _ in FLOOR_CASES}
    for _ in range(args.repeats):  # interleaved, like the side-by-side runs
        for label, kwargs in FLOOR_CASES:
            results[label].append(floor_us_per_tick(ticks, **kwargs))
    print(
        f"floor: the 8 per-tick messages alone (no simulation, no control law), in one "
        f"process, {ticks} ticks, median of {args.repeats}"
    )
    print(f"{'what':52s} {'us/tick':>8s} {'min':>6s} {'max':>6s} {'RTF bound':>10s}")
    for label, values in results.items():
        med = statistics.median(values)
        print(f"{label:52s} {med:8.0f} {min(values):6.0f} {max(values):6.0f} {1000.0 / med:10.2f}")


# --- the profile ---------------------------------------------------------------------------------
PARTS = (
    (
        "the simulator (pliobot_sim, pybullet)",
        lambda f, n: "pliobot_sim/" in f and not f.endswith("sim_node.py") or "pybullet" in n,
    ),
    (
        "the control law (pliobot_control)",
        lambda f, n: "pliobot_control/" in f and not f.endswith("_node.py") and "/lab/" not in f,
    ),
    (
        "publishing (rclpy publish: DDS delivery)",
        lambda f, n: "rclpy._rclpy_pybind11.publish" in n or f.endswith("rclpy/publisher.py"),
    ),
    (
        "the executor (spin, C++, incl. its takes)",
        lambda f, n: "spin_until_future_complete" in n or "spin_once" in n,
    ),
    (
        "taking and dispatching (senders.py, ctypes)",
        lambda f, n: f.endswith("senders.py") or "ctypes" in f or "string_at" in n,
    ),
    (
        "the nodes' Python (nodes, cdr, convert, mcap_io)",
        lambda f, n: f.endswith("_node.py") or "pliobot_msgs_py/" in f,
    ),
    ("rclpy's Python (clocks, time sources, timers)", lambda f, n: "/rclpy/" in f),
    ("numpy", lambda f, n: "numpy" in f or "numpy" in n),
)


def profile(args) -> None:
    tmp = Path(tempfile.mkdtemp(prefix="bench-graph-"))
    _, run_in_process, _, _ = _runner()
    scenario = _scenario(args.scenario, args.sim_s, tmp)
    run_in_process(_scenario(args.scenario, 0.1, tmp), None, progress=None)  # warm-up
    profiler = cProfile.Profile()
    profiler.enable()
    summary, _ = run_in_process(scenario, None, progress=None)
    profiler.disable()
    stats = pstats.Stats(profiler)
    ticks = max(summary.ticks, 1)
    parts = {label: 0.0 for label, _ in PARTS}
    parts["other"] = 0.0
    for (filename, _, name), (_, _, tottime, _, _) in stats.stats.items():
        for label, test in PARTS:
            if test(filename, name):
                parts[label] += tottime
                break
        else:
            parts["other"] += tottime
    total = sum(parts.values())
    print(
        f"profile: {args.scenario} in-process, {summary.ticks} ticks, RTF "
        f"{summary.real_time_factor:.2f} under cProfile (which inflates Python-heavy parts); "
        f"own time by part"
    )
    print(f"{'part':50s} {'us/tick':>8s} {'share':>6s}")
    for label, seconds in sorted(parts.items(), key=lambda kv: -kv[1]):
        print(f"{label:50s} {seconds / ticks * 1e6:8.1f} {seconds / total:6.1%}")
    print()
    stats.sort_stats("tottime").print_stats(args.top)


def main() -> None:
    parser = argparse.ArgumentParser()
    parser.add_argument("--scenario", default="straight-trot")
    parser.add_argument("--sim-s", type=float, default=2.0)
    parser.add_argument("--repeats", type=int, default=3)
    parser.add_argument(
        "--modes", default=",".join(MODES), help="comma-separated subset of the four modes"
    )
    parser.add_argument(
        "--baseline", action="append", help="a checkout of a commit to compare with (repeatable)"
    )
    parser.add_argument("--floor", action="store_true", help="the per-tick messages alone")
    parser.add_argument(
        "--json",
        type=Path,
        help="with one --baseline: also write the medians here (test/benchmarks/speed.py)",
    )
    parser.add_argument("--profile", action="store_true", help="one in-process run, profiled")
    parser.add_argument("--top", type=int, default=25, help="--profile: functions listed")
    parser.add_argument("--child", action="store_true", help=argparse.SUPPRESS)
    parser.add_argument("--mode", help=argparse.SUPPRESS)
    args = parser.parse_args()
    modes = [m.strip() for m in args.modes.split(",")]
    unknown = [m for m in modes if m not in MODES]
    if unknown:
        parser.error(f"--modes: unknown {unknown}; choose from {', '.join(MODES)}")
    if args.child:
        child(args)
    elif args.floor:
        floor(args)
    elif args.profile:
        profile(args)
    elif args.baseline:
        side_by_side(args, modes)
    else:
        here_only(args, modes)


if __name__ == "__main__":
    main()
