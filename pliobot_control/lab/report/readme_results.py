"""The README's results table: one row per result of the paper, its bound, then each run that
claims it, every cell a link into the report.

    readme_table(all_metrics, spreads, "docs/report/report.md", titles)   # markdown lines

The cells are the report's own (pliobot_control.lab.report.rows: `upright_cells`, the spread's
verdict), so the README says nothing the report does not.
"""

from __future__ import annotations

from pliobot_control.lab.judge import BOUNDS
from pliobot_control.lab.report.rows import pace_pair, paper_family, rows_for
from pliobot_control.lab.study_figures import Spread

# The README's table: one row per result of the paper, its bound, then each run that claims it
# (the paper's gait first, then the variants beyond the paper), so the table stays short.
README_RESULTS = (
    (
        "open-loop trot: max abs yaw (Fig. 27)",
        ("open-trot-quintic", "open-trot-cycloid", "open-trot-quintic-designed"),
    ),
    (
        "straight line: max lateral deviation (Fig. 32)",
        (
            "straight",
            "straight-trot",
            "straight-pace-overlap",
            "straight-designed",
            "straight-trot-designed",
            "path-straight",
            "path-straight-pace-overlap",
            "path-straight-designed",
        ),
    ),
    (
        "steering: worst rise time (Fig. 33)",
        (
            "steering",
            "steering-trot",
            "steering-pace-overlap",
            "steering-trot-skid",
            "steering-pace-overlap-skid",
            "steering-designed",
            "steering-trot-designed",
        ),
    ),
    (
        "square: worst steady-state yaw error (Fig. 34)",
        ("square", "square-trot", "square-pace-overlap", "square-designed", "square-trot-designed"),
    ),
    (
        "circle: end offset from the start (Fig. 35: 0.2 cm in x and in y)",
        ("circle", "circle-trot", "circle-designed", "circle-trot-designed"),
    ),
    (
        "square and circle with position feedback: final position error (beyond the paper)",
        ("path-square", "path-circle", "path-square-designed", "path-circle-designed"),
    ),
)


def _claim(stem: str, summary: dict | None, spread: Spread | None) -> tuple[str, str] | None:
    """(bound, 'stem figure verdict') of the first result row of `stem`, None without the run."""
    if summary is None:
        return None
    if "duration_s" not in summary:
        return "", f"{stem} FAILED"
    row = next(r for r in rows_for(stem) if r.result)
    bound = BOUNDS.get(stem) or BOUNDS.get(paper_family(stem))
    text = f"<= {bound.limit:g} {row.unit}".strip() if bound else row.paper.split(" (")[0]
    figure, verdict = row.cells(summary, spread)
    return text, f"{stem} {figure}: {verdict}"


def readme_table(
    all_metrics: dict, spreads: dict | None, report_link: str, titles: dict | None = None
) -> list[str]:
    """The short results table for the README: a row per paper result (README_RESULTS), the
    paper's bound and, per leg model (a column each, `titles` naming them), every run of it with
    its figure and verdict (a chaotic figure as min / median / max over the starts)."""
    legs = list(all_metrics)
    names = [(titles or {}).get(leg, f"{leg} legs") for leg in legs]
    lines = ["| result | bound | " + " | ".join(names) + " |", "|---|---|" + "---|" * len(legs)]
    pace_cells = []
    for leg in legs:
        pair = pace_pair(all_metrics[leg])
        pace_cells.append(
            f"{pair[0]:.3g} vs {pair[1]:.3g} deg: {pair[2]}"
            if pair
            else "a run tipped over: misses"
        )
    if any(f"open-pace-{k}" in m for m in all_metrics.values() for k in ("quintic", "cycloid")):
        lines.append(
            f"| [open-loop pace: quintic drifts less than cycloid (Fig. 26)]"
            f"({report_link}#pace-quintic-against-cycloid) | quintic < cycloid | "
            + " | ".join(pace_cells)
            + " |"
        )
    for label, stems in README_RESULTS:
        per_leg, bounds = [], set()
        for leg in legs:
            claims = []
            for stem in stems:
                row = next((r for r in rows_for(stem) if r.result), None)
                spread = (spreads or {}).get(leg, {}).get(stem, {}).get(row.key) if row else None
                claim = _claim(stem, all_metrics[leg].get(stem), spread)
                if claim:
                    claims.append((stem, claim))
                    if claim[0]:
                        bounds.add(claim[0])
            per_leg.append(claims)
        if not any(per_leg):
            continue
        shared = bounds.pop() if len(bounds) == 1 else ""
        cells = [
            "; ".join(
                f"[{c[1]}{'' if shared else ' (' + c[0] + ')'}]({report_link}#{s})"
                for s, c in claims
            )
            for claims in per_leg
        ]
        lines.append(f"| {label} | {shared or 'per run'} | " + " | ".join(cells) + " |")
    return lines
