"""The report's table rows: per scenario, a figure of `judge.summarize`, the paper's, and per
leg model our figure and its verdict.

    for row in rows_for("straight-trot"):
        row.line({"piezo": (summary, spread), "rigid": (summary, spread)})
        # "| max lateral deviation | 0.4 cm (Fig. 32) | 0.211 cm, exact | meets | ... |"
    results_table(all_metrics, spreads, "report.md")   # one row per stated result

A figure comes with its spread over the perturbed starts (pliobot_control.lab.study_figures.Spread)
when the report has one: an exactly reproducible figure (a periodic run) is one number, marked
'exact'; a chaotic one is min / median / max over the starts, marked 'chaotic', its verdict
counted over them. Bounds come from `pliobot_control.lab.judge.BOUNDS`; the other paper figures
are the paper's own (compared in kind). A scenario `<paper name><suffix>` (VARIANT_SUFFIXES) is
judged by the paper scenario's rows.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass

from pliobot_control.lab.judge import BOUNDS, TIPPED_TILT_DEG
from pliobot_control.lab.study_figures import Spread

VARIANT_SUFFIXES = ("-trot", "-pace-overlap")
DESIGNED_SUFFIX = "-designed"
"""A designed gait's run, `<scenario>-designed` (pliobot_control.lab.design.scenario_name), is
judged by the rows of the scenario it was designed from."""


def designed_from(stem: str) -> str:
    """The scenario a designed gait's run was designed from: 'straight-trot-designed' ->
    'straight-trot'; any other stem is its own."""
    return stem[: -len(DESIGNED_SUFFIX)] if stem.endswith(DESIGNED_SUFFIX) else stem


def paper_family(stem: str) -> str:
    """The paper scenario a run repeats: 'steering-trot-skid' -> 'steering', 'square-pace-overlap'
    -> 'square', 'straight' -> 'straight', 'circle-trot-designed' -> 'circle'."""
    stem = designed_from(stem)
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


def _tipped(summary: dict) -> bool:
    return summary.get("tipped_over_at_s") is not None


def _counted(labels: list[str], starts: int) -> str:
    """'meets (7 of 7 starts)', or 'meets in 3, misses in 4 of 7 starts'."""
    counts = {label: labels.count(label) for label in dict.fromkeys(labels)}
    if len(counts) == 1:
        return f"{labels[0]} ({len(labels)} of {starts} starts)"
    return ", ".join(f"{label} in {n}" for label, n in counts.items()) + f" of {starts} starts"


@dataclass(frozen=True)
class Row:
    """One line of the report: a figure, the paper's, and how ours is judged; `result`: one of
    the results the summary table lists; `family`: the BOUNDS family that judges it."""

    label: str
    key: str
    paper: str
    unit: str = ""
    verdict: Callable[[float | None], str] | None = None
    result: bool = False
    family: str | None = None

    def judge(self, summary: dict) -> str:
        """The verdict on one run (a bound is missed by a run that tipped over)."""
        if self.family is not None:
            return "meets" if BOUNDS[self.family].met_by(summary) else "misses"
        return self.verdict(summary.get(self.key)) if self.verdict else ""

    def cells(self, summary: dict, spread: Spread | None = None) -> tuple[str, str]:
        """(our figure, its verdict) for one leg model: the run's, or with `spread` its
        distribution over the perturbed starts when it is chaotic."""
        if spread is None or spread.exact is not False:
            if _tipped(summary) and self.family is not None:
                figure = f"tipped over at {summary['tipped_over_at_s']:.2f} s"
            else:
                figure = fmt(summary.get(self.key), self.unit)
            tag = "" if spread is None or spread.exact is None else ", exact"
            return figure + tag, self.judge(summary)
        if spread.starts and spread.tipped == spread.starts:
            return (
                f"tipped over from all {spread.starts} starts",
                "misses" if self.family is not None else "",
            )
        figure = (
            f"{fmt(spread.low)} / {fmt(spread.median)} / {fmt(spread.high, self.unit)} (chaotic)"
        )
        if spread.tipped:
            figure += f", {spread.tipped} of {spread.starts} tipped"
        if self.family is not None:
            labels = ["meets"] * spread.met + ["misses"] * (spread.starts - spread.met)
        elif self.verdict is not None:
            labels = [self.verdict(v) for v in spread.values] + ["tipped"] * spread.tipped
        else:
            return figure, ""
        return figure, _counted(labels, spread.starts)

    def line(self, legs: dict) -> str:
        """The table line: {leg model: (summary, spread or None)} in the table's column order."""
        cells = [cell for summary, spread in legs.values() for cell in self.cells(summary, spread)]
        return f"| {self.label} | {self.paper} | " + " | ".join(cells) + " |"


