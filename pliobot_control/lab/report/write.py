"""Writing the report: each recording read, judged and drawn, then DIR/report.md, DIR/metrics.json
and DIR/summary.md, and the results block of a README.

    all_metrics = write_report(results, Path("docs/report"), suite_wall_s, robustness_runs,
                               mirrors=mirror_runs(), readme=Path("README.md"))

`results` is graph_child.run_suite's {leg model: {scenario: result}}; `robustness_runs` the study of
pliobot_control.lab.robustness over the same leg models (their Variant labels), with the probe.
report.md: the narrative (narrative.md, filled from this run), then per scenario its table
(metric, the paper's figure, and per leg model ours and a verdict: one number where the figure
is exactly reproducible, min / median / max over the perturbed starts where it is chaotic) and
its figures, how the robot stood, Fig. 26's pace pair and the study itself, with a check that
its 0 mrad core runs are the graph's recordings. metrics.json: {"runs": {leg model: {scenario:
summary}}, "starts": {leg model: {scenario: {key: spread}}}}. summary.md: one row per stated
result, each linked to its section. The README's block between RESULTS_BEGIN and RESULTS_END, if
it has both markers, is replaced with the same results, linked into DIR.
"""

from __future__ import annotations

import json
import math
import multiprocessing
import os
from pathlib import Path

from pliobot_control.lab import study_figures
from pliobot_control.lab.design import CLEARANCE_M
from pliobot_control.lab.graph.outcome import EXACT_DATA_STATUSES
from pliobot_control.lab.judge import BOUNDS, summarize
from pliobot_control.lab.recording import load_run
from pliobot_control.lab.report import narrative
from pliobot_control.lab.report.figures import plot_run
from pliobot_control.lab.report.readme_results import readme_table
from pliobot_control.lab.report.rows import (
    designed_from,
    fmt,
    pace_pair,
    results_table,
    rows_for,
    upright_line,
)
from pliobot_control.lab.report.suite import LEG_MODEL_TITLES, Mirror
from pliobot_control.scenario import load_scenario

SUPPORT_KEYS = (
    "support_airborne_fraction",
    "support_one_foot_fraction",
    "support_two_feet_fraction",
    "support_three_or_four_feet_fraction",
)
RESULTS_BEGIN = "<!-- results:begin -->"
RESULTS_END = "<!-- results:end -->"


def recording_job(out_dir: Path, leg: str, name: str, result: dict) -> tuple | None:
    """What `measure_recording` needs for one graph run of graph_child.run_suite (its scenario file,
    recording, figure path and title), or None if the run left no exact recording."""
    if result["returncode"] not in EXACT_DATA_STATUSES or not Path(result["record"]).is_file():
        return None
    stem = Path(name).stem
    return (
        result["scenario"],
        result["record"],
        str(Path(out_dir) / f"{stem}.{leg}.png"),
        f"{stem}, {leg} legs",
    )


def measure_recording(job) -> dict:
    """Load one recording, judge it against its scenario file and draw its figure; the summary."""
    scenario_path, record, figure, title = job
    scenario = load_scenario(scenario_path)
    run = load_run(record)
    plot_run(run, title, Path(figure), scenario)
    return summarize(run, scenario)


def study_spreads(runs) -> dict:
    """{leg model: {scenario: {key: Spread}}} for every figure the study's runs have (a row's
    bound where it has one)."""
    out: dict = {}
    for leg in dict.fromkeys(r.variant for r in runs):
        for stem in dict.fromkeys(r.scenario for r in runs if r.variant == leg):
            group = [r for r in runs if r.variant == leg and r.scenario == stem]
            bounds = {
                row.key: BOUNDS[row.family].limit
                for row in rows_for(stem)
                if row.family is not None
            }
            keys = dict.fromkeys(
                k for r in group for k, v in r.summary.items() if isinstance(v, float) or v is None
            )
            out.setdefault(leg, {})[stem] = {
                key: study_figures.spread(group, key, bounds.get(key)) for key in keys
            }
    return out


