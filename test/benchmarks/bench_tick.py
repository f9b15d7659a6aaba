"""Benchmark (not a test): the simulator core's real-time factor beside a baseline commit's, in one
run on one machine. Prints a table of medians and ratios; asserts nothing.

    git worktree add /tmp/base 1c6905a
    python test/benchmarks/bench_tick.py --baseline /tmp/base [--repeats 5] [--sim-s 0.5]

Each repeat runs one fresh process per tree (this one and the baseline, alternately, so a noisy
neighbour slows both alike), with that tree first on sys.path and the same interpreter. In each
process, after a warm-up (numba compiles or loads its kernels): the robot standing (zero rates);
walking, the open-loop trot at 40 Hz, S = 1 mm, with the rates replayed from a list recorded
beforehand (the simulator alone); and the same trot with the controller core computing the rates
every tick (what a closed loop pays); and the floor of this design, the pybullet calls a tick
makes with nothing else (the robot falls freely: Bullet's cost does not depend on the contact,
which is ours). Real-time factor = simulated s / wall s.
"""

from __future__ import annotations

import argparse
import json
import os
import statistics
import subprocess
import sys
from pathlib import Path

from _trees import commit_of

HERE = Path(__file__).resolve().parents[2]

# Runs in the child, against either tree: only APIs both have (Simulator, SimConfig.from_config,
# LocomotionController.update_open_loop).
_CHILD = r"""
import json, sys, time
import numpy as np
try:
    from pliobot_sim.config import SimConfig
except ImportError:                                   # the layout before the package split
    from pliobot_sim.simulator import SimConfig
from pliobot_sim.simulator import Simulator
from pliobot_control.controller import ControllerConfig, LocomotionController
import pliobot_sim
assert pliobot_sim.__file__.startswith(sys.argv[1]), pliobot_sim.__file__
sim_s = float(sys.argv[2])
try:
    from pliobot_control.controller import PlantLimits
except ImportError:                                   # before the plant's limits were passed
    PlantLimits = None
sim = Simulator(SimConfig.from_config())
ts = (sim.config.control_period_s if PlantLimits is not None
      else sim.config.sim.control_period_s)
ticks = int(round(sim_s / ts))

def trot(record=None, replay=None):
    st = sim.reset()
    config = ControllerConfig.from_config(gait="trot")
    ctl = (LocomotionController(config, sim.config.kinematics) if PlantLimits is None else
           LocomotionController(config, sim.config.kinematics,
                                PlantLimits.of(sim.config.timing, sim.config.piezo)))
    ctl.reset(st.time_s, st.actuator_position_m)
    t0 = time.perf_counter()
    for k in range(ticks):
        if replay is not None:
            rates = replay[k]
        else:
            rates = ctl.update_open_loop(st.time_s, 1e-3, 1e-3, st.actuator_position_m)
            if record is not None:
                record.append(rates)
        st = sim.step(rates)
    return sim_s / (time.perf_counter() - t0), st

def standing():
    sim.reset()
    zeros = np.zeros(8)
    t0 = time.perf_counter()
    for _ in range(ticks):
        sim.step(zeros)
    return sim_s / (time.perf_counter() - t0)

def pybullet_alone():
    # The floor: per tick only the pybullet calls this design's tick makes, zero wrench: per
    # sub-step force, torque, step and (but for the first, which starts from the state's read)
    # the base pose and velocity; then the state's pose and velocity.
    try:
        from pliobot_sim.bullet import pb
    except ImportError:
        import pybullet as pb
    sim.reset()
    body, cid, n = sim.robot.body_id, sim.client._client, sim.config.sim.substeps
    get_pose, get_velocity = pb.getBasePositionAndOrientation, pb.getBaseVelocity
    force, torque = pb.applyExternalForce, pb.applyExternalTorque
    step, world = pb.stepSimulation, pb.WORLD_FRAME
    zero = (0.0, 0.0, 0.0)
    pos, _ = get_pose(body, cid)
    t0 = time.perf_counter()
    for _ in range(ticks):
        for j in range(n):
            if j:
                pos, orn = get_pose(body, cid)
                get_velocity(body, cid)
            force(body, -1, zero, pos, world, cid)
            torque(body, -1, zero, world, cid)
            step(cid)
        pos, orn = get_pose(body, cid)
        get_velocity(body, cid)
    return sim_s / (time.perf_counter() - t0)

rates = []
trot(record=rates)                                   # warm-up, and the rates to replay
out = {"standing": standing()}
out["walking, simulator alone"], st = trot(replay=rates)
out["walking, with the controller"], _ = trot()
out["pybullet calls alone (the floor)"] = pybullet_alone()
out["final x (cm)"] = float(st.position_m[0]) * 100.0
print(json.dumps(out))
"""


