"""Study (not a test): how robust each figure of the report is to a tiny change of the start.

Our trot is chaotic (the legs' body modes sit near the gait's excitation, see docs/report), so
one run's figure can be luck. This reruns scenarios through the cores (pliobot_control.core_loop:
the same ticks as the node graph, bit for bit, and judged by the same metrics.summarize) with the
start yaw perturbed, and prints per run the metrics the report holds to bounds, then their range.

Run: .venv/bin/python test/benchmark/bench_robustness.py [scenario ...] [--yaw-mrad 0,1,-1,...]
(default: the trot runs with a paper bound and the two path runs)
"""

import argparse
import dataclasses
import math
import multiprocessing

from pliobot_control import metrics
from pliobot_control.core_loop import run_core
from pliobot_control.scenario import load_scenario

DEFAULT_SCENARIOS = ("straight-trot", "steering-trot", "square-trot", "open-trot-quintic",
                     "path-square", "path-circle")
PERTURBATIONS_MRAD = (0.0, 1.0, -1.0, 3.0, -3.0, 10.0, -10.0)
# Per scenario family: the metrics the report judges (key, label, paper's bound or None).
JUDGED = {
    "straight": [("max_lateral_deviation_cm", "max lateral cm", 0.4)],
    "steering": [("max_rise_time_s", "worst rise s", 0.2),
                 ("max_steady_state_error_deg", "worst ss deg", None)],
    "square": [("max_steady_state_error_deg", "worst ss deg", 1.5),
               ("end_offset_cm", "end offset cm", None)],
    "open-trot": [("max_abs_yaw_deg", "max |yaw| deg", 10.0)],
    "path-square": [("final_position_error_cm", "end error cm", 0.5),
                    ("cross_track_error_max_cm", "max xte cm", None)],
    "path-circle": [("final_position_error_cm", "end error cm", 0.2),
                    ("cross_track_error_max_cm", "max xte cm", None)],
}


def judged(name: str):
    for family, rows in JUDGED.items():
        if name.startswith(family):
            return rows
    return [("end_offset_cm", "end offset cm", None)]


def run(args):
    name, yaw0_mrad = args
    scenario = load_scenario(name)
    scenario = dataclasses.replace(scenario, sim={**scenario.sim,
                                                  "sim.initial_yaw_rad": yaw0_mrad * 1e-3})
    core = run_core(scenario)
    summary = metrics.summarize(core.to_run_data(), scenario)
    return name, yaw0_mrad, core.completed, summary


def main():
    parser = argparse.ArgumentParser()
    parser.add_argument("scenarios", nargs="*", default=list(DEFAULT_SCENARIOS))
    parser.add_argument("--yaw-mrad", default=",".join(f"{p:g}" for p in PERTURBATIONS_MRAD))
    args = parser.parse_args()
    perturbations = [float(v) for v in args.yaw_mrad.split(",")]
    jobs = [(name, p) for name in args.scenarios for p in perturbations]
    with multiprocessing.Pool(2) as pool:
        results = pool.map(run, jobs)
    for name in args.scenarios:
        rows = judged(name)
        print(f"\n{name}: start yaw perturbed by {args.yaw_mrad} mrad")
        print(f"{'yaw0 mrad':>10}" + "".join(f"{label:>16}" for _, label, _ in rows)
              + f"{'tipped at s':>13}")
        values = {key: [] for key, _, _ in rows}
        for n, p, ok, summary in results:
            if n != name:
                continue
            cells = []
            for key, _, _ in rows:
                v = summary.get(key, math.nan)
                values[key].append(v)
                cells.append(f"{v:16.3f}" if v is not None else f"{'-':>16}")
            tipped = summary.get("tipped_over_at_s")
            print(f"{p:>10g}" + "".join(cells) + (f"{tipped:>13.2f}" if tipped else f"{'never':>13}")
                  + ("" if ok else "  (diverged)"))
        for key, label, bound in rows:
            finite = [v for v in values[key] if v is not None and math.isfinite(v)]
            if not finite:
                continue
            verdict = "" if bound is None else (
                f"; bound {bound}: met in {sum(v <= bound for v in finite)} of {len(values[key])}")
            print(f"  {label}: {min(finite):.3f} .. {max(finite):.3f}{verdict}")


if __name__ == "__main__":
    main()