def _within(family: str):
    bound = BOUNDS[family]
    return lambda v: "meets" if bound.met(v) else "misses"


def _sign(expected):
    return lambda v: (
        "same direction" if v is not None and v * expected > 0 else "opposite direction"
    )


def _info(_):
    return "in kind"


def _none_left(v):
    return "meets" if v == 0 else "misses"


def _bounded(label: str, family: str, paper: str, unit: str) -> Row:
    """A row held to BOUNDS[family]; `paper` formats {limit} and {source}."""
    bound = BOUNDS[family]
    return Row(
        label,
        bound.key,
        paper.format(limit=f"{bound.limit:g}", source=bound.source),
        unit,
        _within(family),
        result=True,
        family=family,
    )


def upright_cells(summary: dict, spread: Spread | None = None) -> tuple[str, str]:
    """(whether the robot stayed on its feet, verdict) for one leg model, over the starts with
    `spread` (of max_tilt_deg)."""
    if spread is not None and spread.exact is False:
        up = spread.starts - spread.tipped
        figure = f"upright in {up} of {spread.starts} starts"
        if up:
            figure += (
                f", max tilt {fmt(spread.low)} / {fmt(spread.median)} / {fmt(spread.high, 'deg')}"
            )
        labels = ["meets"] * up + ["misses"] * spread.tipped
        return figure, _counted(labels, spread.starts)
    tipped = summary.get("tipped_over_at_s")
    tag = "" if spread is None or spread.exact is None else ", exact"
    if tipped is not None:
        return f"tipped over at {tipped:.2f} s{tag}", "misses"
    return f"upright, max tilt {summary.get('max_tilt_deg', 0.0):.1f} deg{tag}", "meets"


def upright_line(legs: dict) -> str:
    """The first line of every table: whether the robot stayed on its feet, per leg model."""
    cells = [cell for summary, spread in legs.values() for cell in upright_cells(summary, spread)]
    return f"| stays upright (tilt < {TIPPED_TILT_DEG:g} deg) | walks | " + " | ".join(cells) + " |"


# Not in the paper: a trot's diagonal stance pair turns at L^2 / (L^2 + W^2) of Eq. 39 when its
# feet slide (pliobot_sim.model.turning.skid_efficiency); pace (a same-side pair) turns by
# dynamics only.
SKID_ROW = Row(
    "rate / sliding diagonal", "skid_turning_rate_ratio", "not in the paper (trot: 1)", ""
)

# Fig. 25: what the actuators did to leg 1's foot, from the recorded actuator states.
FOOT_ROWS = (
    Row(
        "leg 1 foot stroke (x range, FK of the recorded actuators)",
        "foot_stroke_mm",
        "Fig. 25: S + 2 S1 quintic, S cycloid",
        "mm",
        _info,
    ),
    Row("stroke / commanded", "foot_stroke_ratio", "1", ""),
    Row("leg 1 foot lift (y range)", "foot_lift_mm", "Fig. 25: h = 1 mm", "mm", _info),
    Row("lift / commanded", "foot_lift_ratio", "1", ""),
)

OPEN_LOOP = ("open-pace-quintic", "open-pace-cycloid", "open-trot-quintic", "open-trot-cycloid")


