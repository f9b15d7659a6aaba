"""`pliobot-report --out DIR`: run the report's suite through the node graph and write it.

    pliobot-report --out docs/report                          # the whole suite, ~5 min on 2 cores
    pliobot-report --out /tmp/r --scenarios straight --duration-s 0.5    # a quick check

The whole suite also reruns the bounded scenarios from perturbed starts (robustness), mirrors
two runs (suite.mirror_runs) and rewrites the results block of README.md (if it has one).
"""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

from pliobot_control.lab import robustness
from pliobot_control.lab.report.suite import SUITE, mirror_runs, run_suite
from pliobot_control.lab.report.write import write_report


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(
        prog="pliobot-report",
        description="Run the paper's Section 3 suite through the node graph and judge it from "
                    "the recordings.")
    parser.add_argument("--out", required=True, type=Path, help="output folder")
    parser.add_argument("--scenarios", nargs="*", default=None,
                        help="names or paths (default: the paper's suite, the trot runs and "
                             "the runs beyond the paper)")
    parser.add_argument("--jobs", type=int, default=2)
    parser.add_argument("--duration-s", type=float, default=None,
                        help="shorten every scenario to this sim time (quick checks)")
    parser.add_argument("--keep-recordings", action="store_true")
    parser.add_argument("--no-robustness", action="store_true",
                        help="skip the start-perturbation study (pliobot_control.lab.robustness)")
    parser.add_argument("--readme", type=Path, default=None,
                        help="README whose results block to rewrite (default: README.md when "
                             "the whole suite runs; none for a quick check)")
    args = parser.parse_args(argv)
    whole = args.scenarios is None and args.duration_s is None
    names = args.scenarios or list(SUITE)
    start = time.monotonic()
    results = run_suite(names, args.out, args.jobs, duration_s=args.duration_s)
    runs = mirrors = None
    if whole and not args.no_robustness:
        print("[report] robustness: the bounded runs again from perturbed starts (cores only)")
        runs = robustness.study(processes=args.jobs)
    if whole:
        print("[report] mirror runs: the gait started on the other pair (cores only)")
        mirrors = mirror_runs()
    wall = time.monotonic() - start
    readme = args.readme or (Path("README.md") if whole else None)
    write_report(results, args.out, wall, runs, jobs=args.jobs, mirrors=mirrors, readme=readme)
    if not args.keep_recordings:
        for result in results.values():
            Path(result["record"]).unlink(missing_ok=True)
    print(f"[report] wrote {args.out / 'report.md'}, {args.out / 'metrics.json'} and "
          f"{args.out / 'summary.md'} ({wall:.0f} s)")
    return 0 if all(r["returncode"] == 0 for r in results.values()) else 1


if __name__ == "__main__":
    sys.exit(main())
