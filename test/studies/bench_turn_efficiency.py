"""Study (not a test), beyond the paper: how much of Eq. 39's yaw rate an open-loop trot turns at.

Eq. 39 (omega = (v_r - v_l) / L) assumes feet that cannot slide sideways. Ours move only fore-aft
relative to the body, so a turn slides them; a diagonal pair sliding under Coulomb friction turns
at eta = L^2 / (L^2 + W^2) of it (pliobot_sim.model.turning.skid_efficiency). That is the sliding
regime. At small step differences the feet need not slide (static friction mu_s = 1 is 5x the
kinetic 0.2): they stick, the body turns only as far as the contacts' tangential compliance
lets it, and the efficiency falls below eta. This table shows both regimes, for three
wheelbases: the step difference dS = Sr - Sl around S0 = 1 mm (Sl = S0 - dS/2, Sr = S0 + dS/2),
the yaw rate over 1-3 s of the scenario core loop (pliobot_control.lab.core_loop), its ratio to
Eq. 39 and to the sliding diagonal. The closed loop sees the small-dS end as its error settles:
that is why a 30 deg step's last degrees take longest.

Run: .venv/bin/python test/studies/bench_turn_efficiency.py [seconds]
"""

import dataclasses
import math
import multiprocessing
import sys
import time

import numpy as np

from pliobot_control.lab.core_loop import run_core
from pliobot_control.lab.robustness import feet_at_x
from pliobot_control.scenario import scenario_from_dict, track_and_wheelbase_m
from pliobot_sim.model import turning

BASE_STEP_M = 1.0e-3
STEP_DIFFERENCES_M = (0.1e-3, 0.2e-3, 0.5e-3, 1.0e-3, 2.0e-3)
FEET_X_M = (6.0e-3, 8.0e-3, 12.0e-3)  # front feet at +x, rear at -x (config/body.yaml: 8 mm)
PERIOD_S = 1.0 / 40.0


def one(args):
    feet_x_m, step_difference_m, seconds = args
    left, right = BASE_STEP_M - step_difference_m / 2, BASE_STEP_M + step_difference_m / 2
    scenario = scenario_from_dict(
        {
            "duration_s": seconds,
            "controller": {"gait": "trot", "trajectory": "quintic", "frequency_hz": 1.0 / PERIOD_S},
            "mission": {"mode": "open_loop", "left_step_m": left, "right_step_m": right},
        },
        name=f"turn-{feet_x_m * 1e3:.0f}-{step_difference_m * 1e3:.1f}",
    )
    scenario = dataclasses.replace(scenario, sim=dict(feet_at_x(feet_x_m)))
    run = run_core(scenario)
    window = run.time_s >= 1.0
    rate = float(np.polyfit(run.time_s[window], np.unwrap(run.yaw_rad)[window], 1)[0])
    track, wheelbase = track_and_wheelbase_m(scenario.sim)
    eq39 = turning.yaw_rate_rad_per_s(left, right, PERIOD_S, track)
    return feet_x_m, step_difference_m, rate, eq39, turning.skid_efficiency(track, wheelbase)


def main():
    seconds = float(sys.argv[1]) if len(sys.argv) > 1 else 3.0
    jobs = [(x, d, seconds) for x in FEET_X_M for d in STEP_DIFFERENCES_M]
    t0 = time.perf_counter()
    with multiprocessing.Pool(2) as pool:
        rows = pool.map(one, jobs)
    print(f"open-loop trot, S0 = {BASE_STEP_M * 1e3:g} mm, 40 Hz, rate fitted over 1-{seconds:g} s")
    print(
        f"{'feet x':>8} {'eta':>6} {'dS mm':>6} {'deg/s':>8} {'/ Eq. 39':>9} {'/ eta Eq. 39':>13}"
    )
    for feet_x_m, step_difference_m, rate, eq39, eta in rows:
        print(
            f"{'+-%g mm' % (feet_x_m * 1e3):>8} {eta:6.3f} {step_difference_m * 1e3:6.1f} "
            f"{math.degrees(rate):8.1f} {rate / eq39:9.3f} {rate / (eta * eq39):13.3f}"
        )
    print(f"{len(rows)} core runs, {time.perf_counter() - t0:.0f} s wall on 2 processes")


if __name__ == "__main__":
    main()
