"""Benchmark: the controller core's cost per tick, side by side across source trees, on recorded
states.

A script, not a test (not collected; prints, never asserts a time).

    .venv/bin/python test/benchmarks/bench_controller.py [--tree NAME=PATH ...] [--repeats 15]
        [--passes 1] [--seconds 3] [--counts]

1. Record: this tree's core loop (pliobot_control.lab.core_loop.run_core) runs the first
   `--seconds` of each scenario of CASES, and every call it makes to the controller core
   (`update`, `update_open_loop`, `hold_neutral`: time, yaw, setpoint, the measured actuator
   positions, the base step) is kept with the rates it returned. The cases cover both gaits in
   the open loop and in the closed loop of the bounded scenario families (straight, steering,
   path).
2. Replay, interleaved: one worker process per tree (this one, and each `--tree NAME=PATH`, run
   with this interpreter and PYTHONPATH=PATH; the worker prints where it imported
   pliobot_control from) builds its own ControllerConfig from the recorded values (fields it does
   not have are dropped, renamed ones mapped) and its own leg from its config/leg.yaml, then
   replays a case's calls `--passes` times, timing every call with perf_counter_ns. For each
   repeat the trees take turns on each case, in a rotated order, so a load that comes and goes
   on a shared machine falls on all of them alike. A repeat's figure is the median per-call
   time; the table gives the median of the repeats' figures and their minimum, each tree's
   ratio to this tree as the median of the repeats' paired ratios (the two measured back to
   back, so a load that changes between repeats cancels), and whether its rates equal the
   recorded ones to the last bit (they must for a tree with the same arithmetic: a tree with
   other config values or another leg gives other rates, and its timing is then of the same
   calls on its own robot). A baseline commit is timed from a checkout of it, for example
   `git worktree add ../base <commit>` and `--tree base=../base`.
3. `--counts`: the math-module and IK calls per tick in this tree, and a hand count of the
   multiplies from the source. They are counted on the plain-Python oracle
   (test/control/reference_controller.py), whose tick makes the compiled tick's calls in the
   same order (the kernel makes them in libm, out of sight).
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import math
import os
import pickle
import platform
import statistics
import subprocess
import sys
import tempfile
from pathlib import Path

REPO = Path(__file__).resolve().parents[2]
for _path in (REPO, REPO / "test" / "control"):
    if str(_path) not in sys.path:
        sys.path.insert(0, str(_path))

import numpy as np  # noqa: E402
import reference_controller  # noqa: E402

import pliobot_sim.model.kinematics as kinematics_module  # noqa: E402
from pliobot_control.controller import (  # noqa: E402
    ControllerConfig,
    LocomotionController,
    PlantLimits,
)
from pliobot_control.lab.core_loop import run_core  # noqa: E402
from pliobot_control.scenario import load_scenario  # noqa: E402

CASES = (  # (scenario, what it exercises)
    ("open-trot-quintic", "open loop, trot"),
    ("open-pace-quintic", "open loop, pace"),
    ("straight-trot", "closed loop, trot"),
    ("straight", "closed loop, pace"),
    ("steering-trot", "closed loop, trot, 30 deg step at 2 s"),
    ("steering", "closed loop, pace, 30 deg step at 2 s"),
    ("path-square", "closed loop (path), trot"),
)

# ControllerConfig fields renamed since older trees: the name there -> the recorded value's name
ALIASES = {"max_rate_m_per_s": "rate_limit_m_per_s", "stroke_limit_m": "amplitude_limit_m"}

# --- the worker: runs in each tree's own process ----------------------------------------------
WORKER = r"""
import dataclasses, json, pickle, sys, time
import numpy as np
import pliobot_control
from pliobot_control.controller import ControllerConfig, LocomotionController
try:
    from pliobot_control.controller import PlantLimits
except ImportError:  # older trees: the config read the plant's limits from the files
    PlantLimits = None
try:
    from pliobot_sim.model.kinematics import LegKinematics
except ImportError:  # older trees
    from pliobot_control.kinematics import LegKinematics

ALIASES = json.loads(sys.argv[2])
with open(sys.argv[1], "rb") as f:
    recording = pickle.load(f)
