"""`pliobot-study design`: search a gait family's design, judge it, write it (lab.design).

    pliobot-study design --family trot                       # 60 trials, both leg models
    pliobot-study design --family pace --unconstrained --trials 100 --scheduler tcp://h:8786
    pliobot-study design --family trot --trials 0 --write-scenarios   # judge and write the best

The search is resumable: its trials live in --storage (default OUT/design.db, one Optuna study
per family and clearance), and the runs it has finished in --cache, so the same command after
Ctrl-C or a killed job goes on where it was; a larger --trials goes on searching. After the
search the best trial and the paper's gait are judged from the starts the search never saw and
on the neighbouring robots, and the study is written to OUT/design-FAMILY[-unconstrained].md
and .json; with --write-scenarios the best design becomes NAME-designed[-unconstrained].yaml in
config/scenarios/, one per run NAME (straight-trot-designed, straight-designed for pace, ...).
Exit status: 0 done, 1 some judging run failed, 2 bad input or no scheduler, 130 interrupted
(what was finished is kept).
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import sys
import time
from pathlib import Path

from pliobot_control.lab import design, design_judge, design_search
from pliobot_control.lab.executor import open_executor
from pliobot_control.lab.robustness import run_jobs
from pliobot_control.lab.run_cache import RunCache, code_version
from pliobot_msgs_py.params import CONFIG_DIR
from pliobot_sim.config import LEG_COMPLIANCE

DEFAULT_TRIALS = 60
"""Six CMA-ES generations of design_search.POPULATION: ~25 min on two cores, both leg models."""


def add_parser(sub, formatter) -> argparse.ArgumentParser:
    """The `design` subcommand's parser, on the studies' subparsers `sub`."""
    p = sub.add_parser(
        "design",
        help="search the gait and gains for the paper's bounds (Optuna CMA-ES), then judge "
        "the best from unseen starts",
        formatter_class=formatter,
        description=__doc__.split("\n\n", 1)[1],
    )
    p.add_argument("--family", choices=tuple(design.FAMILIES), default="trot")
    p.add_argument(
        "--leg-models",
        nargs="+",
        default=list(LEG_COMPLIANCE),
        choices=LEG_COMPLIANCE,
        help="the design is scored on the worst over these (default: both)",
    )
    p.add_argument(
        "--unconstrained",
        action="store_true",
        help=f"no floor on the swing clearance (default: at least {design.CLEARANCE_M * 1e3:g} mm)",
    )
    p.add_argument("--trials", type=int, default=DEFAULT_TRIALS, metavar="N")
    p.add_argument(
        "--range",
        action="append",
        default=[],
        type=_range,
        metavar="NAME=LOW,HIGH",
        help="another range for a dimension of the space (repeatable); see the study's table",
    )
    p.add_argument(
        "--title",
        metavar="STEM",
        help="the study's name and file stem (default design-FAMILY[-LEGS][-unconstrained])",
    )
    p.add_argument("--seed", type=int, default=0, help="CMA-ES's seed (default 0)")
    p.add_argument(
        "--storage", metavar="URL", help="Optuna storage (default sqlite:///OUT/design.db)"
    )
    p.add_argument("--no-judge", action="store_true", help="search only")
    p.add_argument(
        "--write-scenarios",
        action="store_true",
        help="write the best design as NAME-designed*.yaml in config/scenarios/",
    )
    p.add_argument(
        "--scenarios-dir",
        type=Path,
        default=CONFIG_DIR / "scenarios",
        metavar="DIR",
        help="where --write-scenarios writes (default: config/scenarios)",
    )
    p.add_argument("--scheduler", metavar="ADDRESS", help="a Dask scheduler; default local")
    p.add_argument("--jobs", type=int, default=2, metavar="N", help="local processes (default 2)")
    p.add_argument("--out", type=Path, default=Path("out/studies"), metavar="DIR")
    p.add_argument("--cache", type=Path, default=Path("out/study-cache"), metavar="DIR")
    p.add_argument("--no-cache", action="store_true")
    p.add_argument("--duration-s", type=float, default=None, metavar="S", help="shorten every run")
    return p


def _range(text: str) -> tuple[str, tuple[float, float]]:
    name, _, values = text.partition("=")
    try:
        low, high = (float(v) for v in values.split(","))
    except ValueError:
        raise argparse.ArgumentTypeError(f"{text!r} is not NAME=LOW,HIGH") from None
    return name.strip(), (low, high)


def _say(line: str) -> None:
    print(line, file=sys.stderr, flush=True)


def main(args, command: str) -> int:
    """Run the design study of `args` (its parser: add_parser)."""
    try:
        if args.trials < 0:
            raise ValueError(f"--trials = {args.trials} must be >= 0")
        if args.jobs < 1:
            raise ValueError(f"--jobs = {args.jobs} must be >= 1")
        problem = design.DesignProblem(
            args.family,
            tuple(args.leg_models),
            0.0 if args.unconstrained else design.CLEARANCE_M,
            space=design.with_ranges(design.SPACE, dict(args.range)),
            duration_s=args.duration_s,
            name=args.title,
        )
        args.out.mkdir(parents=True, exist_ok=True)
        storage = args.storage or f"sqlite:///{(args.out / 'design.db').resolve()}"
        study = design_search.open_study(problem, storage, args.seed)
    except (ValueError, RuntimeError) as error:
        print(f"pliobot-study: error: {error}", file=sys.stderr)
        return 2
    cache = None if args.no_cache else RunCache(args.cache)
    per_trial = len(problem.jobs(problem.paper()))
    _say(
        f"[{problem.title}] {len(problem.space)} dimensions, {per_trial} core runs a trial "
        f"({len(problem.leg_models)} leg model(s) x {len(design.RUNS)} runs x "
        f"{len(problem.starts)} starts), {args.trials} trials in {storage}"
    )
    load = os.getloadavg()[0]
    start = time.monotonic()
    try:
        with open_executor(args.scheduler, args.jobs) as executor:
            _say(f"[{problem.title}] on {executor.name}")
            cost = design_search.search(problem, study, args.trials, executor, cache, _say)
            engine = executor.name
            if args.no_judge or not study.trials:
                return 0
            values, worst, number = design_search.best_design(study)
            judgements = []
            failed = judged = 0
            for label, v in (("paper's gait", problem.paper()), (f"trial {number}", values)):
                starts, around = design_judge.judge_jobs(problem, v, label)
                _say(f"[{problem.title}] judging {label}: {len(starts) + len(around)} runs")
                runs = run_jobs(starts + around, executor=executor, cache=cache)
                failed += sum(bool(r.error) for r in runs)
                judged += len(runs)
                judgements.append(
                    design_judge.Judgement(
                        label,
                        v,
                        design.JUDGE_STARTS,
                        tuple(runs[: len(starts)]),
                        tuple(starts),
                        tuple(runs[len(starts) :]),
                        tuple(around),
                    )
                )
    except RuntimeError as error:
        print(f"pliobot-study: error: {error}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        _say(f"\n[{problem.title}] interrupted; the finished trials are in {storage}")
        return 130
    wall = time.monotonic() - start
    runs_total, worker_s = design_search.study_cost(study)
    shuffle = design_judge.is_shuffle(judgements[1], problem)
    cost_line = (
        f"Search cost: {runs_total} core runs, {worker_s / 3600:.2f} worker-hours. This "
        f"invocation: {cost.core_runs} search runs ({cost.cached_runs} more from the cache) "
        f"and {judged} judging runs, {wall:.0f} s wall on "
        f"{engine}, a machine with {os.cpu_count()} cores ({platform.machine()}, load "
        f"{load:.1f} at the start)."
    )
    best = (values, worst, number, shuffle)
    lines = _markdown(problem, study, judgements, best, command, cost_line)
    md = args.out / f"{problem.title}.md"
    md.write_text("\n".join(lines) + "\n", encoding="utf-8")
    record = {
        "problem": problem.title,
        "best_trial": number,
        "worst_margin": worst,
        "values": values,
        "shuffle": shuffle,
        "trials": [
            {"number": t.number, "value": t.value, "params": t.params, **t.user_attrs}
            for t in study.trials
            if t.value is not None
        ],
    }
    (args.out / f"{problem.title}.json").write_text(json.dumps(record, indent=1) + "\n")
    written = [md, args.out / f"{problem.title}.json"]
    if args.write_scenarios:
        documents = design.designed_scenarios(
            problem, values, f"trial {number} of {problem.title}, worst search margin {worst:+.3f}"
        )
        written += design.write_scenarios(documents, args.scenarios_dir)
    _say(
        f"[{problem.title}] best trial {number}, worst margin {worst:+.3f}; wrote "
        + ", ".join(str(p) for p in written)
    )
    return 1 if failed else 0


def _markdown(problem, study, judgements, best, command: str, cost_line: str) -> list[str]:
    """The study's markdown: the search, the best design against the paper's, the judging's
    tables and the search's progress. `best` is (values, worst margin, trial number, shuffle)."""
    values, worst, number, shuffle = best
    done = [t for t in study.trials if t.value is not None]
    paper_trial = next((t for t in done if t.user_attrs.get("paper")), None)
    lines = [
        f"# Gait design: {problem.family}"
        + (
            f", swing clearance at least {problem.min_clearance_m * 1e3:g} mm"
            if problem.min_clearance_m
            else ", no clearance floor"
        ),
        "",
        f"Written by `{command}` (code version {code_version()}).",
        "",
        f"Search: Optuna's CMA-ES sampler over {len(problem.space)} controller dimensions, "
        f"population {design_search.POPULATION}, {len(done)} trials (the paper's gait the first), "
        f"each scored on {len(problem.leg_models)} leg model(s) x {len(design.RUNS)} runs x "
        f"{len(problem.starts)} starts ({', '.join(s.label for s in problem.starts)}); "
        f"score = the worst margin (lab/design.py). {cost_line}",
        "",
        f"Best: trial {number}, worst search margin {worst:+.3f}"
        + (
            f" (the paper's gait: {paper_trial.value:+.3f}, worst run "
            f"{paper_trial.user_attrs.get('worst_run')})"
            if paper_trial
            else ""
        )
        + "."
        + (
            " It is a shuffle: its soles rise less than "
            f"{design.CLEARANCE_M * 1e3:g} mm in swing (median), not the answer."
            if shuffle
            else ""
        ),
        "",
        "| dimension | paper | best | range |",
        "|---|---|---|---|",
    ]
    paper = problem.paper()
    for d in problem.space:
        lines.append(
            f"| {d.name} | {paper[d.name]:.4g} | {values[d.name]:.4g} | "
            f"{d.low:g} .. {d.high:g}{' (log)' if d.log else ''} |"
        )
    lines += [
        "",
        "## Judged from starts the search did not see",
        "",
        "Each cell: |figure| min / median / max over the starts "
        f"({', '.join(s.label for s in design.JUDGE_STARTS)}), (met / starts).",
        "",
        *design_judge.figure_table(problem, judgements),
        "",
        "## On the neighbouring robots (compliant legs, start yaw 0)",
        "",
        *design_judge.neighbour_table(problem, judgements),
        "",
        *(
            [
                "## The pace's landing in closed form (pliobot_sim.model.pace)",
                "",
                "The free side falls while its feet swing; they land when the lift above the "
                "falling body meets the ground, with the stroke still to come pressed into the "
                "legs (compliant) or the contact law (rigid). sigma* is the largest swing "
                "fraction whose press stays within the weight (a sufficient rule): a swing "
                "fraction above it throws the body off its feet.",
                "",
                *design_judge.landing_lines(problem, judgements),
                "",
            ]
            if problem.family == "pace"
            else []
        ),
        "## What the gait costs (straight run, median over the judging's starts)",
        "",
        *design_judge.cost_table(problem, judgements),
        "",
        "## Search progress",
        "",
        "| trials | best so far | worst run of the best |",
        "|---|---|---|",
    ]
    best = -float("inf")
    best_run = ""
    for i, t in enumerate(done):
        if t.value > best:
            best, best_run = t.value, t.user_attrs.get("worst_run", "")
        if (i + 1) % design_search.POPULATION == 0 or i + 1 == len(done):
            lines.append(f"| {i + 1} | {best:+.3f} | {best_run} |")
    return lines
