"""Benchmark (not a test): real-time factor of the node graph in-process and with --processes,
and the recording's size per sim second. Prints a table; asserts nothing.

    python test/benchmarks/bench_graph.py [--scenario straight] [--sim-s 2.0] [--repeats 3]
                                         [--modes "in-process,processes"]
"""

from __future__ import annotations

import argparse
import os
import statistics
import tempfile
from pathlib import Path

import yaml

os.environ.setdefault("ROS_DOMAIN_ID", str(os.getpid() % 100 + 1))
os.environ["ROS_AUTOMATIC_DISCOVERY_RANGE"] = "LOCALHOST"

from pliobot_control.lab.graph import load, run_in_process, run_processes  # noqa: E402
from pliobot_control.scenario import resolve  # noqa: E402


def main() -> None:
    parser = argparse.ArgumentParser()
    parser.add_argument("--scenario", default="straight")
    parser.add_argument("--sim-s", type=float, default=2.0)
    parser.add_argument("--repeats", type=int, default=3)
    parser.add_argument("--modes", default="in-process,in-process + record,processes,processes + record",
                        help="comma-separated subset of the four modes")
    args = parser.parse_args()
    tmp = Path(tempfile.mkdtemp(prefix="bench-graph-"))
    document = yaml.safe_load(resolve(args.scenario).read_text())
    document["duration_s"] = args.sim_s
    path = tmp / f"{args.scenario}.yaml"
    path.write_text(yaml.safe_dump(document))
    scenario = load(path)
    rows = []
    modes = [m.strip() for m in args.modes.split(",")]
    for label, record in (("in-process", None), ("in-process + record", tmp / "r.mcap"),
                          ("processes", None), ("processes + record", tmp / "p.mcap")):
        if label not in modes:
            continue
        rtfs, sizes = [], []
        for _ in range(args.repeats):
            if label.startswith("in-process"):
                summary, _ = run_in_process(scenario, str(record) if record else None,
                                            progress=None)
            else:
                summary = run_processes(scenario, str(record) if record else None, progress=None)
            if not summary.completed:
                raise SystemExit(f"{label}: run failed: {summary.reason}")
            rtfs.append(summary.real_time_factor)
            if record:
                sizes.append(record.stat().st_size / summary.sim_time_s / 1e6)
        rows.append((label, statistics.median(rtfs), min(rtfs), max(rtfs),
                     statistics.median(sizes) if sizes else None))
    print(f"scenario {args.scenario}, {args.sim_s:g} s sim time, median of {args.repeats}")
    print(f"{'mode':22s} {'RTF median':>10s} {'min':>6s} {'max':>6s} {'MB per sim s':>13s}")
    for label, med, lo, hi, size in rows:
        size_text = f"{size:13.3f}" if size is not None else f"{'-':>13s}"
        print(f"{label:22s} {med:10.2f} {lo:6.2f} {hi:6.2f} {size_text}")


if __name__ == "__main__":
    main()
