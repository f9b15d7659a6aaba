"""Study (not a test): the legs' Kelvin-Voigt damping ratio `sim.leg_damping_ratio` against the
open-loop gaits' stability. Trot and pace at 40 Hz, S = 1 and 2 mm, 3 s each (started as in
test_sim_walking: ramp 0.1 s to the first targets, hold 0.1 s), for several zeta.

Columns: max tilt = max over the run of max(|roll|, |pitch|); t > 10 deg = time after the gait start
when the tilt first exceeds 10 deg ('never'); speed = forward (world x) displacement / time over the
upright part of the run (to the 10 deg time, or the whole 3 s), and its ratio to 2S/T (Eq. 37);
yaw drift = yaw change over that same part, deg/s.

Run: .venv/bin/python test/studies/bench_leg_damping.py [seconds] [zeta,zeta,...]
"""

import math
import multiprocessing
import sys
import time

import numpy as np

from pliobot_control.lab.open_loop import gait_period_s, open_loop
from pliobot_sim.config import SimConfig
from pliobot_sim.model.turning import side_velocity_m_per_s
from pliobot_sim.simulator import SimDivergedError, Simulator

ZETAS = (0.0, 0.05, 0.1, 0.2, 0.5)
CASES = [(gait, step) for gait in ("trot", "pace") for step in (1e-3, 2e-3)]


def run(args):
    gait, step, zeta, seconds = args
    sim = Simulator(SimConfig.from_config(leg_damping_ratio=zeta))
    t0 = time.perf_counter()
    try:
        h = open_loop(sim, step, step, seconds, gait=gait)
        err = None
    except SimDivergedError as error:
        h, err = None, str(error)
    wall = time.perf_counter() - t0
    sim.close()
    if h is None:
        return gait, step, zeta, None, err, wall
    tilt = np.degrees(np.maximum(np.abs(h["roll"]), np.abs(h["pitch"])))
    over = np.nonzero(tilt > 10.0)[0]
    k = (
        len(h["t"]) - 1 if over.size == 0 else int(over[0]) + 1
    )  # state index where it first exceeds
    t_over = None if over.size == 0 else h["t"][k] - h["t"][0]
    dur = h["t"][k] - h["t"][0]
    speed = (h["pos"][k, 0] - h["pos"][0, 0]) / dur if dur > 0 else float("nan")
    yaw = (h["yaw"][k] - h["yaw"][0]) / dur if dur > 0 else float("nan")
    return (
        gait,
        step,
        zeta,
        (
            tilt.max(),
            t_over,
            speed,
            speed / side_velocity_m_per_s(step, gait_period_s()),
            math.degrees(yaw),
            dur,
        ),
        None,
        wall,
    )


def main():
    seconds = float(sys.argv[1]) if len(sys.argv) > 1 else 3.0
    zetas = tuple(float(z) for z in sys.argv[2].split(",")) if len(sys.argv) > 2 else ZETAS
    jobs = [(g, s, z, seconds) for g, s in CASES for z in zetas]
    with multiprocessing.Pool(2) as pool:
        results = pool.map(run, jobs)
    print(
        f"open loop, 40 Hz, quintic, {seconds:.0f} s per run; "
        "speed and yaw over the upright part (tilt <= 10 deg)"
    )
    print(
        f"{'gait':<6}{'S mm':>5}{'zeta':>6}{'max tilt deg':>14}{'t>10deg s':>11}{'speed mm/s':>12}"
        f"{'2S/T':>6}{'ratio':>7}{'yaw deg/s':>11}{'over s':>8}{'wall s':>8}"
    )
    for gait, step, zeta, row, err, wall in results:
        head = f"{gait:<6}{step * 1e3:>5.0f}{zeta:>6.2f}"
        if row is None:
            print(f"{head}   DIVERGED: {err}")
            continue
        tmax, t_over, speed, ratio, yaw, dur = row
        t_text = "never" if t_over is None else f"{t_over:.3f}"
        print(
            f"{head}{tmax:>14.1f}{t_text:>11}{speed * 1e3:>12.1f}"
            f"{side_velocity_m_per_s(step, gait_period_s()) * 1e3:>6.0f}"
            f"{ratio:>7.2f}{yaw:>11.2f}{dur:>8.3f}{wall:>8.1f}"
        )


if __name__ == "__main__":
    main()
