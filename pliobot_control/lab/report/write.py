"""Writing the report: each recording read, judged and drawn, then DIR/report.md, DIR/metrics.json
and DIR/summary.md, and the results block of a README.

    all_metrics = write_report(results, Path("docs/report"), suite_wall_s, robustness_runs,
                               mirrors=mirror_runs(), readme=Path("README.md"))

report.md: the narrative (narrative.md, filled from this run), then per scenario its table
(metric, the paper's figure, ours, a verdict) and figure, how the robot stood, Fig. 26's pace
pair and the robustness study. summary.md: one row per stated result, each linked to its
section. The README's block between RESULTS_BEGIN and RESULTS_END, if it has both markers, is
replaced with the same table linked into DIR.
"""

from __future__ import annotations

import json
import math
import multiprocessing
import os
from pathlib import Path

from pliobot_control.lab import robustness
from pliobot_control.lab.judge import summarize
from pliobot_control.lab.recording import load_run
from pliobot_control.lab.report import narrative
from pliobot_control.lab.report.figures import plot_run
from pliobot_control.lab.report.rows import fmt, pace_pair, readme_table, results_table, rows_for, upright_line
from pliobot_control.lab.report.suite import Mirror
from pliobot_control.scenario import load_scenario

SUPPORT_KEYS = ("support_airborne_fraction", "support_one_foot_fraction",
                "support_two_feet_fraction", "support_three_or_four_feet_fraction")
RESULTS_BEGIN = "<!-- results:begin -->"
RESULTS_END = "<!-- results:end -->"


def _measure(job) -> dict:
    """Load one recording, judge it against its scenario and draw its figure; the summary."""
    name, record, figure = job
    scenario = load_scenario(name)
    run = load_run(record)
    plot_run(run, Path(name).stem, Path(figure), scenario)
    return summarize(run, scenario)


def write_report(results: dict[str, dict], out_dir: Path, suite_wall_s: float,
                 robustness_runs=None, jobs: int = 2, mirrors: dict[str, Mirror] | None = None,
                 readme: Path | None = None) -> dict:
    """Figures and summaries from each recording of `results` (suite.run_suite), then
    DIR/report.md, DIR/metrics.json and DIR/summary.md; with `robustness_runs`
    (pliobot_control.lab.robustness.study) a section on their spread, with `mirrors`
    (suite.mirror_runs) the narrative's mirror figures, with `readme` its results block. The
    recordings are read, judged and drawn `jobs` at a time. Returns metrics.json's content."""
    recorded = [name for name, result in results.items()
                if result["returncode"] == 0 and Path(result["record"]).is_file()]
    work = [(name, results[name]["record"], str(out_dir / f"{Path(name).stem}.png"))
            for name in recorded]
    if jobs > 1 and len(work) > 1:
        with multiprocessing.Pool(min(jobs, len(work))) as pool:
            summaries = dict(zip(recorded, pool.map(_measure, work)))
    else:
        summaries = {name: _measure(job) for name, job in zip(recorded, work)}
    all_metrics: dict[str, dict] = {}
    for name, result in results.items():
        all_metrics[Path(name).stem] = {"returncode": result["returncode"],
                                        "wall_s": result["wall_s"], **summaries.get(name, {})}
    values = {**narrative.robot_figures(), **narrative.measured_figures(all_metrics, mirrors),
              "wall_s": suite_wall_s, "scenarios": len(results), "jobs": jobs,
              "robustness_runs": len(robustness_runs or [])}
    lines = [narrative.render("head", values), "",
             narrative.render("wall_robustness" if robustness_runs else "wall", values), ""]
    for name in results:
        lines += _scenario_section(name, all_metrics[Path(name).stem])
    lines += _support_section(all_metrics)
    lines += _pace_pair_section(all_metrics, robustness_runs)
    if robustness_runs:
        max_start = max(abs(run.yaw0_mrad) for run in robustness_runs)
        lines += [narrative.render("robustness", {}), "", *robustness.markdown(robustness_runs),
                  "", narrative.render("robustness_note",
                                       {"max_start_deg": math.degrees(max_start * 1e-3)}), ""]
    (out_dir / "report.md").write_text("\n".join(lines))
    (out_dir / "metrics.json").write_text(json.dumps(all_metrics, indent=1, sort_keys=True,
                                                     allow_nan=False, default=str))
    (out_dir / "summary.md").write_text("\n".join(
        [narrative.render("summary", {}), "", *results_table(all_metrics, "report.md"), ""]))
    if readme is not None:
        link = Path(os.path.relpath(out_dir / "report.md", readme.resolve().parent)).as_posix()
        update_readme(readme, readme_table(all_metrics, link))
    return all_metrics


def _scenario_section(name: str, entry: dict) -> list[str]:
    stem = Path(name).stem
    lines = [f"## {stem}", "", load_scenario(name).description, ""]
    if "duration_s" not in entry:
        return lines + [narrative.render("failed", {"returncode": entry["returncode"],
                                                    "stem": stem}), ""]
    lines += ["| metric | paper | ours | verdict |", "|---|---|---|---|", upright_line(entry)]
    lines += [row.line(entry) for row in rows_for(stem)]
    return lines + ["", f"![{stem}]({stem}.png)", ""]


def _support_section(all_metrics: dict) -> list[str]:
    """How each run stood on the ground (/pliobot/foot_contacts, after the transient): the
    share of ticks in the air, on one foot, on two, on three or four. Not in the paper, which
    plans two feet down at every instant; the measurement behind 'Pace rocks and hops'."""
    stood = {name: m for name, m in all_metrics.items() if m.get(SUPPORT_KEYS[0]) is not None}
    if not stood:
        return []
    lines = [narrative.render("support", {}), "",
             "| run | gait | in the air | one foot | two feet | three or four | body height "
             "range per cycle (median) |", "|---|---|---|---|---|---|---|"]
    for name, m in stood.items():
        gait = load_scenario(name).controller_config().gait
        lines.append(f"| {name} | {gait} | " + " | ".join(f"{m[k]:.2f}" for k in SUPPORT_KEYS)
                     + f" | {fmt(m.get('cycle_height_range_mm'), 'mm')} |")
    compared = narrative.support_compared(all_metrics)
    if compared:
        lines += ["", narrative.render("support_compared", compared)]
    return lines + [""]


def _pace_pair_section(all_metrics: dict, robustness_runs) -> list[str]:
    pair = pace_pair(all_metrics)
    if pair is None:
        return []
    quintic, cycloid, verdict = pair
    lines = [narrative.render("pace_pair", {"quintic_deg": quintic, "cycloid_deg": cycloid,
                                            "verdict": verdict})]
    below, starts = robustness.pace_pairs(robustness_runs or [])
    if starts:
        lines.append(narrative.render("pace_pair_starts", {"below": below, "starts": starts}))
    return lines + [""]


def replace_results(text: str, table: list[str]) -> str | None:
    """`text` with the lines between RESULTS_BEGIN and RESULTS_END replaced by `table`; None
    unless both markers are there, in that order."""
    begin, end = text.find(RESULTS_BEGIN), text.find(RESULTS_END)
    if begin < 0 or end < begin:
        return None
    head = text[:begin + len(RESULTS_BEGIN)]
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
