"""`pliobot-report --out DIR`: run the report's suite through the node graph and write it.

    pliobot-report --out docs/report                          # the whole suite, ~25 min on 2 cores
    pliobot-report --out /tmp/r --scenarios straight --duration-s 0.5    # a quick check

Every scenario runs in each leg model (suite.LEG_MODELS), through the node graph for
suite.GRAPH_LEG_MODELS (one graph at a time, on the caller's ROS_DOMAIN_ID, beside the core
runs) and through the cores for the others. The whole suite also reruns every
scenario from perturbed starts and a last-bit probe start in each leg model
(robustness, runs that tip over stopped there), mirrors two runs (suite.mirror_runs), measures
the pace's first swing (first_swing) and, written to docs/report (the folder README.md's links
point into), rewrites the results block of README.md; to another folder it leaves README.md
alone unless `--readme PATH` names one.
"""

from __future__ import annotations

import argparse
import concurrent.futures
import sys
import textwrap
import time
from pathlib import Path

from pliobot_control.lab import robustness
from pliobot_control.lab.graph.node_params import load
from pliobot_control.lab.graph.outcome import EXACT_DATA_STATUSES
from pliobot_control.lab.report.first_swing import first_swing
from pliobot_control.lab.report.graph_child import run_suite, warm_context
from pliobot_control.lab.report.suite import (
    BEYOND_SUITE,
    DESIGNED_SUITE,
    GRAPH_LEG_MODELS,
    LEG_MODEL_TITLES,
    LEG_MODELS,
    PAPER_SUITE,
    SUITE,
    TROT_SUITE,
    mirror_runs,
)
from pliobot_control.lab.report.write import measure_recording, recording_job, write_report
from pliobot_control.scenario import ScenarioError
from pliobot_msgs_py.params import ParameterError


def _is_docs_report(out: Path) -> bool:
    """Whether `out` is ./docs/report, the folder the README's results links point into."""
    return out.resolve() == (Path.cwd() / "docs" / "report").resolve()


DESCRIPTION = """\
Run the report: the paper's Section 3 experiments (Figs. 26-35) and the runs beyond it, each
scenario in each leg model; judge every run from its MCAP recording against the paper's bounds;
write report.md, metrics.json and summary.md, with a figure per run, to --out.

The whole suite (no --scenarios, no --duration-s) also reruns every scenario from perturbed
starts (the robustness study), mirrors two runs and measures the pace's first swing; written to
docs/report, it rewrites the results block of README.md."""
"""What `pliobot-report --help` says the command does."""


def _listed(title: str, names) -> list[str]:
    """A help entry: `title`, then `names` comma-separated and wrapped below it."""
    return [
        f"  {title}:",
        textwrap.fill(
            ", ".join(names),
            96,
            initial_indent="      ",
            subsequent_indent="      ",
            break_on_hyphens=False,
        ),
    ]