def _open_loop_rows(name: str) -> list[Row]:
    yaw = (
        _bounded("max abs yaw", "open-trot", "within +-{limit} deg ({source})", "deg")
        if "trot" in name
        else Row("max abs yaw", "max_abs_yaw_deg", "quintic < cycloid (Fig. 26)", "deg")
    )
    return [
        yaw,
        Row(
            "steady yaw rate (a straight gait: 0)",
            "turning_rate_deg_per_s",
            "not stated",
            "deg/s",
            _info,
        ),
        Row(
            "yaw kick per stride (std of the cycle-to-cycle change)",
            "stride_yaw_jitter_deg",
            "not stated",
            "deg",
            _info,
        ),
        Row("forward speed", "forward_speed_cm_per_s", "not stated", "cm/s", _info),
        Row("slip ratio 1 - v/(2S/T)", "slip_ratio", "not stated", "", _info),
        Row("end offset x, y", "end_offset_cm", "Figs. 26-27 (in kind)", "cm", _info),
        *FOOT_ROWS,
    ]


def _turn_rows(paper: str, direction: float) -> list[Row]:
    return [
        Row(
            "turning rate", "turning_rate_deg_per_s", paper, "deg/s", _sign(direction), result=True
        ),
        Row("rate / Eq. 39", "turning_rate_ratio", "1 (model)", ""),
        SKID_ROW,
        Row("turning radius", "turning_radius_cm", "Eq. 43", "cm"),
        Row("radius / Eq. 43", "turning_radius_ratio", "1 (model)", ""),
    ]


def _path_rows(first: Row) -> list[Row]:
    others = [
        Row("max cross-track error", "cross_track_error_max_cm", "-", "cm"),
        Row("rms cross-track error", "cross_track_error_rms_cm", "-", "cm"),
        Row("final position error", "final_position_error_cm", "-", "cm"),
        Row("time to complete", "time_to_complete_s", "-", "s"),
    ]
    return [first] + [row for row in others if row.key != first.key]


ROWS: dict[str, list[Row]] = {
    **{name: _open_loop_rows(name) for name in OPEN_LOOP},
    "turn-left": _turn_rows("monotonic left turn (Fig. 28)", +1),
    "turn-right": _turn_rows("monotonic right turn (Fig. 28)", -1),
    "turn-in-place": [
        Row(
            "turning rate",
            "turning_rate_deg_per_s",
            "rotates in place (Figs. 29-30)",
            "deg/s",
            _sign(-1),
            result=True,
        ),
        Row("rate / Eq. 39", "turning_rate_ratio", "1 (model)", ""),
        SKID_ROW,
        Row("end offset from start", "end_offset_cm", "little translation", "cm", _info),
    ],
    "straight": [
        _bounded("max lateral deviation", "straight", "{limit} cm ({source})", "cm"),
        Row("forward speed", "forward_speed_cm_per_s", "not stated", "cm/s", _info),
    ],
    "steering": [
        _bounded(
            "worst rise time into band", "steering", "each step within {limit} s ({source})", "s"
        ),
        Row("worst settling time", "max_settling_time_s", "then held", "s"),
        Row("worst steady-state error", "max_steady_state_error_deg", "held", "deg"),
        Row("steps never settled", "unsettled_step_count", "0", "", _none_left),
    ],
    "square": [
        _bounded("worst steady-state yaw error", "square", "<= {limit} deg ({source})", "deg"),
        Row("end offset x", "end_offset_x_cm", "4.21 cm", "cm", _info),
        Row("end offset y", "end_offset_y_cm", "0.06 cm", "cm", _info),
    ],
    "circle": [
        _bounded("end offset from the start", "circle", "{limit} cm ({source})", "cm"),
        Row("end offset x", "end_offset_x_cm", "0.2 cm (Fig. 35)", "cm", _info),
        Row("end offset y", "end_offset_y_cm", "0.2 cm", "cm", _info),
        Row("rms yaw tracking error", "rms_yaw_tracking_error_deg", "not stated", "deg"),
        Row("turning radius", "turning_radius_cm", "v / omega_ref", "cm"),
    ],
    "path-straight": _path_rows(
        _bounded(
            "max cross-track error",
            "path-straight",
            "yaw-only straight line: {limit} cm ({source})",
            "cm",
        )
    ),
    "path-square": _path_rows(
        _bounded(
            "final position error",
            "path-square",
            "yaw-only square: 4.21 cm (Fig. 34); {source}: {limit} cm",
            "cm",
        )
    ),
    "path-circle": _path_rows(
        _bounded(
            "final position error",
            "path-circle",
            "yaw-only circle: 0.2/0.2 cm (Fig. 35); {source}: {limit} cm",
            "cm",
        )
    ),
}


