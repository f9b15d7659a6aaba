"""Study (not a test): how robust each bounded figure is to a tiny change of the start.

Thin front end of pliobot_control.lab.robustness (which the report also runs): prints every run's
judged metrics, then the report's summary table.

Run: .venv/bin/python test/studies/bench_robustness.py [scenario ...] [--yaw-mrad 0,1,-1,...]
"""

import argparse
import math

from pliobot_control.lab import robustness, study_figures


def main():
    parser = argparse.ArgumentParser()
    parser.add_argument("scenarios", nargs="*", default=list(robustness.DEFAULT_SCENARIOS))
    parser.add_argument(
        "--yaw-mrad", default=",".join(f"{p:g}" for p in robustness.PERTURBATIONS_MRAD)
    )
    args = parser.parse_args()
    runs = robustness.study(args.scenarios, [float(v) for v in args.yaw_mrad.split(",")])
    for name in args.scenarios:
        rows = study_figures.judged(name)
        print(f"\n{name}")
        print(
            f"{'yaw0 mrad':>10}"
            + "".join(f"{row.key[:22]:>24}" for row in rows)
            + f"{'tipped at s':>13}"
        )
        for run in (r for r in runs if r.scenario == name):
            cells = "".join(f"{run.summary.get(row.key, math.nan):24.3f}" for row in rows)
            tipped = run.summary.get("tipped_over_at_s")
            print(
                f"{run.yaw0_mrad:>10g}{cells}"
                + (f"{tipped:>13.2f}" if tipped is not None else f"{'never':>13}")
            )
    print()
    print("\n".join(study_figures.markdown(runs)))


if __name__ == "__main__":
    main()
