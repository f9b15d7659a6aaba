"""Judging a design on what its search did not see, and the pace's landing in closed form
(lab.design; the tables of `pliobot-study design`'s study).

    starts, around = judge_jobs(problem, values, "trial 67")     # JUDGE_STARTS; neighbours()
    runs = robustness.run_jobs(starts + around, executor=executor)
    j = Judgement("trial 67", values, JUDGE_STARTS, runs[:n], starts, runs[n:], around)
    lines = figure_table(problem, [paper, j]) + neighbour_table(...) + cost_table(...)

Each table sets the paper's gait beside the designs: per run and leg model the figure over the
judging's starts (min / median / max, how many meet the bound), per neighbouring robot how many
runs meet their bound, and the gait's costs on the straight run (clearance, drag, speed,
actuator travel, peak displacement). `landing_lines` puts a pace design's lift into
pliobot_sim.model.pace: when the free side's feet land, the press of the stroke still to come,
and the largest flight-free swing fraction.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Sequence

from pliobot_control import trajectory
from pliobot_control.controller import ControllerConfig
from pliobot_control.lab.core_loop import simulator
from pliobot_control.lab.design import (
    CLEARANCE_M,
    DESIGN_BOUNDS,
    JUDGE_STARTS,
    RUNS,
    DesignProblem,
    Start,
    failed,
    run_margin,
)
from pliobot_control.lab.judge import Bound
from pliobot_control.lab.robustness import Run, Variant, job_scenario
from pliobot_control.lab.sensitivity import robot_variants
from pliobot_control.lab.study_figures import spread
from pliobot_control.scenario import load_scenario
from pliobot_sim.model import pace

NEIGHBOUR_EXCLUDED = ("default", "rigid legs")
"""The sensitivity study's robots that are no neighbours: ours, and the other leg model (which
the design is judged in anyway)."""


def neighbours() -> tuple[Variant, ...]:
    """The sensitivity study's neighbouring robots: one assumed parameter a step either way."""
    return tuple(v for v in robot_variants() if v.label not in NEIGHBOUR_EXCLUDED)


@dataclasses.dataclass(frozen=True)
class Judgement:
    """A design's runs from the judging's starts and on the neighbouring robots."""

    label: str
    values: dict
    starts: tuple  # of Start
    runs: tuple  # Run per job of `jobs`, in order
    jobs: tuple
    neighbour_runs: tuple
    neighbour_jobs: tuple


def judge_jobs(problem: DesignProblem, values: dict, label: str):
    """(start jobs, neighbour jobs) for a design: every run from JUDGE_STARTS in each leg
    model; every run from the start yaw 0 on each neighbouring robot (compliant legs)."""
    starts = problem.jobs(values, label, JUDGE_STARTS)
    around = problem.jobs(values, label, (Start(),), neighbours())
    return starts, around


def figure_table(problem: DesignProblem, judgements: Sequence[Judgement]) -> list[str]:
    """Markdown: per run and leg model, each design's figure over the judging's starts as
    min / median / max and how many starts meet the bound (a tipped run meets none)."""
    lines = [
        "| run (bound) | leg model | " + " | ".join(j.label for j in judgements) + " |",
        "|---|---|" + "---|" * len(judgements),
    ]
    for kind in RUNS:
        bound = DESIGN_BOUNDS[kind]
        for leg in problem.leg_models:
            cells = []
            for j in judgements:
                mine = [
                    r
                    for r, job in zip(j.runs, j.jobs)
                    if job.scenario == problem.scenarios()[kind]
                    and job.variant.label.startswith(leg + " ")
                ]
                cells.append(_spread_cell(mine, bound))
            lines.append(
                f"| {kind} (|{bound.key}| <= {bound.limit:g}) | {leg} | " + " | ".join(cells) + " |"
            )
    return lines


def _spread_cell(runs: Sequence[Run], bound: Bound) -> str:
    """|figure| over the runs as study_figures.spread gives it: min / median / max (met / starts),
    and how many tipped."""
    s = spread(runs, bound.key, bound.limit, abs)
    if not s.finite:
        return f"tips ({s.tipped} of {s.starts})" if s.tipped else f"n/a (0/{s.starts})"
    text = f"{s.low:.3g} / {s.median:.3g} / {s.high:.3g} ({s.met}/{s.starts})"
    return text + (f", {s.tipped} tip" if s.tipped else "")


def neighbour_table(problem: DesignProblem, judgements: Sequence[Judgement]) -> list[str]:
    """Markdown: per neighbouring robot, each design's worst margin over its runs and how many
    of them meet their bound."""
    robots = [v.label for v in neighbours()]
    lines = [
        "| robot | " + " | ".join(j.label for j in judgements) + " |",
        "|---|" + "---|" * len(judgements),
    ]
    for robot in robots:
        cells = []
        for j in judgements:
            pairs = [
                (r, job)
                for r, job in zip(j.neighbour_runs, j.neighbour_jobs)
                if job.variant.label.startswith(robot + " ")
            ]
            kind_of = {name: kind for kind, name in problem.scenarios().items()}
            met = sum(DESIGN_BOUNDS[kind_of[job.scenario]].met_by(r.summary) for r, job in pairs)
            worst = min(
                run_margin(
                    r,
                    DESIGN_BOUNDS[kind_of[job.scenario]],
                    job.duration_s or load_scenario(job.scenario).duration_s,
                )
                for r, job in pairs
            )
            cells.append(f"{met}/{len(pairs)} met, worst margin {worst:+.2f}")
        lines.append(f"| {robot} | " + " | ".join(cells) + " |")
    return lines


