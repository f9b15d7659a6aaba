"""Writes docs/speed.md from benchmarks run beside a baseline commit.

    git worktree add /tmp/base 1c6905a
    python test/benchmarks/speed.py --baseline /tmp/base [--repeats 5] [--study]

Runs, on this machine, each beside the baseline checkout in the same invocation (alternating,
medians): bench_tick.py (the simulator core standing, walking, walking with the controller
core), bench_graph.py (the node graph in one process and as processes, recording on and off),
bench_live.py (what `--live` costs, this commit only: the baseline has no live view) and,
with --study, the sensitivity study of both trees at the same time, one process each (each tree's
own command: 507 core runs, no cache; the robot differs between the commits, and so does how
long a run walks before it tips over, if it does), and with --report each tree's own report
suite at the same time (`--jobs 1`, separate ROS domains; the suites differ: this tree's reruns
every scenario in two leg models from eight starts, 432 core runs, 1c6905a's 105). Every figure
is printed with the machine it came from (CPU, cores, load average, library versions, date) and
the baseline's beside it. Not a test: it asserts nothing.
"""

from __future__ import annotations

import argparse
import datetime
import json
import os
import platform
import subprocess
import sys
import tempfile
import time
from importlib import metadata
from pathlib import Path

from _trees import commit_of

HERE = Path(__file__).resolve().parents[2]
BENCH = HERE / "test" / "benchmarks"
SPEED_MD = HERE / "docs" / "speed.md"
LIBRARIES = ("numpy", "numba", "pybullet")


def machine() -> str:
    cpu = "?"
    try:
        for line in Path("/proc/cpuinfo").read_text().splitlines():
            if line.startswith("model name"):
                cpu = line.split(":", 1)[1].strip()
                break
    except OSError:
        pass
    versions = ", ".join(f"{name} {metadata.version(name)}" for name in LIBRARIES)
    return (
        f"{cpu}, {os.cpu_count()} cores, {platform.system()} {platform.machine()}, Python "
        f"{platform.python_version()}, {versions}; "
        f"load average {os.getloadavg()[0]:.2f} at the start; "
        f"{datetime.date.today().isoformat()}"
    )


def run_json(script: str, *args: str) -> dict:
    with tempfile.TemporaryDirectory() as tmp:
        out = Path(tmp) / "out.json"
        subprocess.run(
            [sys.executable, str(BENCH / script), *args, "--json", str(out)], cwd=HERE, check=True
        )
        return json.loads(out.read_text())


def side_by_side_walls_s(commands: dict) -> dict[str, float]:
    """Wall times of commands {name: (tree, argv, extra env)} started at the same time, each in
    its tree with PYTHONPATH=tree, so that both see the same machine; SystemExit if one fails."""
    running, walls = {}, {}
    for name, (tree, cmd, env) in commands.items():
        running[name] = (
            subprocess.Popen(
                cmd,
                cwd=tree,
                env=dict(os.environ, PYTHONPATH=str(tree), **env),
                stdout=subprocess.DEVNULL,
            ),
            time.monotonic(),
        )
    while running:
        for name, (proc, start) in list(running.items()):
            if proc.poll() is not None:
                if proc.returncode != 0:
                    raise SystemExit(
                        f"the {name} command {' '.join(commands[name][1])} failed "
                        f"({proc.returncode})"
                    )
                walls[name] = time.monotonic() - start
                del running[name]
        time.sleep(1.0)
    return walls


def study_walls_s(baseline: Path) -> dict[str, float]:
    """The two trees' own sensitivity commands (507 core runs each, no cache), one process each."""
    with tempfile.TemporaryDirectory() as tmp:
        for name in ("baseline", "this"):
            Path(tmp, name).mkdir()  # 1c6905a's script writes into an existing folder
        return side_by_side_walls_s(
            {
                "baseline": (
                    baseline,
                    [
                        sys.executable,
                        "test/benchmark/bench_sensitivity.py",
                        "--jobs",
                        "1",
                        "--out",
                        f"{tmp}/baseline",
                    ],
                    {},
                ),
                "this": (
                    HERE,
                    [
                        sys.executable,
                        "-m",
                        "pliobot_control.lab.study_cli",
                        "sensitivity",
                        "--jobs",
                        "1",
                        "--no-cache",
                        "--out",
                        f"{tmp}/this",
                    ],
                    {},
                ),
            }
        )


REPORT_DOMAINS = {"baseline": "0", "this": "50"}
"""The report runs' ROS domains: 1c6905a's report puts its graphs on ROS_DOMAIN_ID + 2 and up,
one domain a scenario, so the two must be far apart (a graph of one landing on the other's is
refused by its nodes as foreign traffic)."""


def report_walls_s(baseline: Path) -> dict[str, float]:
    """The two trees' own report commands (the whole suite, `--jobs 1`, to a scratch folder),
    started at the same time on separate ROS domains."""
    with tempfile.TemporaryDirectory() as tmp:
        walls = side_by_side_walls_s(
            {
                name: (
                    tree,
                    [sys.executable, "-m", module, "--out", f"{tmp}/{name}", "--jobs", "1"],
                    {
                        "ROS_DOMAIN_ID": REPORT_DOMAINS[name],
                        "ROS_AUTOMATIC_DISCOVERY_RANGE": "LOCALHOST",
                    },
                )
                for name, tree, module in (
                    ("baseline", baseline, "pliobot_control.report"),
                    ("this", HERE, "pliobot_control.lab.report"),
                )
            }
        )
    # 1c6905a's report rewrites its own checkout's README results block: put it back
    subprocess.run(["git", "-C", str(baseline), "checkout", "--", "README.md"], check=False)
    return walls


