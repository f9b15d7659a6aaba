"""The report's table rows: per scenario, a figure of `judge.summarize`, the paper's, a verdict.

    for row in rows_for("straight-trot"):
        row.line(summary)          # "| max lateral deviation | 0.4 cm (Fig. 32) | 0.211 cm | meets |"
    results_table(all_metrics, "report.md")   # one row per stated result, linked to its section

Bounds come from `pliobot_control.lab.judge.BOUNDS`; the other paper figures are the paper's
own (compared in kind). A scenario `<paper name><suffix>` (VARIANT_SUFFIXES) is judged by the
paper scenario's rows.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Callable

from pliobot_control.lab.judge import BOUNDS, TIPPED_TILT_DEG

VARIANT_SUFFIXES = ("-trot", "-pace-overlap")


def paper_family(stem: str) -> str:
    """The paper scenario a run repeats: 'steering-trot-skid' -> 'steering', 'square-pace-overlap'
    -> 'square', 'straight' -> 'straight'."""
    for suffix in VARIANT_SUFFIXES:
        if suffix in stem:
            return stem.split(suffix)[0]
    return stem


def fmt(value, unit="") -> str:
    """A figure for a table: 3 significant digits (whole numbers from 1000), 'n/a' if undefined."""
    if value is None or (isinstance(value, float) and math.isnan(value)):
        return "n/a"
    text = f"{value:.3g}" if abs(value) < 1000 else f"{value:.0f}"
    return f"{text} {unit}".strip()


@dataclass(frozen=True)
class Row:
    """One line of the report: a figure, the paper's, and how ours is judged; `result`: one of
    the results the summary table lists."""

    label: str
    key: str
    paper: str
    unit: str = ""
    verdict: Callable[[float | None], str] | None = None
    result: bool = False

    def judge(self, summary: dict) -> str:
        return self.verdict(summary.get(self.key)) if self.verdict else ""

    def line(self, summary: dict) -> str:
        return (f"| {self.label} | {self.paper} | {fmt(summary.get(self.key), self.unit)} | "
                f"{self.judge(summary)} |")


def _within(family: str):
    bound = BOUNDS[family]
    return lambda v: "meets" if bound.met(v) else "misses"


def _sign(expected):
    return lambda v: "same direction" if v is not None and v * expected > 0 else \
        "opposite direction"


def _info(_):
    return "in kind"


def _none_left(v):
    return "meets" if v == 0 else "misses"


def _bounded(label: str, family: str, paper: str, unit: str) -> Row:
    """A row held to BOUNDS[family]; `paper` formats {limit} and {source}."""
    bound = BOUNDS[family]
    return Row(label, bound.key, paper.format(limit=f"{bound.limit:g}", source=bound.source),
               unit, _within(family), result=True)


def upright_line(summary: dict) -> str:
    """The first line of every table: whether the robot stayed on its feet."""
    tipped = summary.get("tipped_over_at_s")
    return f"| stays upright (tilt < {TIPPED_TILT_DEG:g} deg) | walks | " + (
        f"tipped over at {tipped:.2f} s | misses |" if tipped is not None else
        f"upright, max tilt {summary.get('max_tilt_deg', 0.0):.1f} deg | meets |")


# Not in the paper: a trot's diagonal stance pair turns at L^2 / (L^2 + W^2) of Eq. 39 when its
# feet slide (pliobot_sim.model.turning.skid_efficiency); pace (a same-side pair) turns by
# dynamics only.
SKID_ROW = Row("rate / sliding diagonal", "skid_turning_rate_ratio",
               "not in the paper (trot: 1)", "")

# Fig. 25: what the actuators did to leg 1's foot, from the recorded actuator states.
FOOT_ROWS = (Row("leg 1 foot stroke (x range, FK of the recorded actuators)", "foot_stroke_mm",
                 "Fig. 25: S + 2 S1 quintic, S cycloid", "mm", _info),
             Row("stroke / commanded", "foot_stroke_ratio", "1", ""),
             Row("leg 1 foot lift (y range)", "foot_lift_mm", "Fig. 25: h = 1 mm", "mm", _info),
             Row("lift / commanded", "foot_lift_ratio", "1", ""))

OPEN_LOOP = ("open-pace-quintic", "open-pace-cycloid", "open-trot-quintic", "open-trot-cycloid")


def _open_loop_rows(name: str) -> list[Row]:
    yaw = (_bounded("max abs yaw", "open-trot", "within +-{limit} deg ({source})", "deg")
           if "trot" in name else Row("max abs yaw", "max_abs_yaw_deg",
                                      "quintic < cycloid (Fig. 26)", "deg"))
    return [yaw,
            Row("steady yaw rate (a straight gait: 0)", "turning_rate_deg_per_s", "not stated",
                "deg/s", _info),
            Row("yaw kick per stride (std of the cycle-to-cycle change)",
                "stride_yaw_jitter_deg", "not stated", "deg", _info),
            Row("forward speed", "forward_speed_cm_per_s", "not stated", "cm/s", _info),
            Row("slip ratio 1 - v/(2S/T)", "slip_ratio", "not stated", "", _info),
            Row("end offset x, y", "end_offset_cm", "Figs. 26-27 (in kind)", "cm", _info),
            *FOOT_ROWS]


def _turn_rows(paper: str, direction: float) -> list[Row]:
    return [Row("turning rate", "turning_rate_deg_per_s", paper, "deg/s", _sign(direction),
                result=True),
            Row("rate / Eq. 39", "turning_rate_ratio", "1 (model)", ""),
            SKID_ROW,
            Row("turning radius", "turning_radius_cm", "Eq. 43", "cm"),
            Row("radius / Eq. 43", "turning_radius_ratio", "1 (model)", "")]


def _path_rows(first: Row) -> list[Row]:
    others = [Row("max cross-track error", "cross_track_error_max_cm", "-", "cm"),
              Row("rms cross-track error", "cross_track_error_rms_cm", "-", "cm"),
              Row("final position error", "final_position_error_cm", "-", "cm"),
              Row("time to complete", "time_to_complete_s", "-", "s")]
    return [first] + [row for row in others if row.key != first.key]


ROWS: dict[str, list[Row]] = {
    **{name: _open_loop_rows(name) for name in OPEN_LOOP},
    "turn-left": _turn_rows("monotonic left turn (Fig. 28)", +1),
    "turn-right": _turn_rows("monotonic right turn (Fig. 28)", -1),
    "turn-in-place": [Row("turning rate", "turning_rate_deg_per_s",
                          "rotates in place (Figs. 29-30)", "deg/s", _sign(-1), result=True),
                      Row("rate / Eq. 39", "turning_rate_ratio", "1 (model)", ""),
                      SKID_ROW,
                      Row("end offset from start", "end_offset_cm", "little translation",
                          "cm", _info)],
    "straight": [_bounded("max lateral deviation", "straight", "{limit} cm ({source})", "cm"),
                 Row("forward speed", "forward_speed_cm_per_s", "not stated", "cm/s", _info)],
    "steering": [_bounded("worst rise time into band", "steering",
                          "each step within {limit} s ({source})", "s"),
                 Row("worst settling time", "max_settling_time_s", "then held", "s"),
                 Row("worst steady-state error", "max_steady_state_error_deg", "held", "deg"),
                 Row("steps never settled", "unsettled_step_count", "0", "", _none_left)],
    "square": [_bounded("worst steady-state yaw error", "square", "<= {limit} deg ({source})",
                        "deg"),
               Row("end offset x", "end_offset_x_cm", "4.21 cm", "cm", _info),
               Row("end offset y", "end_offset_y_cm", "0.06 cm", "cm", _info)],
    "circle": [Row("end offset x", "end_offset_x_cm", "0.2 cm (Fig. 35)", "cm", _info),
               Row("end offset y", "end_offset_y_cm", "0.2 cm", "cm", _info),
               Row("rms yaw tracking error", "rms_yaw_tracking_error_deg", "not stated", "deg"),
               Row("turning radius", "turning_radius_cm", "v / omega_ref", "cm")],
    "path-straight": _path_rows(_bounded("max cross-track error", "path-straight",
                                         "yaw-only straight line: {limit} cm ({source})", "cm")),
    "path-square": _path_rows(_bounded("final position error", "path-square",
                                       "yaw-only square: 4.21 cm (Fig. 34); {source}: {limit} cm",
                                       "cm")),
    "path-circle": _path_rows(_bounded("final position error", "path-circle",
                                       "yaw-only circle: 0.2/0.2 cm (Fig. 35); {source}: "
                                       "{limit} cm", "cm")),
}


def rows_for(stem: str) -> list[Row]:
    """The rows a scenario is judged by: its own, or its paper scenario's."""
    return ROWS.get(stem) or ROWS.get(paper_family(stem), [])