def cost_table(problem: DesignProblem, judgements: Sequence[Judgement]) -> list[str]:
    """Markdown: each design's gait figures on the straight runs from the judging's starts:
    clearance, drag share, speed, actuator travel and peak displacement (medians over starts)."""
    keys = (
        ("swing_clearance_mm", "swing clearance (median swing peak), mm", 3),
        ("swing_clearance_lowest_mm", "lowest swing peak, mm", 3),
        ("swing_drag_share", "share of the swing a foot drags", 3),
        ("forward_speed_cm_per_s", "forward speed, cm/s", 3),
        ("actuator_travel_mm_per_s", "actuator travel (8 drives), mm/s", 3),
        ("peak_actuator_displacement_um", "peak actuator displacement, um", 3),
    )
    lines = [
        "| straight run | leg model | " + " | ".join(j.label for j in judgements) + " |",
        "|---|---|" + "---|" * len(judgements),
    ]
    for key, label, digits in keys:
        for leg in problem.leg_models:
            cells = []
            for j in judgements:
                values = sorted(
                    r.summary[key]
                    for r, job in zip(j.runs, j.jobs)
                    if job.scenario == problem.scenarios()["straight"]
                    and job.variant.label.startswith(leg + " ")
                    and not failed(r)
                    and r.summary.get(key) is not None
                )
                cells.append(f"{values[len(values) // 2]:.{digits}g}" if values else "tips")
            lines.append(f"| {label} | {leg} | " + " | ".join(cells) + " |")
    return lines


def is_shuffle(judgement: Judgement, problem: DesignProblem) -> bool:
    """Whether a design meets its bounds by dragging its feet: its straight runs' median swing
    clearance below CLEARANCE_M in some leg model."""
    for r, job in zip(judgement.runs, judgement.jobs):
        if job.scenario == problem.scenarios()["straight"] and not failed(r):
            c = r.summary.get("swing_clearance_mm")
            if c is None or not c >= CLEARANCE_M * 1e3:
                return True
    return False


# ------------------------------------------------------------------------------------------
# The pace's landing in closed form


def unit_lift(config: ControllerConfig):
    """A design's lift over the unit swing s in [0, 1] as pliobot_sim.model.pace takes it,
    (y / h, d(y / h) / ds): the trajectory's (landing segment included) at phase s sigma."""
    sigma = config.swing_fraction

    def shape(s: float) -> tuple[float, float]:
        args = (s * sigma, 0.0)
        rest = (config.trajectory, 1.0, config.retraction_ratio, sigma)
        y = float(trajectory.foot_offset(*args, *rest, **config.landing)[1])
        dy = float(trajectory.foot_offset_derivative(*args, 1, 1.0, *rest, **config.landing)[1])
        return y, dy * sigma

    return shape


def landing_lines(problem: DesignProblem, judgements: Sequence[Judgement]) -> list[str]:
    """Markdown: for each design, the pace's free side's landing in closed form
    (pliobot_sim.model.pace, sliding stance feet) on its straight run's gait, in each leg
    model: when the free feet land, the stroke still to come, the press of the landing pair
    against the weight, and sigma*, the largest swing fraction whose press stays within the
    weight, beside the design's own swing fraction."""
    lines = [
        "| design | leg model | lands at (share of the swing) | stroke left, um | "
        "landing pair's press / weight | sigma* (its lift) | its swing fraction |",
        "|---|---|---|---|---|---|---|",
    ]
    for j in judgements:
        job = next(x for x in j.jobs if x.scenario == problem.scenarios()["straight"])
        config = job_scenario(job).controller_config()
        period = 1.0 / config.frequency_hz
        shape = unit_lift(config)
        lift = pace.SwingLift(shape, config.lift_m, config.swing_fraction * period)
        for leg in problem.leg_models:
            with simulator({"sim.leg_compliance": leg}) as sim:
                body = pace.from_simulator(sim)
            land = pace.landing(body, lift)
            press = 2.0 * pace.pressed_force_n(body, land.stroke_left_m) / body.weight_n
            sigma = pace.no_flight_swing_fraction(body, shape, config.lift_m, period)
            lines.append(
                f"| {j.label} | {leg} | {land.time_s / lift.swing_time_s:.3f} | "
                f"{land.stroke_left_m * 1e6:.3g} | {press:.3g} | {sigma:.3g} | "
                f"{config.swing_fraction:.3g} |"
            )
    return lines
