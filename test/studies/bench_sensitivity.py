"""Study (not a test): how the paper's bounds depend on our assumed robot.

Thin front end of pliobot_control.lab.sensitivity (the variants, the scenarios and the table;
`pliobot-study sensitivity` runs the same study with a cache, a progress report and optionally
on a Dask cluster): prints the table and, with --out, writes DIR/sensitivity.md.

Run: .venv/bin/python test/studies/bench_sensitivity.py [--yaw-mrad 0,3,-3] [--jobs 2]
    [--out docs/report]
"""

import argparse
import time
from pathlib import Path

from pliobot_control.lab import robustness, sensitivity


def main():
    parser = argparse.ArgumentParser()
    parser.add_argument(
        "--yaw-mrad", default=",".join(f"{v:g}" for v in sensitivity.DEFAULT_YAW0_MRAD)
    )
    parser.add_argument("--jobs", type=int, default=2)
    parser.add_argument("--out", help="also write DIR/sensitivity.md")
    args = parser.parse_args()
    offsets = [float(v) for v in args.yaw_mrad.split(",")]
    t0 = time.perf_counter()
    runs = robustness.study(sensitivity.SCENARIOS, offsets, args.jobs, sensitivity.robot_variants())
    wall = time.perf_counter() - t0
    lines = sensitivity.table(runs, offsets)
    footer = (
        f"{len(runs)} core runs at start yaws {', '.join(f'{o:g}' for o in offsets)} mrad, "
        f"{wall:.0f} s wall on {args.jobs} processes. Each cell: the figure at "
        f"{offsets[0]:g} mrad, then (k/n) = how many of the {len(offsets)} starts meet "
        "the bound. A tipped run's figures are those of a robot on its side."
    )
    print("\n".join(lines) + "\n\n" + footer)
    if args.out:
        out = Path(args.out) / "sensitivity.md"
        out.write_text(
            "\n".join(
                [
                    "# How the paper's bounds depend on our assumed robot",
                    "",
                    "Written by `test/studies/bench_sensitivity.py --out docs/report`. One assumed "
                    "parameter (config/ provenance) changed at a time from our robot (first row), "
                    "over a physically credible range; the bounded scenarios rerun through the "
                    "cores (bit for bit the graph's runs).",
                    "",
                    *lines,
                    "",
                    footer,
                    "",
                ]
            )
        )
        print(f"wrote {out}")


if __name__ == "__main__":
    main()