def pace_pair(all_metrics: dict) -> tuple[float, float, str] | None:
    """Fig. 26's claim: (quintic's max |yaw|, cycloid's, verdict), None without both runs."""
    pace = [all_metrics.get(f"open-pace-{k}", {}).get("max_abs_yaw_deg")
            for k in ("quintic", "cycloid")]
    if any(v is None for v in pace):
        return None
    return pace[0], pace[1], "meets" if pace[0] < pace[1] else "misses"


def results_table(all_metrics: dict, report_link: str) -> list[str]:
    """One row per stated result of the runs in `all_metrics` (suite order): scenario (linked to
    its section of `report_link`), the paper's bound, our figure, the verdict."""
    lines = ["| scenario | result | paper | ours | verdict |", "|---|---|---|---|---|"]
    for stem, summary in all_metrics.items():
        link = f"[{stem}]({report_link}#{stem})"
        if "duration_s" not in summary:          # the run failed: no figures
            lines.append(f"| {link} | run | completes | FAILED | misses |")
            continue
        for row in rows_for(stem):
            if row.result:
                lines.append(f"| {link} | {row.label} | {row.paper} | "
                             f"{fmt(summary.get(row.key), row.unit)} | {row.judge(summary)} |")
        if stem == "open-pace-quintic" and (pair := pace_pair(all_metrics)):
            quintic, cycloid, verdict = pair
            lines.append(f"| [open-pace-quintic, -cycloid]({report_link}#pace-quintic-against-"
                         f"cycloid) | max abs yaw | quintic < cycloid (Fig. 26) | "
                         f"quintic {quintic:.3g} deg, cycloid {cycloid:.3g} deg | {verdict} |")
    return lines