def rows_for(stem: str) -> list[Row]:
    """The rows a scenario is judged by: its own, or its paper scenario's (a designed gait's:
    those of the scenario it was designed from)."""
    stem = designed_from(stem)
    return ROWS.get(stem) or ROWS.get(paper_family(stem), [])


def pace_pair(metrics: dict) -> tuple[float, float, str] | None:
    """Fig. 26's claim in one leg model's runs ({stem: summary}): (quintic's max |yaw|,
    cycloid's, verdict), None without both runs or if either tipped over."""
    runs = [metrics.get(f"open-pace-{k}", {}) for k in ("quintic", "cycloid")]
    pace = [run.get("max_abs_yaw_deg") for run in runs]
    if any(v is None for v in pace) or any(_tipped(run) for run in runs):
        return None
    return pace[0], pace[1], "meets" if pace[0] < pace[1] else "misses"


def _legs_of(all_metrics: dict, spreads: dict | None, stem: str, key: str | None) -> dict:
    """{leg model: (summary, spread of `key` or None)} for one scenario."""
    return {
        leg: (
            metrics.get(stem, {}),
            None if key is None else (spreads or {}).get(leg, {}).get(stem, {}).get(key),
        )
        for leg, metrics in all_metrics.items()
    }


def results_table(all_metrics: dict, spreads: dict | None, report_link: str) -> list[str]:
    """One row per stated result of the runs in `all_metrics` ({leg model: {stem: summary}},
    suite order), with `spreads` ({leg model: {stem: {key: Spread}}}) where the study has them:
    scenario (linked to its section of `report_link`), the paper's bound, and per leg model our
    figure and its verdict."""
    legs = list(all_metrics)
    head = "| scenario | result | paper | " + " | ".join(f"{leg} legs | verdict" for leg in legs)
    lines = [head + " |", "|---|---|---|" + "---|---|" * len(legs)]
    stems = list(dict.fromkeys(stem for metrics in all_metrics.values() for stem in metrics))
    for stem in stems:
        link = f"[{stem}]({report_link}#{stem})"
        failed = [leg for leg in legs if "duration_s" not in all_metrics[leg].get(stem, {})]
        if failed:
            lines.append(
                f"| {link} | run | completes | "
                + " | ".join(
                    "FAILED | misses" if leg in failed else "completed | meets" for leg in legs
                )
                + " |"
            )
        for row in rows_for(stem):
            if row.result:
                cells = [
                    cell
                    for summary, spread in _legs_of(all_metrics, spreads, stem, row.key).values()
                    for cell in row.cells(summary, spread)
                ]
                lines.append(f"| {link} | {row.label} | {row.paper} | " + " | ".join(cells) + " |")
        if stem == "open-pace-quintic":
            cells = []
            for leg in legs:
                pair = pace_pair(all_metrics[leg])
                cells += (
                    [f"quintic {pair[0]:.3g} deg, cycloid {pair[1]:.3g} deg", pair[2]]
                    if pair
                    else ["n/a (a run tipped over)", "misses"]
                )
            lines.append(
                f"| [open-pace-quintic, -cycloid]({report_link}#pace-quintic-against-"
                f"cycloid) | max abs yaw | quintic < cycloid (Fig. 26) | "
                + " | ".join(cells)
                + " |"
            )
    return lines