def rows_of(
    tick: dict,
    graph: dict | None,
    live: dict | None,
    study: dict | None,
    report: dict | None = None,
) -> list[tuple]:
    """(what, baseline or None, this, unit[, per-repeat ratios]) rows; the live view's against
    the run without it (the baseline has no live view)."""
    rows = [
        (f"simulator core, {key}", value["baseline"], value["this"], "RTF", value.get("ratios", ()))
        for key, value in tick["rows"].items()
    ]
    if graph:
        rows += [
            (f"node graph, {key}", value["baseline"], value["this"], "RTF", value.get("ratios", ()))
            for key, value in graph["rows"].items()
        ]
    if live:
        without = live["rows"]["without --live"]
        rows += [
            (f"{live['scenario']} in one process, {key} (ratio: to without)", without, value, "RTF")
            for key, value in live["rows"].items()
            if key != "without --live"
        ]
    if study:
        rows.append(
            (
                "sensitivity study, 507 core runs, one process each, both at once",
                study["baseline"],
                study["this"],
                "wall s",
            )
        )
    if report:
        rows.append(
            (
                "report suite, each tree's own (this: 432 core runs, 1c6905a: 105), --jobs 1, "
                "both at once",
                report["baseline"],
                report["this"],
                "wall s",
            )
        )
    return rows


def table(rows, baseline: str, this: str) -> list[str]:
    """The markdown table; a row's ratio of medians is followed by the range of its per-repeat
    ratios where the benchmark gives them ("1.79x (1.52-1.91)")."""
    lines = [
        f"| what | unit | {baseline} (baseline) | {this} | ratio |",
        "|---|---|---:|---:|---:|",
    ]
    for what, base, mine, unit, *per_repeat in rows:
        ratio = mine / base if unit == "RTF" else base / mine  # always "times faster"
        shown = "(without)" if "(ratio: to without)" in what else f"{base:.3g}"
        ratios = per_repeat[0] if per_repeat else ()
        spread = f" ({min(ratios):.2f}-{max(ratios):.2f})" if len(ratios) > 1 else ""
        lines.append(f"| {what} | {unit} | {shown} | {mine:.3g} | {ratio:.2f}x{spread} |")
    return lines


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--baseline", type=Path, required=True)
    parser.add_argument("--repeats", type=int, default=5)
    parser.add_argument(
        "--study", action="store_true", help="also time the sensitivity study (~15 min)"
    )
    parser.add_argument(
        "--report", action="store_true", help="also time the report suite (~20 min)"
    )
    parser.add_argument("--no-graph", action="store_true", help="skip bench_graph.py")
    args = parser.parse_args()
    base = args.baseline.resolve()
    where = machine()
    tick = run_json("bench_tick.py", "--baseline", str(base), "--repeats", str(args.repeats))
    graph = (
        None
        if args.no_graph
        else run_json("bench_graph.py", "--baseline", str(base), "--repeats", str(args.repeats))
    )
    live = None if args.no_graph else run_json("bench_live.py", "--repeats", str(args.repeats))
    walls = {}
    for name, measure in (("study", study_walls_s), ("report", report_walls_s)):
        if getattr(args, name):
            try:  # a failed side-by-side command loses its row, not the rest
                walls[name] = measure(base)
            except SystemExit as failure:
                print(f"speed.py: {failure}; the table goes without that row", file=sys.stderr)
    study, report = walls.get("study"), walls.get("report")
    baseline, this = commit_of(base), commit_of(HERE)
    rows = rows_of(tick, graph, live, study, report)
    lines = table(rows, baseline, this)
    SPEED_MD.write_text(
        "\n".join(
            [
                "# Speed, beside a baseline commit",
                "",
                "Written by `python test/benchmarks/speed.py "
                f"--baseline <checkout of {baseline}> --repeats {args.repeats}"
                f"{' --study' if study else ''}{' --report' if report else ''}`; "
                "every row ran in that one invocation, the two commits alternating, medians of "
                "the repeats (the study and the report: one run of each tree, at the same time).",
                "",
                f"Machine: {where}.",
                "",
                *lines,
                "",
                "RTF = simulated seconds per wall second; ratio = how many times faster this "
                "commit is. The simulator core's rows come from test/benchmarks/bench_tick.py "
                "(open-loop trot at S = 1 mm; 'alone' replays recorded rates, 'with the "
                "controller' computes them every tick), the node graph's from "
                "test/benchmarks/bench_graph.py; both give in brackets the range of the repeats' "
                "own ratios (the two trees' runs of one repeat, side by side). Each ratio is one "
                "invocation's; between invocations on this shared machine they move by 10-20 % "
                "(docs/model.md section 10). Where the time "
                "goes and what the floor is: docs/model.md section 10 (the simulator) and "
                "docs/decisions.md#graph-tick (the graph).",
                "",
            ]
        )
    )
    print("\n".join([f"Machine: {where}", *lines]))


if __name__ == "__main__":
    main()