# The README's table: one row per result of the paper, its bound, then each run that claims it
# (the paper's gait first, then the variants beyond the paper), so the table stays short.
README_RESULTS = (
    ("open-loop trot: max abs yaw (Fig. 27)", ("open-trot-quintic", "open-trot-cycloid")),
    ("straight line: max lateral deviation (Fig. 32)",
     ("straight", "straight-trot", "straight-pace-overlap", "path-straight",
      "path-straight-pace-overlap")),
    ("steering: worst rise time (Fig. 33)",
     ("steering", "steering-trot", "steering-pace-overlap", "steering-trot-skid",
      "steering-pace-overlap-skid")),
    ("square: worst steady-state yaw error (Fig. 34)",
     ("square", "square-trot", "square-pace-overlap")),
    ("square and circle with position feedback: final position error (beyond the paper)",
     ("path-square", "path-circle")),
)


def _claim(stem: str, summary: dict | None) -> tuple[str, str] | None:
    """(bound, 'stem figure verdict') of the first result row of `stem`, None without the run."""
    if summary is None:
        return None
    if "duration_s" not in summary:
        return "", f"{stem} FAILED"
    row = next(r for r in rows_for(stem) if r.result)
    bound = BOUNDS.get(stem) or BOUNDS.get(paper_family(stem))
    text = f"<= {bound.limit:g} {row.unit}".strip() if bound else row.paper.split(" (")[0]
    return text, f"{stem} {fmt(summary.get(row.key), row.unit)} {row.judge(summary)}"


def readme_table(all_metrics: dict, report_link: str) -> list[str]:
    """The short results table for the README: a row per paper result (README_RESULTS), the
    paper's bound and every run of it in `all_metrics` with its figure and verdict."""
    lines = ["| result | bound | ours (run: figure, verdict) |", "|---|---|---|"]
    pair = pace_pair(all_metrics)
    if pair:
        lines.append(f"| [open-loop pace: quintic drifts less than cycloid (Fig. 26)]"
                     f"({report_link}#pace-quintic-against-cycloid) | quintic < cycloid | "
                     f"{pair[0]:.3g} vs {pair[1]:.3g} deg {pair[2]} |")
    for label, stems in README_RESULTS:
        claims = [(s, c) for s in stems if (c := _claim(s, all_metrics.get(s)))]
        if not claims:
            continue
        bounds = {c[0] for _, c in claims if c[0]}
        shared = bounds.pop() if len(bounds) == 1 else ""
        cells = "; ".join(f"[{c[1]}{'' if shared else ' (' + c[0] + ')'}]({report_link}#{s})"
                          for s, c in claims)
        lines.append(f"| {label} | {shared or 'per run'} | {cells} |")
    return lines