def epilog() -> str:
    """The scenarios and leg models the report runs, examples and exit statuses."""
    return "\n".join(
        [
            "scenarios of the suite (config/scenarios/):",
            *_listed("the paper's", PAPER_SUITE),
            *_listed("in trot as well", TROT_SUITE),
            *_listed("beyond the paper", BEYOND_SUITE),
            *_listed("the designed gaits (pliobot-study design)", DESIGNED_SUITE),
            "",
            "leg models (sim.leg_compliance):",
            *(f"  {leg}: {LEG_MODEL_TITLES[leg]}" for leg in LEG_MODELS),
            "",
            "examples:",
            "  pliobot-report --out docs/report",
            "  pliobot-report --out /tmp/r --scenarios straight --duration-s 0.5",
            "",
            "exit status: 0 if every run's recording holds the exact run, 1 if not (the report is",
            "still written), 2 bad input (a scenario or a config file, named in one line).",
        ]
    )


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(
        prog="pliobot-report",
        formatter_class=argparse.RawDescriptionHelpFormatter,
        description=DESCRIPTION,
        epilog=epilog(),
    )
    parser.add_argument(
        "--out", required=True, type=Path, metavar="DIR", help="the folder to write the report to"
    )
    parser.add_argument(
        "--scenarios",
        nargs="*",
        default=None,
        metavar="NAME",
        help="scenario names or paths (default: the whole suite, below)",
    )
    parser.add_argument(
        "--jobs", type=int, default=2, metavar="N", help="processes for the core runs (default 2)"
    )
    parser.add_argument(
        "--duration-s",
        type=float,
        default=None,
        metavar="S",
        help="shorten every scenario to this sim time (quick checks)",
    )
    parser.add_argument(
        "--keep-recordings",
        action="store_true",
        help="keep each run's MCAP recording and scenario file in --out",
    )
    parser.add_argument(
        "--leg-models",
        nargs="*",
        default=list(LEG_MODELS),
        metavar="LEG",
        help="sim.leg_compliance values to run every scenario in (default: "
        + ", ".join(LEG_MODELS)
        + "); those of --graph-leg-models through "
        "the node graph, the others through the cores (whole suite only)",
    )
    parser.add_argument(
        "--graph-leg-models",
        nargs="*",
        default=list(GRAPH_LEG_MODELS),
        metavar="LEG",
        help="the leg models run through the node graph (default: "
        + ", ".join(GRAPH_LEG_MODELS)
        + ")",
    )
    parser.add_argument(
        "--no-robustness",
        action="store_true",
        help="skip the whole suite's start-perturbation study (what pliobot-study robustness runs)",
    )
    parser.add_argument(
        "--readme",
        type=Path,
        default=None,
        metavar="FILE",
        help="README whose results block to rewrite (default: README.md when "
        "the whole suite is written to docs/report, whose files its links "
        "name; none otherwise)",
    )
    args = parser.parse_args(argv)
    whole = args.scenarios is None and args.duration_s is None
    names = args.scenarios or list(SUITE)
    try:  # every scenario and the config files it runs with, before anything starts
        for name in names:
            load(name)
    except (ScenarioError, ParameterError) as error:
        print(f"pliobot-report: error: {error}", file=sys.stderr)
        return 2
    start = time.monotonic()
    graph_legs = [leg for leg in args.leg_models if leg in args.graph_leg_models]
    runs = mirrors = swings = None
    graph = []
    measured: dict[tuple[str, str], concurrent.futures.Future] = {}
    # Each recording is read, judged and drawn in a worker as soon as its run ends, beside the
    # next graph run, rather than all of them after the suite.
    measuring = concurrent.futures.ProcessPoolExecutor(1, mp_context=warm_context())

    def on_finished(leg, name, result):
        job = recording_job(args.out, leg, name, result)
        if job is not None:
            measured[(leg, name)] = measuring.submit(measure_recording, job)

    with measuring, concurrent.futures.ThreadPoolExecutor(1) as background:

        def start_graph():
            graph.append(
                background.submit(
                    run_suite,
                    names,
                    args.out,
                    1 if runs_study else args.jobs,
                    duration_s=args.duration_s,
                    leg_models=graph_legs,
                    finished=on_finished,
                )
            )

        runs_study = whole and not args.no_robustness
        if runs_study:
            # The graph runs go one at a time on the caller's own ROS domain, beside the study's
            # core runs (no ROS), started once the study's processes exist (not forked into them).
            print(
                "[report] robustness: every run again from perturbed starts (cores only), "
                "beside the graph runs"
            )
            runs = robustness.study(
                SUITE,
                processes=args.jobs,
                variants=robustness.leg_model_variants(args.leg_models),
                probe=True,
                stop_when_tipped=True,
                keep_data=[leg for leg in args.leg_models if leg not in graph_legs],
                started=start_graph,
            )
        else:
            start_graph()
        results = graph[0].result()
        summaries = {key: future.result() for key, future in measured.items()}
    if whole:
        print("[report] mirror runs and the pace's first swing (cores only)")
        mirrors = mirror_runs(leg_models=args.leg_models)
        swings = {leg: first_swing(leg) for leg in args.leg_models}
    wall = time.monotonic() - start
    readme = args.readme or (Path("README.md") if whole and _is_docs_report(args.out) else None)
    write_report(
        results,
        args.out,
        wall,
        runs,
        jobs=args.jobs,
        mirrors=mirrors,
        readme=readme,
        swings=swings,
        summaries=summaries,
    )
    if not args.keep_recordings:
        for by_name in results.values():
            for result in by_name.values():
                Path(result["record"]).unlink(missing_ok=True)
                Path(result["scenario"]).unlink(missing_ok=True)
    print(
        f"[report] wrote {args.out / 'report.md'}, {args.out / 'metrics.json'} and "
        f"{args.out / 'summary.md'} ({wall:.0f} s)"
    )
    return (
        0
        if all(
            r["returncode"] in EXACT_DATA_STATUSES
            for by_name in results.values()
            for r in by_name.values()
        )
        else 1
    )


if __name__ == "__main__":
    sys.exit(main())
