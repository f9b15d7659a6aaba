"""`pliobot-study NAME`: run a study of many core runs, here or on a Dask cluster, and write it.

    pliobot-study robustness --scenarios straight-trot square-trot     # local pool, 2 processes
    pliobot-study sensitivity --scheduler tcp://10.0.0.5:8786           # on a Dask cluster
    pliobot-study gains --kp 0.5,1,2 --ki 0.5,1,2 --out docs/studies    # a gain grid
    pliobot-study gains --axes --kp 0.5,2 --ki 0.5,2 --kd 1000 --base-step 0.75,1.25   # a cross
    pliobot-study gains --sample 24 --seed 1 --leg-models piezo rigid  # a seeded sampler

Studies (each a module of pliobot_control.lab): `robustness` (every scenario from perturbed
starts, the report's table), `sensitivity` (one assumed robot parameter at a time), `gains`
(the yaw PID gains and base step around the paper's; a table and a plot), `design` (a search
of the gait and gains for the paper's bounds, lab/design_cli.py). The runs go through
pliobot_control.lab.executor: the local process pool (`--jobs`), or the Dask scheduler given by
`--scheduler ADDRESS` (an address, or a scheduler file `*.json`; workers must run this code:
`pip install .[cluster]` of the same commit). Progress goes to stderr (a bar on a terminal, a
flushed line per run when piped). Every finished run is cached under `--cache` (default
out/study-cache, keyed by its full inputs and the code version), so a study stopped by Ctrl-C, a
lost connection or a killed job resumes where it was when run again. A run that fails is
recorded with its error and the study goes on.

Writes OUT/NAME.md (the table, with the study's size, engine, wall time and failures),
OUT/NAME-runs.json (every run's inputs and judged figures, or its error) and, for `gains`,
OUT/NAME.png. Exit status: 0 if every run finished, 1 if some failed (the study is written),
2 for bad input (named in one line) or a scheduler that cannot be reached.
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import shlex
import sys
import textwrap
import time
from pathlib import Path

from pliobot_control.lab import design_cli, gains, robustness, sensitivity, study_figures
from pliobot_control.lab.executor import Progress, open_executor
from pliobot_control.lab.run_cache import RunCache, code_version
from pliobot_control.scenario import ScenarioError
from pliobot_msgs_py.params import ParameterError
from pliobot_sim.config import LEG_COMPLIANCE

STUDIES = ("robustness", "sensitivity", "gains")
TITLES = {
    "robustness": "How robust each bounded figure is to its start",
    "sensitivity": "How the paper's bounds depend on our assumed robot",
    "gains": "How much room there is around the paper's yaw gains",
}
DEFAULT_OUT = Path("out/studies")
DEFAULT_CACHE = Path("out/study-cache")


def _floats(text: str) -> list[float]:
    try:
        values = [float(v) for v in text.split(",") if v.strip()]
    except ValueError:
        raise argparse.ArgumentTypeError(
            f"{text!r} is not a comma-separated list of numbers"
        ) from None
    if not values:
        raise argparse.ArgumentTypeError("the list is empty")
    return values


DESCRIPTION = """\
Run a study: many runs of the core loop (the simulator and the controller tick for tick as the
node graph runs them, without ROS), on this machine's processes or a Dask cluster, and write its
table to --out. Every finished run is cached, so a study stopped by Ctrl-C or a lost connection
resumes where it was when the same command runs again."""
"""What `pliobot-study --help` says the command does."""
WHAT = {
    "robustness": "every scenario from perturbed starts (the start yaw off by a few mrad): "
    "how many starts meet each of the paper's bounds",
    "sensitivity": "the bounded scenarios with one assumed robot parameter changed at a "
    "time (the robot variants below)",
    "gains": "the yaw PID gains Kp, Ki, Kd and the base step S0 as factors on the paper's "
    "values: a grid, a cross (--axes) or a seeded sample (--sample)",
}
"""What each study runs, for its --help."""
HELP_WIDTH = 96


def _wrapped(text: str, indent: str = "  ") -> str:
    return textwrap.fill(
        text, HELP_WIDTH, initial_indent=indent, subsequent_indent=indent, break_on_hyphens=False
    )


def _study_help(name: str, scenarios) -> str:
    """A study's --help description: its title, what it runs, its scenarios (and variants)."""
    lines = [
        _wrapped(f"{TITLES[name]}: {WHAT[name]}.", ""),
        "",
        "scenarios by default (--scenarios):",
        _wrapped(", ".join(scenarios)),
    ]
    if name == "sensitivity":
        lines += ["", "robot variants:"]
        lines += [
            textwrap.fill(
                v.label + (f": {v.note}" if v.note else ""),
                HELP_WIDTH,
                initial_indent="  ",
                subsequent_indent="      ",
            )
            for v in sensitivity.robot_variants()
        ]
    return "\n".join(lines)


