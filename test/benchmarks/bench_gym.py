"""Benchmark: the Gymnasium environments' steps per second beside the core loop's ticks per second.

A script, not a test (not collected; prints, never asserts a time).

    .venv/bin/python test/benchmarks/bench_gym.py [--repeats 5] [--seconds 2]

Each repeat runs, interleaved (so a load that comes and goes on a shared machine falls on all
alike): the core loop (core_loop.run_core) on the yaw task's scenario (steering-trot, closed loop)
and on its open-loop form at S0 for `--seconds` of sim time; the step-length env
(PLioBot/YawTracking-v0, S0 on both sides, one step a stride) and the rate env
(PLioBot/YawTracking-Rates-v0, the controller's own rates, one step a tick) for the same sim
time, through gymnasium.make (with its checker and order wrappers, as a user gets it). Each
timing includes the reset (a fresh simulator). The table gives the median over the repeats of
steps per second, ticks per second and sim seconds per wall second.
"""

from __future__ import annotations

import argparse
import dataclasses
import platform
import statistics
import time

import gymnasium
import numpy as np

import pliobot_control.lab.gym  # noqa: F401  (registers the ids)
from pliobot_control.dispatch import command
from pliobot_control.lab.core_loop import run_core
from pliobot_control.mission import MissionSpec
from pliobot_control.scenario import load_scenario, timing


def core(scenario):
    t0 = time.perf_counter()
    run = run_core(scenario)
    wall = time.perf_counter() - t0
    ticks = len(run.time_s) - 1
    return ticks, ticks, wall


def env_steps(seconds):
    env = gymnasium.make("PLioBot/YawTracking-v0", duration_s=seconds)
    s0 = env.unwrapped.config.base_step_m
    action = np.array([s0, s0])
    t0 = time.perf_counter()
    env.reset()
    steps, done = 0, False
    while not done:
        _, _, terminated, truncated, _ = env.step(action)
        steps += 1
        done = terminated or truncated
    wall = time.perf_counter() - t0
    ticks = env.unwrapped._tick
    env.close()
    return steps, ticks, wall


def env_rates(seconds):
    """The rate env driven by the controller's own closed-loop rates (the yaw PID, Eq. 47):
    computed from the env's measurement, so the env's cost is what is timed, plus the law's."""
    env = gymnasium.make("PLioBot/YawTracking-Rates-v0", duration_s=seconds)
    inner = env.unwrapped
    t0 = time.perf_counter()
    env.reset()
    steps, done = 0, False
    while not done:
        m = inner._measurement
        rates = command(inner._controller, m, inner._mission.setpoint(m.t_s)).rates_m_per_s
        _, _, terminated, truncated, _ = env.step(rates)
        steps += 1
        done = terminated or truncated
    wall = time.perf_counter() - t0
    env.close()
    return steps, steps, wall


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeats", type=int, default=5)
    parser.add_argument("--seconds", type=float, default=2.0)
    args = parser.parse_args()
    closed = dataclasses.replace(load_scenario("steering-trot"), duration_s=args.seconds)
    s0 = closed.controller_config().base_step_m
    opened = dataclasses.replace(
        closed, mission=MissionSpec(mode="open_loop", left_step_m=s0, right_step_m=s0)
    )
    cases = {
        "core loop, steering-trot (closed loop)": lambda: core(closed),
        "core loop, open loop at S0": lambda: core(opened),
        "YawTracking-v0 (a step = a stride)": lambda: env_steps(args.seconds),
        "YawTracking-Rates-v0 (a step = a tick)": lambda: env_rates(args.seconds),
    }
    ts = timing(closed.sim).control_period_s
    for run in cases.values():  # warm up: numba's cache, pybullet
        run()
    results = {name: [] for name in cases}
    for _ in range(args.repeats):
        for name, run in cases.items():
            results[name].append(run())
    print(f"{platform.node()} ({platform.processor() or platform.machine()}), python "
          f"{platform.python_version()}; {args.seconds:g} s of sim time, median of "
          f"{args.repeats} repeats")  # fmt: skip
    print("| case | steps/s | ticks/s | sim s per wall s |")
    print("|---|---|---|---|")
    for name, rows in results.items():
        steps = statistics.median(s / w for s, _, w in rows)
        ticks = statistics.median(t / w for _, t, w in rows)
        print(f"| {name} | {steps:,.0f} | {ticks:,.0f} | {ticks * ts:.1f} |")


if __name__ == "__main__":
    main()