def graph_equals_core(all_metrics: dict, runs) -> tuple[int, int]:
    """How many (leg model, scenario) pairs have a 0 mrad core run whose result rows' figures
    equal the graph recording's bit for bit (for a run that tipped over: its tipping time, to
    1e-9 s, the core runs stopping there), and how many were compared."""
    same = compared = 0
    for run in runs:
        if run.yaw0_mrad != 0.0:
            continue
        graph = all_metrics.get(run.variant, {}).get(run.scenario)
        if not graph or graph.get("source") != "graph" or "duration_s" not in graph:
            continue
        compared += 1
        if study_figures.tipped(run):
            t = graph.get("tipped_over_at_s")
            same += t is not None and abs(t - run.summary["tipped_over_at_s"]) < 1e-9
        else:
            keys = [row.key for row in rows_for(run.scenario)]
            same += all(graph.get(k) == run.summary.get(k) for k in keys)
    return same, compared


def _spread_json(spread) -> dict:
    return {
        "min": spread.low,
        "median": spread.median,
        "max": spread.high,
        "starts": spread.starts,
        "tipped": spread.tipped,
        "met": spread.met,
        "exact": spread.exact,
        "nominal": spread.nominal,
    }


def write_report(
    results: dict[str, dict[str, dict]],
    out_dir: Path,
    suite_wall_s: float,
    robustness_runs=None,
    jobs: int = 2,
    mirrors: dict[str, dict[str, Mirror]] | None = None,
    readme: Path | None = None,
    swings: dict | None = None,
    summaries: dict | None = None,
) -> dict:
    """Figures and summaries from each recording of `results` (graph_child.run_suite), then
    DIR/report.md, DIR/metrics.json and DIR/summary.md; with `robustness_runs` (robustness.study
    over the leg models, with the probe) the spreads and a section on them, with `mirrors`
    (suite.mirror_runs) and `swings` (first_swing.first_swing per leg model) the narrative's
    figures, with `readme` its results block. The recordings are read, judged and drawn `jobs`
    at a time, but for those whose `measure_recording` summary `summaries` ({(leg model,
    scenario): summary}) already holds. Returns metrics.json's content."""
    summaries = dict(summaries or {})
    work, keys = [], []
    for leg, runs in results.items():
        for name, result in runs.items():
            job = recording_job(out_dir, leg, name, result)
            if job is not None and (leg, name) not in summaries:
                work.append(job)
                keys.append((leg, name))
    if jobs > 1 and len(work) > 1:
        with multiprocessing.Pool(min(jobs, len(work))) as pool:
            summaries.update(zip(keys, pool.map(measure_recording, work)))
    else:
        summaries.update((key, measure_recording(job)) for key, job in zip(keys, work))
    all_metrics: dict[str, dict[str, dict]] = {}
    for leg, runs in results.items():
        for name, result in runs.items():
            all_metrics.setdefault(leg, {})[Path(name).stem] = {
                "source": "graph",
                "returncode": result["returncode"],
                "wall_s": result["wall_s"],
                **summaries.get((leg, name), {}),
            }
    kept = [r for r in robustness_runs or [] if r.data is not None and r.variant not in results]
    for run in kept:  # the leg models run through the cores only
        stem = Path(run.scenario).stem
        plot_run(
            run.data,
            f"{stem}, {run.variant} legs (core run)",
            out_dir / f"{stem}.{run.variant}.png",
            load_scenario(run.scenario),
        )
        all_metrics.setdefault(run.variant, {})[stem] = {"source": "core", **run.summary}
    spreads = study_spreads(robustness_runs) if robustness_runs else {}
    values = {
        **narrative.robot_figures(swings),
        **narrative.measured_figures(all_metrics, spreads, mirrors, robustness_runs),
        "wall_s": suite_wall_s,
        "scenarios": len(next(iter(all_metrics.values()), {})),
        "leg_models": len(all_metrics),
        "jobs": jobs,
        "graph_legs": ", ".join(results) or "none",
        "core_legs": ", ".join(leg for leg in all_metrics if leg not in results) or "none",
        "robustness_runs": len(robustness_runs or []),
    }
    lines = [
        narrative.render("head", values),
        "",
        narrative.render("wall_robustness" if robustness_runs else "wall", values),
        "",
    ]
    names = list(
        dict.fromkeys(
            [*(name for runs in results.values() for name in runs), *(run.scenario for run in kept)]
        )
    )
    for name in names:
        lines += _scenario_section(name, all_metrics, spreads)
    lines += _support_section(all_metrics, spreads)
    lines += _pace_pair_section(all_metrics, robustness_runs)
    if any(designed_from(stem) != stem for m in all_metrics.values() for stem in m):
        lines += [narrative.render("designed", {"clearance_mm": CLEARANCE_M * 1e3}), ""]
    if robustness_runs:
        max_start = max(abs(run.yaw0_mrad) for run in robustness_runs)
        same, compared = graph_equals_core(all_metrics, robustness_runs)
        lines += [
            narrative.render("robustness", {}),
            "",
            *study_figures.markdown(robustness_runs),
            "",
            narrative.render(
                "robustness_note",
                {
                    "max_start_deg": math.degrees(max_start * 1e-3),
                    "same": same,
                    "compared": compared,
                },
            ),
            "",
        ]
    (out_dir / "report.md").write_text("\n".join(lines))
    stored = {
        "runs": all_metrics,
        "starts": {
            leg: {
                stem: {
                    row.key: _spread_json(by_key[row.key])
                    for row in rows_for(stem)
                    if row.key in by_key
                }
                for stem, by_key in by_stem.items()
            }
            for leg, by_stem in spreads.items()
        },
    }
    (out_dir / "metrics.json").write_text(
        json.dumps(stored, indent=1, sort_keys=True, allow_nan=False, default=str)
    )
    (out_dir / "summary.md").write_text(
        "\n".join(
            [
                narrative.render("summary", {}),
                "",
                *results_table(all_metrics, spreads, "report.md"),
                "",
            ]
        )
    )
    if readme is not None:
        link = Path(os.path.relpath(out_dir / "report.md", readme.resolve().parent)).as_posix()
        titles = {leg: LEG_MODEL_TITLES.get(leg, f"{leg} legs") for leg in all_metrics}
        update_readme(readme, readme_table(all_metrics, spreads, link, titles))
    return stored