def _epilog() -> str:
    """Examples, what a study writes and the exit statuses, for `pliobot-study --help`."""
    return "\n".join(
        [
            "pliobot-study NAME --help: the study's options, the scenarios it runs by default.",
            "",
            "examples:",
            "  pliobot-study robustness --scenarios straight-trot square-trot",
            "  pliobot-study sensitivity --scheduler tcp://10.0.0.5:8786",
            "  pliobot-study gains --kp 0.5,1,2 --ki 0.5,1,2 --out docs/studies",
            "  pliobot-study gains --sample 24 --seed 1 --leg-models piezo rigid",
            "",
            "writes: OUT/NAME.md (the table), OUT/NAME-runs.json (every run's inputs and "
            "figures, or",
            "its error) and, for gains, OUT/NAME.png.",
            "",
            "exit status: 0 every run finished, 1 some failed (the study is still written), 2 bad",
            "input (named in one line) or a scheduler that cannot be reached, 130 interrupted.",
        ]
    )


def _parser() -> argparse.ArgumentParser:
    raw = argparse.RawDescriptionHelpFormatter
    parser = argparse.ArgumentParser(
        prog="pliobot-study", formatter_class=raw, description=DESCRIPTION, epilog=_epilog()
    )
    sub = parser.add_subparsers(
        dest="study", required=True, metavar="NAME", help=" | ".join((*STUDIES, "design"))
    )
    defaults = {
        "robustness": (robustness.DEFAULT_SCENARIOS, robustness.PERTURBATIONS_MRAD),
        "sensitivity": (sensitivity.SCENARIOS, sensitivity.DEFAULT_YAW0_MRAD),
        "gains": (gains.DEFAULT_SCENARIOS, gains.DEFAULT_YAW0_MRAD),
    }
    parsers = {
        name: sub.add_parser(
            name,
            help=WHAT[name],
            formatter_class=raw,
            description=_study_help(name, defaults[name][0]),
        )
        for name in STUDIES
    }
    for name, p in parsers.items():
        scenarios, yaw0 = defaults[name]
        p.add_argument(
            "--scheduler",
            metavar="ADDRESS",
            help="a Dask scheduler (tcp://host:8786, "
            "or a scheduler file *.json); default: the local process pool",
        )
        p.add_argument(
            "--jobs", type=int, default=2, metavar="N", help="local processes (default 2)"
        )
        p.add_argument(
            "--out",
            type=Path,
            default=DEFAULT_OUT,
            metavar="DIR",
            help=f"output folder (default {DEFAULT_OUT})",
        )
        p.add_argument(
            "--cache",
            type=Path,
            default=DEFAULT_CACHE,
            metavar="DIR",
            help=f"finished runs, for resuming (default {DEFAULT_CACHE})",
        )
        p.add_argument("--no-cache", action="store_true", help="run everything, store nothing")
        p.add_argument(
            "--scenarios",
            nargs="+",
            default=list(scenarios),
            metavar="NAME",
            help="scenario names or paths (default: the study's, above)",
        )
        p.add_argument(
            "--yaw-mrad",
            type=_floats,
            default=list(yaw0),
            metavar="LIST",
            help="start-yaw offsets, comma-separated (default "
            + ",".join(f"{v:g}" for v in yaw0)
            + ")",
        )
        p.add_argument(
            "--duration-s",
            type=float,
            default=None,
            metavar="S",
            help="shorten every run to this sim time (quick checks)",
        )
        p.add_argument(
            "--title", default=name, metavar="STEM", help=f"output file stem (default {name})"
        )
        if name != "sensitivity":
            default_legs = LEG_COMPLIANCE if name == "robustness" else ("piezo",)
            p.add_argument(
                "--leg-models",
                nargs="+",
                default=list(default_legs),
                choices=LEG_COMPLIANCE,
                help="sim.leg_compliance values (default " + " ".join(default_legs) + ")",
            )
    parsers["robustness"].add_argument(
        "--probe",
        action="store_true",
        help=f"also a start {robustness.PROBE_MRAD:g} mrad off, in "
        "its last bits: a figure it leaves unchanged is "
        "reproducible digit for digit",
    )
    g = parsers["gains"]
    for factor, label in gains.LABELS.items():
        g.add_argument(
            f"--{factor.replace('_', '-')}",
            type=_floats,
            default=[1.0],
            metavar="LIST",
            help=f"{label} factors on the paper's value, comma-separated (grid; default 1)",
        )
    g.add_argument(
        "--axes",
        action="store_true",
        help="instead of the grid: each factor's values alone, the others at 1 (a "
        "cross through the paper's point)",
    )
    g.add_argument(
        "--sample",
        type=int,
        default=None,
        metavar="N",
        help="instead of the grid: N points drawn log-uniformly within "
        + ", ".join(
            f"{gains.LABELS[k]} x{lo:g}..x{hi:g}" for k, (lo, hi) in gains.SAMPLE_RANGES.items()
        )
        + " (the paper's point added)",
    )
    g.add_argument("--seed", type=int, default=0, help="the sampler's seed (default 0)")
    design_cli.add_parser(sub, raw)
    return parser


