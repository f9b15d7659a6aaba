"""Study (not a test): could another body make the paper's pace closed-loop runs meet its bounds?

Our pace rocks because a same-side pair carries the robot for half of each cycle with the centre
of mass half a track d to the side and z above the ground: the free side falls about
g t^2 d^2 / (d^2 + z^2 + k^2) in t = T/2 (report, 'Pace rocks'). Track and centre-of-mass height
are both assumed (config/body.yaml), so this sweeps them together, which the one-at-a-time
sensitivity study does not: track L = 14 (ours), 20, 26 mm x centre of mass raised by 0 (ours),
5, 10 mm (the frame above the crank hinges, body.leg_mount_z_m), the paper's three closed-loop
pace runs (straight, steering, square) through the cores from start yaws 0, +3, -3 mrad.

Each cell: the bounded figure from the three starts (max lateral deviation cm <= 0.4, worst rise
time s <= 0.2, worst steady-state error deg <= 1.5; nan: a step never entered its band), how
many meet the bound, and the largest tilt (deg) of the runs.

Run: .venv/bin/python test/studies/bench_pace_geometry.py [--jobs 2]
"""

import argparse
import time

from pliobot_control.lab import robustness, study_figures
from pliobot_control.lab.robustness import Variant

TRACKS_M = (14e-3, 20e-3, 26e-3)
COM_RAISE_M = (0.0, 5e-3, 10e-3)
START_YAWS_MRAD = (0.0, 3.0, -3.0)
SCENARIOS = ("straight", "steering", "square")


def variants() -> list[Variant]:
    return [
        Variant(
            f"track {track * 1e3:.0f} mm, CoM +{raise_m * 1e3:.0f} mm",
            (("body.leg_mount_y_m", track / 2), ("body.leg_mount_z_m", -raise_m)),
        )
        for track in TRACKS_M
        for raise_m in COM_RAISE_M
    ]


def main():
    parser = argparse.ArgumentParser()
    parser.add_argument("--jobs", type=int, default=2)
    args = parser.parse_args()
    chosen = variants()
    t0 = time.perf_counter()
    runs = robustness.study(SCENARIOS, START_YAWS_MRAD, args.jobs, chosen)
    wall = time.perf_counter() - t0
    bounded = [(name, row) for name in SCENARIOS for row in study_figures.judged(name) if row.bound]
    head = ["body"] + [f"{name}: {row.label} <= {row.bound:g}" for name, row in bounded]
    lines = ["| " + " | ".join(head) + " |", "|" + "---|" * len(head)]
    for variant in chosen:
        cells = [variant.label]
        for name, row in bounded:
            mine = [r for r in runs if r.variant == variant.label and r.scenario == name]
            values = [r.summary.get(row.key) for r in mine]
            met = row.met(values)
            tilt = max(r.summary.get("max_tilt_deg") or 0.0 for r in mine)
            shown = " / ".join("nan" if v is None else f"{v:.3g}" for v in values)
            cells.append(f"{shown} ({met}/{len(values)}, tilt {tilt:.0f})")
        lines.append("| " + " | ".join(cells) + " |")
    print("\n".join(lines))
    print(
        f"\n{len(runs)} core runs at start yaws {', '.join(f'{y:g}' for y in START_YAWS_MRAD)} "
        f"mrad, {wall:.0f} s wall on {args.jobs} processes"
    )


if __name__ == "__main__":
    main()