def _legs(all_metrics: dict, spreads: dict, stem: str, key: str) -> dict:
    return {
        leg: (metrics.get(stem, {}), spreads.get(leg, {}).get(stem, {}).get(key))
        for leg, metrics in all_metrics.items()
    }


def _scenario_section(name: str, all_metrics: dict, spreads: dict) -> list[str]:
    stem = Path(name).stem
    lines = [f"## {stem}", "", load_scenario(name).description, ""]
    legs = list(all_metrics)
    for leg in legs:
        entry = all_metrics[leg].get(stem, {})
        if "duration_s" not in entry:
            lines += [
                f"{LEG_MODEL_TITLES.get(leg, leg)}: "
                + narrative.render(
                    "failed", {"returncode": entry.get("returncode"), "stem": f"{stem}.{leg}"}
                ),
                "",
            ]
    lines += [
        "| metric | paper | "
        + " | ".join(f"{LEG_MODEL_TITLES.get(leg, leg)} | verdict" for leg in legs)
        + " |",
        "|---|---|" + "---|---|" * len(legs),
        upright_line(_legs(all_metrics, spreads, stem, "max_tilt_deg")),
    ]
    lines += [row.line(_legs(all_metrics, spreads, stem, row.key)) for row in rows_for(stem)]
    figures = " ".join(
        f"![{stem}, {leg} legs]({stem}.{leg}.png)"
        for leg in legs
        if "duration_s" in all_metrics[leg].get(stem, {})
    )
    return lines + ["", figures, ""]