def _runs_json(runs) -> list[dict]:
    return [
        {
            "scenario": r.scenario,
            "variant": r.variant,
            "yaw0_mrad": r.yaw0_mrad,
            "completed": r.completed,
            "error": r.error,
            "summary": r.summary,
        }
        for r in runs
    ]


def _plan(args):
    """The study's Jobs, its size in words, a function of its runs giving (markdown lines, extra
    files), and the GainStudy (gains only)."""
    if args.study == "robustness":
        jobs = robustness.study_jobs(
            args.scenarios,
            args.yaw_mrad,
            robustness.leg_model_variants(args.leg_models),
            args.probe,
            True,
            (),
            args.duration_s,
        )
        size = (
            f"{len(args.scenarios)} scenarios x {len(args.leg_models)} leg model(s) x "
            f"{len(args.yaw_mrad) + args.probe} starts = {len(jobs)} core runs"
        )
        return jobs, size, lambda runs: (study_figures.markdown(runs), []), None
    if args.study == "sensitivity":
        variants = sensitivity.robot_variants()
        jobs = robustness.study_jobs(
            args.scenarios, args.yaw_mrad, variants, duration_s=args.duration_s
        )
        size = (
            f"{len(variants)} robot variants x {len(args.scenarios)} scenarios x "
            f"{len(args.yaw_mrad)} starts = {len(jobs)} core runs"
        )

        def write(runs):
            if list(args.scenarios) != list(sensitivity.SCENARIOS):
                return study_figures.markdown(runs), []
            return sensitivity.table(runs, args.yaw_mrad), []

        return jobs, size, write, None
    if args.sample is not None and args.axes:
        raise ValueError("--sample and --axes are two designs: give one")
    if args.sample is not None:
        points = gains.sample(args.sample, args.seed)
    elif args.axes:
        points = gains.axes(args.kp, args.ki, args.kd, args.base_step)
    else:
        points = gains.grid(args.kp, args.ki, args.kd, args.base_step)
    study = gains.GainStudy(
        tuple(points),
        tuple(args.scenarios),
        tuple(args.yaw_mrad),
        tuple(args.leg_models),
        args.duration_s,
    )
    figure = args.out / f"{args.title}.png"

    def write(runs):
        verdicts = study.judge(runs)
        gains.plot(study, verdicts, figure)
        design = (
            f"a seeded log-uniform sample of {args.sample} points (seed {args.seed}; "
            "ranges "
            + ", ".join(
                f"{gains.LABELS[k]} x{lo:g}..x{hi:g}" for k, (lo, hi) in gains.SAMPLE_RANGES.items()
            )
            + ") and the paper's point"
            if args.sample is not None
            else (
                "one factor at a time through the paper's point (the others at 1): "
                if args.axes
                else "a grid: "
            )
            + "; ".join(
                f"{gains.LABELS[k]} x " + ", ".join(f"{v:g}" for v in getattr(args, k))
                for k in gains.FACTORS
            )
        )
        lines = [
            f"Gain points: {design}. Each factor multiplies the scenario's own value "
            "(config/controller.yaml: the `straight` profile for straight and square, "
            "`steering` for steering). Margin = (bound - |figure|) / bound, the worst over "
            "the starts and scenarios; a cell is the worst |figure| over the starts and "
            "(k/n) how many starts meet the bound.",
            "",
            f"![gain study]({figure.name})",
            "",
            *gains.markdown(study, verdicts),
        ]
        return lines, [figure]

    return study.jobs(), study.size, write, study


