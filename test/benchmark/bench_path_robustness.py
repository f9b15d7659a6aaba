"""Study (not a test), beyond the paper: how robust the path-following runs are.

Our trot is chaotic (the legs' body modes sit near the gait's excitation, see docs/report), so a
single run's figure could be luck. This reruns `path-square` and `path-circle` through the cores
(pliobot_control.core_loop: the same ticks as the node graph, bit for bit) with the start yaw
perturbed, and prints per run the final position error, the max cross-track error, the time to
complete and the max tilt, then the worst case per scenario against the issue's bounds.

Run: .venv/bin/python test/benchmark/bench_path_robustness.py [mrad,mrad,...]
"""

import dataclasses
import math
import multiprocessing
import sys

import numpy as np

from pliobot_control import metrics
from pliobot_control.core_loop import run_core
from pliobot_control.scenario import load_scenario

PERTURBATIONS_MRAD = (0.0, 1.0, -1.0, 3.0, -3.0, 10.0, -10.0)
BOUNDS_CM = {"path-square": 0.5, "path-circle": 0.2}   # issue 7


def run(args):
    name, yaw0_mrad = args
    scenario = load_scenario(name)
    scenario = dataclasses.replace(scenario, sim={**scenario.sim,
                                                  "sim.initial_yaw_rad": yaw0_mrad * 1e-3})
    tilts = []
    core = run_core(scenario, on_tick=lambda st: tilts.append(
        metrics.tilt_rad(*st.orientation_xyzw.tolist())))
    x, y = core.position_m[:, 0], core.position_m[:, 1]
    spec = scenario.mission
    max_xte, _ = metrics.cross_track_error(x, y, spec.waypoints_m, spec.closed)
    done_s = metrics.time_to_complete_s(  # pass radius as in metrics.summarize
        core.time_s, x, y, spec.waypoints_m, spec.arrival_tolerance_m,
        pass_radius_m=spec.lookahead_m + spec.arrival_tolerance_m, closed=spec.closed)
    return (name, yaw0_mrad, core.completed,
            metrics.final_position_error_m(x, y, spec.waypoints_m, spec.closed) * 100,
            max_xte * 100, done_s, math.degrees(max(tilts)))


def main():
    perturbations = (tuple(float(v) for v in sys.argv[1].split(",")) if len(sys.argv) > 1
                     else PERTURBATIONS_MRAD)
    jobs = [(name, p) for name in BOUNDS_CM for p in perturbations]
    with multiprocessing.Pool(2) as pool:
        rows = pool.map(run, jobs)
    print(f"{'scenario':<13}{'yaw0 mrad':>10}{'end cm':>8}{'max xte cm':>11}{'done s':>8}"
          f"{'max tilt deg':>13}")
    for name, p, ok, end, xte, done_s, tilt in rows:
        done_text = f"{done_s:8.2f}" if done_s is not None and np.isfinite(done_s) else f"{'-':>8}"
        print(f"{name:<13}{p:>10.0f}{end:>8.3f}{xte:>11.3f}{done_text}{tilt:>13.1f}"
              + ("" if ok else "  (diverged)"))
    for name, bound in BOUNDS_CM.items():
        ends = [end for n, _, _, end, *_ in rows if n == name]
        print(f"{name}: worst end error {max(ends):.3f} cm over {len(ends)} runs "
              f"(bound {bound} cm: {'meets' if max(ends) <= bound else 'misses'})")


if __name__ == "__main__":
    main()