def run_once(tree: Path, sim_s: float) -> dict:
    env = {**os.environ, "PYTHONPATH": str(tree)}
    done = subprocess.run(
        [sys.executable, "-c", _CHILD, str(tree), str(sim_s)],
        cwd=tree,
        env=env,
        capture_output=True,
        text=True,
        check=True,
    )
    return json.loads(done.stdout.strip().splitlines()[-1])


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument(
        "--baseline", type=Path, required=True, help="a checkout of the baseline commit"
    )
    parser.add_argument("--repeats", type=int, default=5)
    parser.add_argument(
        "--sim-s", type=float, default=0.5, help="simulated seconds per measurement"
    )
    parser.add_argument(
        "--json", type=Path, help="also write the medians here (docs/speed.md's generator)"
    )
    args = parser.parse_args()
    trees = {"baseline": args.baseline.resolve(), "this": HERE}
    results: dict[str, list[dict]] = {name: [] for name in trees}
    for _ in range(args.repeats):
        for name, tree in trees.items():
            results[name].append(run_once(tree, args.sim_s))
    keys = [k for k in results["this"][0] if k != "final x (cm)"]
    # each repeat's ratio: the two trees' processes of one repeat ran one after the other, under
    # one load of the machine (their spread is the benchmark's own, which the medians hide)
    ratios = {
        key: [mine[key] / base[key] for mine, base in zip(results["this"], results["baseline"])]
        for key in keys
    }
    print(
        f"simulator core, real-time factor, medians of {args.repeats} (sim {args.sim_s} s each); "
        f"baseline {commit_of(trees['baseline'])}, this {commit_of(HERE)}; "
        f"{os.cpu_count()} CPUs, load average {os.getloadavg()[0]:.2f}"
    )
    print(f"| {'what':<32} | baseline |  this | ratio | repeats' ratios |")
    print(f"|{'-' * 34}|---------:|------:|------:|----------------:|")
    for key in keys:
        base = statistics.median(r[key] for r in results["baseline"])
        this = statistics.median(r[key] for r in results["this"])
        spread = f"{min(ratios[key]):.2f}-{max(ratios[key]):.2f}"
        print(f"| {key:<32} | {base:8.2f} | {this:5.2f} | {this / base:5.2f} | {spread:>15} |")
    if args.json:
        args.json.write_text(
            json.dumps(
                {
                    "baseline": commit_of(trees["baseline"]),
                    "this": commit_of(HERE),
                    "repeats": args.repeats,
                    "sim_s": args.sim_s,
                    "rows": {
                        key: {
                            **{
                                name: statistics.median(r[key] for r in results[name])
                                for name in trees
                            },
                            "ratios": ratios[key],
                        }
                        for key in keys
                    },
                },
                indent=1,
            )
        )
    for name in trees:
        xs = sorted({round(r["final x (cm)"], 9) for r in results[name]})
        print(f"{name}: final x of the controller trot {', '.join(f'{x:+.6f}' for x in xs)} cm")


if __name__ == "__main__":
    main()