def main(argv=None) -> int:
    try:
        parser = _parser()  # the sensitivity study's help lists its robots, read from config/
    except ParameterError as error:
        print(f"pliobot-study: error: {error}", file=sys.stderr)
        return 2
    args = parser.parse_args(argv)
    command = "pliobot-study " + " ".join(
        shlex.quote(a) for a in (sys.argv[1:] if argv is None else argv)
    )
    if args.study == "design":
        return design_cli.main(args, command)
    try:
        if args.jobs < 1:
            raise ValueError(f"--jobs = {args.jobs} must be >= 1")
        if args.duration_s is not None and not 0.0 < args.duration_s <= 3600.0:
            raise ValueError(f"--duration-s = {args.duration_s:g} must be in (0, 3600]")
        jobs, size, write, study = _plan(args)
    except (ValueError, ScenarioError, ParameterError) as error:
        print(f"pliobot-study: error: {error}", file=sys.stderr)
        return 2
    cache = None if args.no_cache else RunCache(args.cache)
    load = os.getloadavg()[0] if hasattr(os, "getloadavg") else float("nan")
    print(f"[{args.title}] {size}", file=sys.stderr, flush=True)
    start = time.monotonic()
    progress = Progress(len(jobs), args.title)
    try:
        with open_executor(args.scheduler, args.jobs) as executor:
            print(f"[{args.title}] on {executor.name}", file=sys.stderr, flush=True)
            outcomes = []
            runs = robustness.run_jobs(
                jobs, executor=executor, cache=cache, progress=progress, outcomes=outcomes
            )
            engine = executor.name
    except RuntimeError as error:
        print(f"pliobot-study: error: {error}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        kept = (
            f"{progress.done - progress.failed} of {len(jobs)} runs are in {args.cache}: the "
            "same command resumes"
            if cache is not None
            else "nothing was cached (--no-cache)"
        )
        print(f"\n[{args.title}] interrupted; {kept}", file=sys.stderr)
        return 130
    wall = time.monotonic() - start
    failed = [r for r in runs if r.error]
    cached = sum(o.cached for o in outcomes)
    ran = [o.wall_s for o in outcomes if o.ok and o.wall_s == o.wall_s]
    per_run = sum(ran) / len(ran) if ran else float("nan")
    lines, files = write(runs)
    args.out.mkdir(parents=True, exist_ok=True)
    header = [
        f"# {TITLES[args.study]}",
        "",
        f"Written by `{command}` (code version {code_version()}).",
        "",
        f"Size: {size}, run on {engine}, {wall:.0f} s wall "
        f"({cached} of {len(runs)} runs from the cache; a run took {per_run:.1f} s of one worker "
        f"on average) on a machine with {os.cpu_count()} cores ({platform.machine()}, load "
        f"average {load:.1f} at the start)."
        + ("" if args.duration_s is None else f" Every run shortened to {args.duration_s:g} s."),
        "",
    ]
    if args.study == "gains":
        header += [_cluster_note(study, per_run), ""]
    tail = []
    if failed:
        tail = [
            "",
            f"## Failed runs ({len(failed)})",
            "",
            *[f"- {r.variant} {r.scenario} {r.yaw0_mrad:g} mrad: {r.error}" for r in failed],
        ]
    md = args.out / f"{args.title}.md"
    md.write_text("\n".join(header + lines + tail) + "\n", encoding="utf-8")
    (args.out / f"{args.title}-runs.json").write_text(
        json.dumps(_runs_json(runs), indent=1) + "\n", encoding="utf-8"
    )
    written = ", ".join(str(p) for p in [md, args.out / f"{args.title}-runs.json", *files])
    print(
        f"[{args.title}] {len(runs) - len(failed)} of {len(runs)} runs finished "
        f"({len(failed)} failed), {wall:.0f} s; wrote {written}",
        file=sys.stderr,
    )
    return 1 if failed else 0


FULL_GRID_VALUES_PER_FACTOR = 5
"""The full sweep the gain study's note prices: this many values of each of its 4 factors."""


def _cluster_note(study: gains.GainStudy, per_run_s: float) -> str:
    """What the full sweep would cost, from this study's measured time per run."""
    if per_run_s != per_run_s:
        return "Every run came from the cache: no time per run was measured in this invocation."
    points = FULL_GRID_VALUES_PER_FACTOR ** len(gains.FACTORS)
    runs = points * len(LEG_COMPLIANCE) * len(study.scenarios) * len(study.yaw0_mrad)
    hours = runs * per_run_s / 3600.0
    cores = os.cpu_count() or 1
    return (
        f"This is a modest study. The full sweep, a grid of {FULL_GRID_VALUES_PER_FACTOR} "
        f"values of each of the {len(gains.FACTORS)} factors ({points} points) in both leg "
        f"models from the same scenarios and starts, is {runs} core runs: at the "
        f"{per_run_s:.1f} s a run measured here, {hours:.1f} worker-hours, {hours / cores:.1f} h "
        f"on this machine's {cores} cores. That is what `--scheduler` and a cluster are for."
    )


if __name__ == "__main__":
    sys.exit(main())
