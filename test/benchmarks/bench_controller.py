"""Benchmark: cost per tick of LocomotionController.update, and the arithmetic one tick does.

A script, not a test (not collected; prints, never asserts a time). Backs the paper's
"onboard-deployable" claim with a number: target median <= 50 us per tick on the dev machine.

    .venv/bin/python test/benchmarks/bench_controller.py [--ticks 10000] [--repeats 5]

Each repeat runs `ticks` closed-loop ticks (sim time k Ts, a slowly varying yaw and a setpoint
step, so the PID, allocation and all trajectory pieces are exercised) and times every tick with
perf_counter_ns; it reports the median of each repeat, the median of those medians and their
spread. Then one tick is re-run with counting wrappers on `math` and the leg IK to report the
transcendental calls and IK calls measured, next to a hand count of multiplies from the source.
"""

from __future__ import annotations

import argparse
import math
import platform
import statistics
import sys
import time

import numpy as np

import pliobot_sim.model.kinematics as kinematics_module
import pliobot_control.pid as pid_module
import pliobot_control.trajectory as trajectory_module
from pliobot_control.controller import ControllerConfig, LocomotionController
from pliobot_sim.model.kinematics import LegKinematics

TS = 1e-3


def inputs(ticks: int):
    t = np.arange(ticks) * TS
    yaw = (0.05 * np.sin(3.0 * t)).tolist()
    setpoint = np.where(t < 0.5 * t[-1], 0.0, math.radians(30.0)).tolist()
    return t.tolist(), yaw, setpoint