leg = LegKinematics.from_config()
print(json.dumps({"path": pliobot_control.__file__}), flush=True)

def build(case):
    values = case["config"]
    fields = {}
    for field in dataclasses.fields(ControllerConfig):
        name = ALIASES.get(field.name, field.name)
        if name in values and field.init:
            fields[field.name] = values[name]
    config = ControllerConfig(**fields)
    ctl = (LocomotionController(config, leg) if PlantLimits is None
           else LocomotionController(config, leg, PlantLimits.from_config()))
    calls = [(getattr(ctl, method), args) for method, args in case["calls"]]
    return ctl, calls

controllers = {name: build(case) for name, case in recording.items()}
clock = time.perf_counter_ns
for line in sys.stdin:
    name, passes = line.split()
    ctl, calls = controllers[name]
    case = recording[name]
    samples = []
    equal = 0
    for k in range(int(passes)):
        ctl.reset(*case["reset"])
        if k == 0:
            for (call, args), expected in zip(calls, case["rates"]):
                start = clock()
                rates = call(*args)
                samples.append(clock() - start)
                equal += rates.tobytes() == expected
        else:
            for call, args in calls:
                start = clock()
                call(*args)
                samples.append(clock() - start)
    samples.sort()
    print(json.dumps({"median_us": samples[len(samples) // 2] / 1e3,
                      "mean_us": sum(samples) / len(samples) / 1e3,
                      "equal": equal, "calls": len(calls)}), flush=True)
"""


def record(seconds: float) -> dict:
    """Run each case's scenario through this tree's core loop; keep every controller call."""
    default_leg = kinematics_module.LegKinematics.from_config().geometry
    recording = {}
    methods = ("update", "update_open_loop", "hold_neutral")
    originals = {m: getattr(LocomotionController, m) for m in methods}
    for name, _ in CASES:
        calls, rates, cores = [], [], []

        def recorder(method, calls, rates, cores):
            original = originals[method]

            def wrapped(self, *args, **kwargs):
                if not cores:
                    cores.append((self, self.leg.geometry, self.t_s, list(self._commanded)))
                args = args + tuple(kwargs.values())  # base_step_m is the only keyword
                out = original(self, *args)
                kept = tuple(np.array(a).copy() if isinstance(a, np.ndarray) else a for a in args)
                calls.append((method, kept))
                rates.append(out.tobytes())
                return out

            return wrapped

        for m in methods:
            setattr(LocomotionController, m, recorder(m, calls, rates, cores))
        try:
            run_core(dataclasses.replace(load_scenario(name), duration_s=seconds))
        finally:
            for m, original in originals.items():
                setattr(LocomotionController, m, original)
        core, geometry, t0, commanded = cores[0]
        config = core.config
        values = {f.name: getattr(config, f.name) for f in dataclasses.fields(config)}
        values.update(
            control_period_s=core.control_period_s,
            max_control_m=config.max_control_m,
            amplitude_limit_m=core.driving.amplitude_limit_m,
        )
        recording[name] = {
            "config": values,
            "calls": calls,
            "rates": rates,
            "reset": (t0, commanded),
            "default_leg": geometry == default_leg,
        }
    return recording


def start_worker(path: Path, recording_file: str):
    env = dict(os.environ, PYTHONPATH=str(path))
    proc = subprocess.Popen(
        [sys.executable, "-P", "-c", WORKER, recording_file, json.dumps(ALIASES)],
        cwd=str(path),
        env=env,
        text=True,
        stdin=subprocess.PIPE,
        stdout=subprocess.PIPE,
    )
    imported = json.loads(proc.stdout.readline())["path"]
    if not Path(imported).resolve().is_relative_to(path.resolve()):
        raise SystemExit(f"worker for {path} imported pliobot_control from {imported}")
    return proc, imported


def ask(proc, case: str, passes: int) -> dict:
    proc.stdin.write(f"{case} {passes}\n")
    proc.stdin.flush()
    return json.loads(proc.stdout.readline())


def _verdict(same: int, calls: int) -> str:
    """'yes' when every recorded call's rates came back equal, else how many of them did."""
    return "yes" if same == calls else f"no ({same:d} of {calls:d})"


def compare(trees: dict[str, Path], repeats: int, passes: int, seconds: float) -> None:
    print(
        f"# recording {seconds:g} s of {len(CASES)} scenarios through this tree's core loop "
        f"({REPO}) ...",
        flush=True,
    )
    recording = record(seconds)
    with tempfile.TemporaryDirectory() as tmp:
        recording_file = os.path.join(tmp, "recording.pkl")
        with open(recording_file, "wb") as f:
            pickle.dump(recording, f)
        workers = {}
        for name, path in trees.items():
            workers[name], imported = start_worker(path, recording_file)
            commit = subprocess.run(
                ["git", "-C", str(path), "rev-parse", "--short", "HEAD"],
                capture_output=True,
                text=True,
            ).stdout.strip()
            dirty = subprocess.run(
                [
                    "git",
                    "-C",
                    str(path),
                    "status",
                    "--porcelain",
                    "--",
                    "pliobot_control",
                    "pliobot_sim",
                ],
                capture_output=True,
                text=True,
            ).stdout.strip()
            print(
                f"# {name:6s} {commit}{' + uncommitted changes' if dirty else ''}: "
                f"pliobot_control from {imported}"
            )
        results = {(n, c): [] for n in trees for c, _ in CASES}
        equal = {}
        names = list(trees)
        try:
            for r in range(repeats):
                for c, _ in CASES:
                    for n in names[r % len(names) :] + names[: r % len(names)]:
                        out = ask(workers[n], c, passes)
                        results[(n, c)].append(out["median_us"])
                        equal[(n, c)] = (out["equal"], out["calls"])
        finally:
            for proc in workers.values():
                proc.stdin.close()
                proc.wait()
    this = names[-1]
    print(
        f"# python {platform.python_version()}, numpy {np.__version__}, {platform.machine()}, "
        f"{os.cpu_count()} cpus, load average {os.getloadavg()[0]:.2f} at the end; "
        f"{repeats} repeats x {passes} passes of each recording, trees interleaved"
    )
    print(
        "# us: median over repeats of each repeat's median per call (min over repeats); "
        f"ratio: median over repeats of the paired ratio tree / {this}, measured back to back"
    )
    print()
    width = 38
    head = (
        f"{'case':{width}s} | {'calls':>5s} | "
        + " | ".join(f"{n + ' us':>8s} {'(min)':>7s}" for n in names)
        + " | "
        + " | ".join(f"{n + '/' + this:>11s}" for n in names[:-1])
        + " | rates equal to the recording"
    )
    print(head)
    print("-" * len(head))
    ratios = {n: [] for n in names[:-1]}
    for c, what in CASES:
        med = {n: statistics.median(results[(n, c)]) for n in names}
        cells = " | ".join(f"{med[n]:8.2f} {min(results[(n, c)]):7.2f}" for n in names)
        paired = {
            n: statistics.median(a / b for a, b in zip(results[(n, c)], results[(this, c)]))
            for n in names[:-1]
        }
        for n in names[:-1]:
            ratios[n].append(paired[n])
        ratio_cells = " | ".join(f"{paired[n]:10.2f}x" for n in names[:-1])
        bits = ", ".join(f"{n} {_verdict(*equal[(n, c)])}" for n in names)
        leg_note = "" if recording[c]["default_leg"] else " (scenario leg differs from leg.yaml)"
        print(
            f"{c + ': ' + what:{width}.{width}s} | {equal[(names[0], c)][1]:5d} | {cells} | "
            f"{ratio_cells} | {bits}{leg_note}"
        )
    print()
    for n in names[:-1]:
        print(
            f"# {n}/{this}: median over cases {statistics.median(ratios[n]):.2f}x, "
            f"min {min(ratios[n]):.2f}x, max {max(ratios[n]):.2f}x"
        )


# --- counts (this tree) -----------------------------------------------------------------------


class CountingMath:
    """Stands in for the `math` module and counts calls of its functions."""

    def __init__(self):
        self.counts: dict[str, int] = {}

    def __getattr__(self, name):
        value = getattr(math, name)
        if not callable(value):
            return value

        def counted(*args):
            self.counts[name] = self.counts.get(name, 0) + 1
            return value(*args)

        return counted


def count_one_tick(gait: str, trajectory: str, ticks: int = 200):
    """Average math calls and IK calls per tick over `ticks` closed-loop ticks of the oracle
    (reference_controller.ReferenceController, the tick in the kernel's order, with its memo)."""
    counter = CountingMath()
    saved_math, saved_ik = reference_controller.math, reference_controller._ik
    ik_calls = [0]

    def counting_ik(leg, x, y):
        ik_calls[0] += 1
        return saved_ik(leg, x, y)

    t = [k * 1e-3 for k in range(ticks)]
    try:
        reference_controller.math = counter
        reference_controller._ik = counting_ik
        controller = reference_controller.ReferenceController(
            ControllerConfig.from_config(gait=gait, trajectory=trajectory),
            kinematics_module.LegKinematics.from_config(),
            PlantLimits.from_config(),
        )
        counter.counts.clear()
        ik_calls[0] = 0
        for k in range(ticks):
            controller.update(t[k], 0.05 * math.sin(3.0 * t[k]), 0.2 if k > ticks // 2 else 0.0)
    finally:
        reference_controller.math, reference_controller._ik = saved_math, saved_ik
    return {k: v / ticks for k, v in sorted(counter.counts.items())}, ik_calls[0] / ticks


# Hand count from the source (multiplies and divides; adds/compares not listed), per call.
HAND_COUNT = [
    ("yaw_error_deg (Eq. 49)", "1 mul (degrees) + 1 mod", 1),
    ("PID.update (Eq. 47)", "4 mul + 1 div", 5),
    ("allocation (Eq. 48)", "1 div (u / eta), 2 add, 4 compare", 1),
    ("gait phases", "1 mul + 2 mod (one per pair)", 1),
    (
        "trajectory.unit_shape, per group (2 per tick)",
        "<= 14 mul + 1 mod (x and y quintic pieces)",
        28,
    ),
    ("foot targets, 4 legs", "4 mul (S fx) + 2 mul (h fy, one per pair)", 6),
    ("leg IK, per call (LegKinematics.scalar_ik)", "21 mul + 1 div", None),
    ("limits, 8 actuators", "8 mul (delta / Ts as delta * (1/Ts))", 8),
]


def counts() -> None:
    found = {}
    for gait in ("pace", "trot"):
        for trajectory in ("quintic", "cycloid"):
            found[(gait, trajectory)] = count_one_tick(gait, trajectory)
    print("# math-module calls per closed-loop tick (a counting stand-in for `math`):")
    for (gait, trajectory), (math_calls, ik_calls) in found.items():
        total = sum(math_calls.values())
        calls = ", ".join(f"{name} {n:.2f}" for name, n in math_calls.items())
        print(f"  {gait:5s} {trajectory:8s}: {total:5.2f} calls ({calls}); IK calls {ik_calls:.2f}")
    print()
    print("# multiplies/divides per tick, hand count from the source:")
    ik_calls = found[("pace", "quintic")][1]
    total = 0
    for what, ops, n in HAND_COUNT:
        if n is None:
            n = 22 * ik_calls
            ops = f"{ops}  x {ik_calls:.0f} calls (pace)"
        total += n
        print(f"  {what:58s} {ops}")
    print(f"  {'total, pace/quintic':58s} ~{total:.0f} mul/div")


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument(
        "--tree",
        action="append",
        default=[],
        metavar="NAME=PATH",
        help="another source tree to time beside this one (repeatable)",
    )
    parser.add_argument("--repeats", type=int, default=15)
    parser.add_argument("--passes", type=int, default=1)
    parser.add_argument("--seconds", type=float, default=3.0, help="sim seconds recorded per case")
    parser.add_argument("--counts", action="store_true", help="also count math and IK calls")
    args = parser.parse_args(argv)
    trees = {}
    for item in args.tree:
        name, sep, path = item.partition("=")
        if not sep or not name or not Path(path).is_dir():
            parser.error(f"--tree {item!r}: expected NAME=PATH with PATH a directory")
        trees[name] = Path(path).resolve()
    trees["this"] = REPO
    compare(trees, args.repeats, args.passes, args.seconds)
    if args.counts:
        print()
        counts()
    return 0


if __name__ == "__main__":
    sys.exit(main())