def _spread_text(summary: dict, spread, key: str) -> str:
    """A support figure: the run's two digits, or the range over the starts if chaotic."""
    if spread is not None and spread.exact is False and spread.finite:
        return f"{spread.low:.2f}-{spread.high:.2f}"
    value = summary.get(key)
    return "n/a" if value is None else f"{value:.2f}"


def _support_section(all_metrics: dict, spreads: dict) -> list[str]:
    """How each run stood on the ground (/pliobot/foot_contacts, after the transient): the
    share of ticks in the air, on one foot, on two, on three or four, per leg model (a chaotic
    run's as the range over its perturbed starts). Not in the paper, which plans two feet down
    at every instant; the measurement behind the pace paragraph."""
    rows = [
        (leg, stem, m)
        for leg, metrics in all_metrics.items()
        for stem, m in metrics.items()
        if m.get(SUPPORT_KEYS[0]) is not None
    ]
    if not rows:
        return []
    lines = [
        narrative.render("support", {}),
        "",
        "| run | leg model | gait | in the air | one foot | two feet | three or four | body "
        "height range per cycle (median) |",
        "|---|---|---|---|---|---|---|---|",
    ]
    for stem in dict.fromkeys(stem for _, stem, _ in rows):
        gait = load_scenario(stem).controller_config().gait
        for leg, _, m in (row for row in rows if row[1] == stem):
            by_key = spreads.get(leg, {}).get(stem, {})
            cells = [_spread_text(m, by_key.get(k), k) for k in SUPPORT_KEYS]
            height = by_key.get("cycle_height_range_mm")
            bounce = (
                f"{fmt(height.low)}-{fmt(height.high, 'mm')}"
                if height is not None and height.exact is False and height.finite
                else fmt(m.get("cycle_height_range_mm"), "mm")
            )
            tipped = "" if m.get("tipped_over_at_s") is None else " (tipped over)"
            lines.append(
                f"| {stem} | {leg}{tipped} | {gait} | " + " | ".join(cells) + f" | {bounce} |"
            )
    compared = narrative.support_compared(all_metrics.get("piezo", {}), spreads.get("piezo", {}))
    if compared:
        lines += ["", narrative.render("support_compared", compared)]
    return lines + [""]


def _pace_pair_section(all_metrics: dict, robustness_runs) -> list[str]:
    lines = []
    for leg, metrics in all_metrics.items():
        if "open-pace-quintic" not in metrics:
            continue
        pair = pace_pair(metrics)
        values = (
            {"quintic_deg": pair[0], "cycloid_deg": pair[1], "verdict": pair[2]}
            if pair
            else {"quintic_deg": None, "cycloid_deg": None, "verdict": "n/a"}
        )
        values["leg_model"] = LEG_MODEL_TITLES.get(leg, leg)
        lines.append(narrative.render("pace_pair", values))
        below, starts = study_figures.pace_pairs(
            [r for r in robustness_runs or [] if r.variant == leg]
        )
        if robustness_runs:
            lines.append(narrative.render("pace_pair_starts", {"below": below, "starts": starts}))
        lines.append("")
    if not lines:
        return []
    return [narrative.render("pace_pair_head", {}), "", *lines]


def replace_results(text: str, table: list[str]) -> str | None:
    """`text` with the lines between RESULTS_BEGIN and RESULTS_END replaced by `table`; None
    unless both markers are there, in that order."""
    begin, end = text.find(RESULTS_BEGIN), text.find(RESULTS_END)
    if begin < 0 or end < begin:
        return None
    head = text[: begin + len(RESULTS_BEGIN)]
    return head + "\n" + "\n".join(table) + "\n" + text[end:]


def update_readme(readme: Path, table: list[str]) -> bool:
    """Replace the README's results block with `table`; False (file untouched) if it has no
    block or does not exist."""
    if not readme.is_file():
        return False
    text = replace_results(readme.read_text(encoding="utf-8"), table)
    if text is None:
        return False
    readme.write_text(text, encoding="utf-8")
    return True