def time_ticks(controller: LocomotionController, ticks: int, repeats: int):
    t, yaw, setpoint = inputs(ticks)
    clock = time.perf_counter_ns
    update = controller.update
    medians, p90s, p99s = [], [], []
    for _ in range(repeats):
        controller.reset(0.0)
        samples = [0] * ticks
        for k in range(ticks):
            start = clock()
            update(t[k], yaw[k], setpoint[k])
            samples[k] = clock() - start
        samples.sort()
        medians.append(samples[ticks // 2] / 1e3)
        p90s.append(samples[int(0.9 * ticks)] / 1e3)
        p99s.append(samples[int(0.99 * ticks)] / 1e3)
    return medians, p90s, p99s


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


class CountingLeg:
    def __init__(self, leg):
        self.leg, self.calls = leg, 0
        self.neutral_foot_m = leg.neutral_foot_m

    def actuators_from_foot(self, x, y):
        self.calls += 1
        return self.leg.actuators_from_foot(x, y)


def count_one_tick(config: ControllerConfig, leg: LegKinematics, ticks: int = 200):
    """Average math calls and IK calls per tick over `ticks` ticks (one full set of phases)."""
    counter = CountingMath()
    modules = (kinematics_module, pid_module, trajectory_module)
    saved = [m.math for m in modules]
    counting_leg = CountingLeg(leg)
    controller = LocomotionController(config, counting_leg)
    counting_leg.calls = 0
    t, yaw, setpoint = inputs(ticks)
    try:
        for m in modules:
            m.math = counter
        controller.reset(0.0)
        for k in range(ticks):
            controller.update(t[k], yaw[k], setpoint[k])
    finally:
        for m, original in zip(modules, saved):
            m.math = original
    per_tick = {k: v / ticks for k, v in sorted(counter.counts.items())}
    return per_tick, counting_leg.calls / ticks


# Hand count from the source (multiplies and divides; adds/compares not listed), per call.
HAND_COUNT = [
    ("yaw_error_deg (Eq. 49)", "1 mul (degrees) + 1 mod", 1),
    ("PID.update (Eq. 47)", "4 mul + 1 div", 5),
    ("allocate (Eq. 48)", "0 (2 add, 4 compare)", 0),
    ("Gait.phases", "1 mul + 4 mod", 1),
    ("UnitTrajectory.shape, per distinct phase (2 per tick)", "<= 14 mul + 1 mod (x and y quintic pieces)", 28),
    ("foot targets, 4 legs", "4 mul (S fx) + 4 mul (h fy)", 8),
    ("leg IK, per call (kinematics._actuators_from_foot_scalar)", "27 mul + 1 div", None),
    ("DrivingSignals.limit, 8 actuators", "8 mul (delta / Ts as delta * (1/Ts))", 8),
]


def state_account(controller: LocomotionController):
    """Bytes of the state that changes from tick to tick, as float64/bool, and the constants."""
    dynamic_doubles = 2 + 8 + 1           # PID sum and e_prev, 8 commanded positions, t_s
    dynamic_flags = 2                     # PID saturated, first-tick flag
    config_doubles = 12                   # numeric ControllerConfig fields
    trajectory_doubles = 5 * (len(controller.trajectory._x) + len(controller.trajectory._y))
    leg_doubles = 4 + 4 + 4 + 4 + 5 + 2   # lengths, angles, actuator lines/points, branch signs, neutral
    return dynamic_doubles * 8 + dynamic_flags, (config_doubles + trajectory_doubles + leg_doubles) * 8


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--ticks", type=int, default=10_000)
    parser.add_argument("--repeats", type=int, default=5)
    args = parser.parse_args(argv)

    leg = LegKinematics.from_config()
    print(f"# LocomotionController.update, {args.ticks} ticks x {args.repeats} repeats")
    print(f"# python {platform.python_version()}, numpy {np.__version__}, {platform.machine()}, "
          f"{platform.processor() or 'cpu'}")
    print()
    header = (f"{'gait':5s} {'trajectory':10s} | {'median us':>9s} | {'spread (min-max of medians)':>27s}"
              f" | {'p90 us':>6s} | {'p99 us':>6s} | {'IK/tick':>7s}")
    print(header)
    print("-" * len(header))
    counts = {}
    for gait in ("pace", "trot"):
        for trajectory in ("quintic", "cycloid"):
            config = ControllerConfig.from_config(gait=gait, trajectory=trajectory)
            controller = LocomotionController(config, leg)
            time_ticks(controller, 500, 1)  # warm-up
            medians, p90s, p99s = time_ticks(controller, args.ticks, args.repeats)
            math_calls, ik_calls = count_one_tick(config, leg)
            counts[(gait, trajectory)] = (math_calls, ik_calls)
            spread = f"{min(medians):.2f} - {max(medians):.2f}"
            print(f"{gait:5s} {trajectory:10s} | {statistics.median(medians):9.2f} | {spread:>27s}"
                  f" | {statistics.median(p90s):6.2f} | {statistics.median(p99s):6.2f} | {ik_calls:7.2f}")
    print()
    print("# per-tick repeat medians, pace/quintic (the paper's closed-loop configuration):")
    controller = LocomotionController(ControllerConfig.from_config(), leg)
    medians, _, _ = time_ticks(controller, args.ticks, args.repeats)
    print("  " + ", ".join(f"{m:.2f}" for m in medians) + " us")
    print()
    print("# math-module calls per tick (measured by a counting stand-in for `math`):")
    for (gait, trajectory), (math_calls, ik_calls) in counts.items():
        total = sum(math_calls.values())
        calls = ", ".join(f"{name} {n:.2f}" for name, n in math_calls.items())
        print(f"  {gait:5s} {trajectory:8s}: {total:5.2f} calls ({calls}); IK calls {ik_calls:.2f}")
    print()
    print("# multiplies/divides per tick, hand count from the source:")
    ik_calls = counts[("pace", "quintic")][1]
    total = 0
    for what, ops, n in HAND_COUNT:
        if n is None:
            n = 28 * ik_calls
            ops = f"{ops}  x {ik_calls:.0f} calls (pace)"
        total += n
        print(f"  {what:58s} {ops}")
    print(f"  {'total, pace/quintic':58s} ~{total:.0f} mul/div")
    dynamic, constants = state_account(controller)
    print()
    print(f"# controller state: {dynamic} bytes change per tick (11 float64 + 2 flags); "
          f"~{constants} bytes of constants (config, trajectory pieces, leg geometry) as float64")
    return 0


if __name__ == "__main__":
    sys.exit(main())
