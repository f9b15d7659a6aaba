"""Design the gait: search the controller's gait and gains for the paper's bounds (beyond it).

The paper's locomotion strategy, run as the paper runs it, misses most of its own bounds on our
robot (docs/report/report.md). This searches the controller's side only, `SPACE`: the gait
frequency, stride (base step S0), lift, swing fraction, retraction, a landing segment, the
gait's start phase, the yaw PID's gains (factors on each scenario's own profile: the paper has
one set for steering, one for the rest) and the turn efficiency. The robot (body, legs, contact,
the crank arm, the leg damping) is not a dimension: a `Dimension` refuses every name that is not
a designable ControllerConfig field, and every run of a design goes through a robustness.Variant
whose only sim parameter is the leg model.

A `DesignProblem` is one gait family (`trot` or `pace`: which legs swing together) in one or
more leg models. A design (a dict of SPACE's values) is run in each of its bounded runs (`RUNS`,
the family's scenarios of the paper's Figs. 27 and 32-35: open loop, straight, steering, square,
circle) from each search start (`SEARCH_YAW0_MRAD`), through the core loop (robustness.Job:
stopped where a run tips over), and scored by its worst margin:

    margin = 1 - |figure| / limit           within the bound (1 at zero, 0 on it)
    margin = -ln(|figure| / limit)          past it (-1.1 at three times the bound)

so that a figure far past its bound still tells a better design from a worse one; clipped below
at FLOOR_MARGIN (a figure 400 times its bound); a run that tips over scores between
TIPPED_MARGIN (at t = 0) and FLOOR_MARGIN (at its end), one that fails TIPPED_MARGIN. The
worst also takes, as margins of the same form on a floor, the straight runs' speed against
MIN_SPEED_RATIO of the paper's nominal speed (a slower robot deviates less in the same time,
which is no design) and, in a problem with `min_clearance_m`, every run's swing clearance
against it (judge.gait_figures: the median over swings of a sole's highest point).

`search` runs Optuna's CMA-ES sampler a generation (its population) at a time, each
generation's runs at once on a robustness executor (`--scheduler` puts them on Dask), resumable
from an Optuna storage (a SQLite file); `judge` runs the chosen design and the paper's gait
from starts the search never saw (`JUDGE_YAW0_MRAD`, `JUDGE_PHASE_OFFSETS`) and on the
sensitivity study's neighbouring robots. `pliobot-study design` is the command; it writes the
study to OUT/design-FAMILY[-unconstrained].md and .json and, with `--write-scenarios`, the
designed gait as named scenarios, NAME-designed.yaml in config/scenarios/ for each scenario NAME
it was designed from (straight-trot-designed, straight-designed for the pace, ...).
"""

from __future__ import annotations

import dataclasses
import math
import statistics
import time
from collections.abc import Callable, Sequence
from pathlib import Path

import yaml

from pliobot_control import trajectory
from pliobot_control.controller import ControllerConfig
from pliobot_control.lab.core_loop import simulator
from pliobot_control.lab.judge import BOUNDS, Bound
from pliobot_control.lab.robustness import (
    PERTURBATIONS_MRAD,
    Job,
    Run,
    Variant,
    job_scenario,
    run_jobs,
)
from pliobot_control.lab.sensitivity import robot_variants
from pliobot_control.scenario import load_scenario, resolve
from pliobot_sim.config import LEG_COMPLIANCE
from pliobot_sim.model import pace

RUNS = ("open", "straight", "steering", "square", "circle")
"""The paper's bounded runs, by kind (Figs. 27, 32, 33, 34, 35)."""

FAMILIES = {
    "trot": {
        "open": "open-trot-quintic",
        "straight": "straight-trot",
        "steering": "steering-trot",
        "square": "square-trot",
        "circle": "circle-trot",
    },
    "pace": {
        "open": "open-pace-quintic",
        "straight": "straight",
        "steering": "steering",
        "square": "square",
        "circle": "circle",
    },
}
"""Each gait family's scenario for each bounded run: the paper's runs, in the paper's gait for
pace and in trot (docs/decisions.md#trot-alongside-pace). A design changes their controller."""

FAMILY_PATHS = {"trot": ("path-straight", "path-square", "path-circle"), "pace": ()}
"""The path-following runs (position feedback, beyond the paper) in each family's gait: a design
is not searched on them, but written for them too, so that the report re-measures them."""

DESIGN_BOUNDS = {
    "open": BOUNDS["open-trot"],
    "straight": BOUNDS["straight"],
    "steering": BOUNDS["steering"],
    "square": BOUNDS["square"],
    "circle": BOUNDS["circle"],
}
"""The bound each run is designed to, the paper's (judge.BOUNDS): Fig. 27's open-loop yaw bound is
stated for trot, and the design holds pace to it too."""

FLOOR_MARGIN = -6.0
"""The lowest margin a run that finished scores: a figure e^6 ~ 400 times its bound or worse."""
TIPPED_MARGIN = -10.0
"""A run that tips over at t = 0 (or fails) scores this; one that tips at its end FLOOR_MARGIN."""
MIN_SPEED_RATIO = 0.5
"""The straight runs walk at least this share of the paper's nominal speed S0 / ((1 - sigma) T)
(8 cm/s at S0 = 1 mm, f = 40 Hz, sigma = 1/2)."""
CLEARANCE_M = 0.5e-3
"""The clearance family's floor on the soles' swing clearance (the paper lifts 1 mm)."""

OPEN_LOOP_UNUSED = ("base_step_m",)
"""Design fields an open-loop run has no use of (its steps are the mission's): not set there."""

SEARCH_YAW0_MRAD = (2.0, -2.0)
"""The search's starts: start yaws that are not among the judging's (JUDGE_YAW0_MRAD)."""
JUDGE_YAW0_MRAD = PERTURBATIONS_MRAD
"""The judging's start yaws: the report's seven (robustness.PERTURBATIONS_MRAD)."""
JUDGE_PHASE_OFFSETS = (0.05, -0.05, 0.25, -0.25, 0.5)
"""The judging's other starts of the gait: the design's start phase moved by these (of a cycle;
1/2 starts the other pair first), each from the start yaw 0."""


@dataclasses.dataclass(frozen=True)
class Dimension:
    """One axis of the design space: a ControllerConfig field, its range and scale. A `factor`
    axis multiplies each scenario's own value (the gains, which the paper sets per run)."""

    field: str
    low: float
    high: float
    log: bool = False
    factor: bool = False
    note: str = ""

    def __post_init__(self):
        if self.field not in DESIGNABLE:
            raise ValueError(
                f"design dimension {self.field!r} is not a gait or controller parameter a "
                f"design may change ({', '.join(DESIGNABLE)}): the robot (body, legs, contact, "
                "crank arm, leg damping) is not designed"
            )
        if not (math.isfinite(self.low) and math.isfinite(self.high) and self.low < self.high):
            raise ValueError(f"design dimension {self.field}: range [{self.low}, {self.high}]")
        if self.log and self.low <= 0.0:
            raise ValueError(f"design dimension {self.field}: a log range must be > 0")

    @property
    def name(self) -> str:
        return f"{self.field}_factor" if self.factor else self.field


FIXED_CONTROLLER_FIELDS = (
    "gait",
    "trajectory",
    "max_step_m",
    "rate_limit_m_per_s",
    "stroke_fraction",
)
"""ControllerConfig fields no design changes: the family (gait), the paper's trajectory blend
(quintic in closed loop), the step limit Smax (the open-loop runs' 2 mm), and the limits that
stand for the plant (the drives' rate, the stroke left by the series compliance)."""
DESIGNABLE = tuple(
    f.name for f in dataclasses.fields(ControllerConfig) if f.name not in FIXED_CONTROLLER_FIELDS
)

SPACE = (
    Dimension("frequency_hz", 20.0, 60.0, note="the paper's 40 Hz"),
    Dimension("base_step_m", 0.5e-3, 1.5e-3, note="the stride S0; the paper's 1 mm"),
    Dimension("lift_m", 0.2e-3, 1.5e-3, note="the paper's 1 mm"),
    Dimension("swing_fraction", 0.2, 0.6, note="the paper's 1/2; below it stances overlap"),
    Dimension("retraction_ratio", 0.0, 0.4, note="the paper's 0.275"),
    Dimension("landing_fraction", 0.0, 0.45, note="the paper has none (0)"),
    Dimension("landing_height_ratio", 0.05, 0.5, note="where the landing starts, of h"),
    Dimension("start_phase", 0.0, 0.99, note="the paper's 0"),
    Dimension("kp_m_per_deg", 0.25, 4.0, log=True, factor=True, note="on the run's Kp"),
    Dimension("ki_m_per_deg_s", 0.25, 4.0, log=True, factor=True, note="on the run's Ki"),
    Dimension("kd_m_s_per_deg", 0.1, 100.0, log=True, factor=True, note="on the run's Kd"),
    Dimension("turn_efficiency", 0.3, 1.0, note="eta; the paper's 1"),
)
"""The design space; every other controller parameter stays as the scenario has it."""


def with_ranges(space: Sequence[Dimension], ranges: dict) -> tuple[Dimension, ...]:
    """`space` with some dimensions' ranges replaced, {name: (low, high)}: a name that is no
    dimension, or a range a non-factor field's declared range (ControllerConfig) does not hold,
    refused with a ValueError naming it."""
    names = {d.name: d for d in space}
    unknown = sorted(set(ranges) - set(names))
    if unknown:
        raise ValueError(f"--range {', '.join(unknown)}: not a dimension ({', '.join(names)})")
    out = []
    for d in space:
        if d.name not in ranges:
            out.append(d)
            continue
        low, high = (float(v) for v in ranges[d.name])
        changed = dataclasses.replace(d, low=low, high=high)
        if not d.factor:
            for value in (low, high):
                try:
                    ControllerConfig.from_config(**{d.field: value})
                except ValueError as error:
                    raise ValueError(f"--range {d.name}={low:g},{high:g}: {error}") from None
        out.append(changed)
    return tuple(out)


def space_attrs(space: Sequence[Dimension]) -> list:
    """A space as its storage records it: [name, low, high, log] per dimension."""
    return [[d.name, d.low, d.high, d.log] for d in space]


def paper_values(family: str, space: Sequence[Dimension] = SPACE) -> dict[str, float]:
    """The paper's gait as a design: the family's straight run's values, factors 1."""
    config = load_scenario(FAMILIES[family]["straight"]).controller_config()
    return {d.name: 1.0 if d.factor else float(getattr(config, d.field)) for d in space}


@dataclasses.dataclass(frozen=True)
class Score:
    """A design's worst margin, and each run's (kind, leg model, start label) -> margin."""

    worst: float
    margins: dict
    clearance_mm: float | None
    speed_cm_per_s: float | None

    @property
    def worst_run(self) -> str:
        return min(self.margins, key=self.margins.get) if self.margins else ""


@dataclasses.dataclass(frozen=True)
class Start:
    """A start of a run: the start-yaw offset (mrad) and the gait's start-phase offset."""

    yaw0_mrad: float = 0.0
    phase_offset: float = 0.0

    @property
    def label(self) -> str:
        return f"yaw {self.yaw0_mrad:g} mrad" + (
            f", phase {self.phase_offset:+g}" if self.phase_offset else ""
        )


SEARCH_STARTS = tuple(Start(y) for y in SEARCH_YAW0_MRAD)
JUDGE_STARTS = tuple(Start(y) for y in JUDGE_YAW0_MRAD) + tuple(
    Start(0.0, p) for p in JUDGE_PHASE_OFFSETS
)


@dataclasses.dataclass(frozen=True)
class DesignProblem:
    """A gait family to design in some leg models, from some starts, with or without a floor on
    the swing clearance (`min_clearance_m`, 0: none)."""

    family: str = "trot"
    leg_models: tuple = ("piezo", "rigid")
    min_clearance_m: float = CLEARANCE_M
    starts: tuple = SEARCH_STARTS
    space: tuple = SPACE
    duration_s: float | None = None  # None: each scenario's own (shorter: quick checks)
    name: str | None = None  # the study's name (None: `title`'s default)

    def __post_init__(self):
        if self.family not in FAMILIES:
            raise ValueError(f"gait family {self.family!r} is not one of {', '.join(FAMILIES)}")
        for name in ("leg_models", "starts", "space"):
            object.__setattr__(self, name, tuple(getattr(self, name)))
            if not getattr(self, name):
                raise ValueError(f"design problem {name} is empty")
        if not (self.min_clearance_m >= 0.0):
            raise ValueError(f"min_clearance_m = {self.min_clearance_m!r} must be >= 0")

    @property
    def title(self) -> str:
        """design-FAMILY, then the leg models if not every one, then -unconstrained without the
        clearance floor: the study's name in its storage and its files' stem."""
        if self.name is not None:
            return self.name
        every = set(self.leg_models) == set(LEG_COMPLIANCE)
        legs = "" if every else "-" + "-".join(self.leg_models)
        return f"design-{self.family}{legs}" + ("" if self.min_clearance_m else "-unconstrained")

    def scenarios(self) -> dict[str, str]:
        return FAMILIES[self.family]

    def paper(self) -> dict[str, float]:
        return paper_values(self.family, self.space)

    def check(self, values: dict) -> dict[str, float]:
        """`values` as floats, one per dimension: a name missing, unknown or out of range, or a
        value that is not finite, refused with a ValueError naming it."""
        names = {d.name for d in self.space}
        unknown = sorted(set(values) - names)
        if unknown:
            raise ValueError(f"design values {', '.join(unknown)} are not dimensions of the space")
        out = {}
        for d in self.space:
            if d.name not in values:
                raise ValueError(f"design value {d.name} is missing")
            v = values[d.name]
            if isinstance(v, bool) or not isinstance(v, (int, float)) or not math.isfinite(v):
                raise ValueError(f"design value {d.name} = {v!r} is not a finite number")
            out[d.name] = float(v)
        return out

    def variant(
        self, leg_model: str, values: dict, start: Start, label: str, kind: str = "straight"
    ) -> Variant:
        """The robustness Variant that runs `values` in `leg_model` from `start` in the run
        `kind`: the leg model its only sim parameter, the design its controller (but for what
        the run has no use of: OPEN_LOOP_UNUSED in open loop)."""
        values = self.check(values)
        unused = OPEN_LOOP_UNUSED if kind == "open" else ()
        scale = tuple((d.field, values[d.name]) for d in self.space if d.factor)
        set_ = {
            d.field: values[d.name] for d in self.space if not d.factor and d.field not in unused
        }
        if "start_phase" in set_:
            set_["start_phase"] = (set_["start_phase"] + start.phase_offset) % 1.0
        elif start.phase_offset:
            set_["start_phase"] = start.phase_offset % 1.0
        return Variant(
            f"{leg_model} {label}",
            (("sim.leg_compliance", leg_model),),
            controller_scale=scale,
            controller_values=tuple(set_.items()),
        ).check()

    def jobs(self, values: dict, label: str = "design", starts=None, variants=None) -> list[Job]:
        """One Job per leg model (or robot `variants`, each run in its own robot with the
        design), run and start, in that nesting."""
        starts = self.starts if starts is None else tuple(starts)
        jobs = []
        robots = (
            [(leg, ()) for leg in self.leg_models]
            if variants is None
            else [(v.label, v.overrides) for v in variants]
        )
        for robot, overrides in robots:
            for kind in RUNS:
                for start in starts:
                    leg = "piezo" if variants is not None else robot
                    v = self.variant(leg, values, start, label, kind)
                    if variants is not None:
                        v = dataclasses.replace(
                            v, label=f"{robot} {label}", overrides=v.overrides + tuple(overrides)
                        ).check()
                    jobs.append(
                        Job(
                            self.scenarios()[kind],
                            start.yaw0_mrad,
                            v,
                            True,
                            False,
                            self.duration_s,
                            True,
                        )
                    )
        return jobs

    def min_speed_cm_per_s(self) -> float:
        """The floor on the straight runs' forward speed: MIN_SPEED_RATIO of the paper gait's
        nominal speed S0 / ((1 - sigma) T) on the family's straight run."""
        c = load_scenario(self.scenarios()["straight"]).controller_config()
        return MIN_SPEED_RATIO * c.base_step_m * c.frequency_hz / (1.0 - c.swing_fraction) * 100.0

    def score(self, runs: Sequence[Run], jobs: Sequence[Job]) -> Score:
        """The worst margin of a design's runs (those of `jobs`, in their order)."""
        margins = {}
        clearances, speeds = [], []
        floor = self.min_speed_cm_per_s()
        kind_of = {name: kind for kind, name in self.scenarios().items()}
        for run, job in zip(runs, jobs):
            kind = kind_of[job.scenario]
            duration = job.duration_s or load_scenario(job.scenario).duration_s
            key = f"{kind} {job.variant.label.split(' ')[0]} {job.yaw0_mrad:g}"
            m = run_margin(run, DESIGN_BOUNDS[kind], duration)
            if kind == "straight" and not _failed(run):
                speed = run.summary.get("forward_speed_cm_per_s")
                speeds.append(speed)
                m = min(m, _ratio_margin(speed, floor))
            if self.min_clearance_m and not _failed(run):
                clearance = run.summary.get("swing_clearance_mm")
                clearances.append(clearance)
                m = min(m, _ratio_margin(clearance, self.min_clearance_m * 1e3))
            margins[key] = min(m, margins.get(key, math.inf))
        return Score(
            min(margins.values()),
            margins,
            _lowest(clearances),
            _lowest(speeds),
        )


def _failed(run: Run) -> bool:
    return bool(run.error) or run.summary.get("tipped_over_at_s") is not None


def _lowest(values) -> float | None:
    finite = [v for v in values if v is not None and math.isfinite(v)]
    return min(finite) if finite else None


def bound_margin(value: float | None, limit: float) -> float:
    """The margin of |value| on the bound |value| <= limit (module docstring): 1 - |v| / limit
    within it, -ln(|v| / limit) past it, at least FLOOR_MARGIN (also for no value)."""
    if value is None or not math.isfinite(value):
        return FLOOR_MARGIN
    ratio = abs(value) / limit
    if ratio <= 1.0:
        return 1.0 - ratio
    return max(FLOOR_MARGIN, -math.log(ratio))


def _ratio_margin(value, floor: float) -> float:
    """The margin of a value that must be at least `floor`: bound_margin of floor / value."""
    if value is None or not math.isfinite(value) or value <= 0.0:
        return FLOOR_MARGIN
    return bound_margin(floor / value, 1.0)


def run_margin(run: Run, bound: Bound, duration_s: float) -> float:
    """A run's margin on its bound, finite (module docstring): a failed run TIPPED_MARGIN, a
    tipped one from TIPPED_MARGIN at t = 0 to FLOOR_MARGIN at its end, else `bound_margin`."""
    if run.error:
        return TIPPED_MARGIN
    tip = run.summary.get("tipped_over_at_s")
    if tip is not None:
        return TIPPED_MARGIN + (FLOOR_MARGIN - TIPPED_MARGIN) * min(tip / duration_s, 1.0)
    return bound_margin(run.summary.get(bound.key), bound.limit)


# ------------------------------------------------------------------------------------------
# The search


def _optuna():
    try:
        import optuna
    except ImportError:  # pragma: no cover - the design extra installs it
        raise RuntimeError("pliobot-study design needs Optuna: pip install .[design]") from None
    return optuna


POPULATION = 10
"""CMA-ES's population per generation (Optuna's default for 12 dimensions is 11)."""


@dataclasses.dataclass
class Cost:
    core_runs: int = 0
    cached_runs: int = 0
    wall_s: float = 0.0
    generations: int = 0


def open_study(problem: DesignProblem, storage: str, seed: int = 0):
    """The Optuna study of `problem` in `storage` (an RDB URL: sqlite:///FILE), created or
    loaded; CMA-ES over SPACE, the paper's gait enqueued as its first trial."""
    optuna = _optuna()
    optuna.logging.set_verbosity(optuna.logging.WARNING)
    sampler = optuna.samplers.CmaEsSampler(seed=seed, popsize=POPULATION)
    study = optuna.create_study(
        study_name=problem.title,
        storage=storage,
        sampler=sampler,
        direction="maximize",
        load_if_exists=True,
    )
    attrs = _problem_attrs(problem)
    if not study.trials:
        study.set_user_attr("problem", attrs)
        study.enqueue_trial(problem.paper(), user_attrs={"paper": True})
    elif {"space": space_attrs(SPACE), **study.user_attrs.get("problem", {})} != attrs:
        raise ValueError(
            f"the study {problem.title!r} in {storage} was searched for another problem "
            f"({study.user_attrs.get('problem')}): give another --storage"
        )
    for trial in study.trials:  # a run killed mid-generation left these: not to be told again
        if trial.state == optuna.trial.TrialState.RUNNING:
            study.tell(trial.number, state=optuna.trial.TrialState.FAIL)
    return study


def _problem_attrs(problem: DesignProblem) -> dict:
    return {
        "family": problem.family,
        "leg_models": list(problem.leg_models),
        "min_clearance_m": problem.min_clearance_m,
        "starts": [s.label for s in problem.starts],
        "duration_s": problem.duration_s,
        "space": space_attrs(problem.space),
    }


def _suggest(trial, space: Sequence[Dimension]) -> dict[str, float]:
    return {d.name: trial.suggest_float(d.name, d.low, d.high, log=d.log) for d in space}


def search(
    problem: DesignProblem,
    study,
    trials: int,
    executor,
    cache=None,
    report: Callable[[str], None] = print,
) -> Cost:
    """Run `study` (open_study) until it holds `trials` finished trials, a generation at a time
    on `executor`; `report` gets one line per generation. Returns what this call cost."""
    optuna = _optuna()
    cost = Cost()
    while True:
        done = [t for t in study.trials if t.state == optuna.trial.TrialState.COMPLETE]
        if len(done) >= trials:
            return cost
        batch = [study.ask() for _ in range(min(POPULATION, trials - len(done)))]
        designs = [_suggest(trial, problem.space) for trial in batch]
        jobs = [problem.jobs(d, f"trial {t.number}") for t, d in zip(batch, designs)]
        start = time.monotonic()
        outcomes: list = []
        runs = run_jobs(
            [j for js in jobs for j in js], executor=executor, cache=cache, outcomes=outcomes
        )
        wall = time.monotonic() - start
        cost.generations += 1
        cost.core_runs += sum(not o.cached for o in outcomes)
        cost.cached_runs += sum(o.cached for o in outcomes)
        cost.wall_s += wall
        k = 0
        scores = []
        for trial, these in zip(batch, jobs):
            score = problem.score(runs[k : k + len(these)], these)
            k += len(these)
            scores.append(score)
            trial.set_user_attr("margins", score.margins)
            trial.set_user_attr("worst_run", score.worst_run)
            trial.set_user_attr("clearance_mm", score.clearance_mm)
            trial.set_user_attr("speed_cm_per_s", score.speed_cm_per_s)
            trial.set_user_attr("wall_s", wall / len(batch))
            trial.set_user_attr("core_runs", len(these))
            study.tell(trial, score.worst)
        best = study.best_trial
        generation_best = max(scores, key=lambda s: s.worst)
        report(
            f"[{problem.title}] generation of trials {batch[0].number}-{batch[-1].number}: best "
            f"here {generation_best.worst:+.3f} ({generation_best.worst_run}); best so far "
            f"{best.value:+.3f} (trial {best.number}); {len(outcomes)} runs in {wall:.0f} s"
        )


def best_design(study) -> tuple[dict[str, float], float, int]:
    """The study's best trial: (its values, its worst margin, its number)."""
    best = study.best_trial
    return dict(best.params), float(best.value), best.number


def study_cost(study) -> tuple[int, float]:
    """(core runs, worker wall seconds) over every finished trial of the study."""
    optuna = _optuna()
    done = [t for t in study.trials if t.state == optuna.trial.TrialState.COMPLETE]
    return (
        sum(int(t.user_attrs.get("core_runs", 0)) for t in done),
        sum(float(t.user_attrs.get("wall_s", 0.0)) for t in done),
    )


# ------------------------------------------------------------------------------------------
# Judging on what the search did not see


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
    values = [
        abs(r.summary[bound.key])
        for r in runs
        if not _failed(r)
        and r.summary.get(bound.key) is not None
        and math.isfinite(r.summary[bound.key])
    ]
    tipped = sum(r.summary.get("tipped_over_at_s") is not None for r in runs)
    met = sum(bound.met_by(r.summary) for r in runs)
    if not values:
        return f"tips ({tipped} of {len(runs)})" if tipped else f"n/a (0/{len(runs)})"
    values.sort()
    median = statistics.median(values)
    text = f"{values[0]:.3g} / {median:.3g} / {values[-1]:.3g} ({met}/{len(runs)})"
    return text + (f", {tipped} tip" if tipped else "")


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
                    and not _failed(r)
                    and r.summary.get(key) is not None
                )
                cells.append(f"{values[len(values) // 2]:.{digits}g}" if values else "tips")
            lines.append(f"| {label} | {leg} | " + " | ".join(cells) + " |")
    return lines


def is_shuffle(judgement: Judgement, problem: DesignProblem) -> bool:
    """Whether a design meets its bounds by dragging its feet: its straight runs' median swing
    clearance below CLEARANCE_M in some leg model."""
    for r, job in zip(judgement.runs, judgement.jobs):
        if job.scenario == problem.scenarios()["straight"] and not _failed(r):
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


# ------------------------------------------------------------------------------------------
# The designed gait as scenarios


DESIGNED_SUFFIX = "-designed"
"""A designed gait's scenario is named after the scenario it was designed from:
`<scenario>-designed` (the report judges it by that scenario's rows), with `-unconstrained` for
a design searched without the clearance floor."""


def scenario_name(base: str, constrained: bool = True) -> str:
    """The designed gait's scenario for the run of scenario `base`: 'straight-trot' ->
    'straight-trot-designed', 'straight' (pace) -> 'straight-designed'."""
    return base + DESIGNED_SUFFIX + ("" if constrained else "-unconstrained")


def designed_suite(constrained: bool = True) -> tuple[str, ...]:
    """Every designed gait's scenario, family by family, run by run."""
    return tuple(
        scenario_name(base, constrained)
        for family in FAMILIES
        for base in (*FAMILIES[family].values(), *FAMILY_PATHS[family])
    )


def designed_scenarios(problem: DesignProblem, values: dict, provenance: str) -> dict[str, dict]:
    """The designed gait as scenario documents, one per run and path run (FAMILY_PATHS): the
    family's scenario with the design's controller values (the gains as the scenario's own times
    the design's factors)."""
    values = problem.check(values)
    out = {}
    bases = {**problem.scenarios(), **{base: base for base in FAMILY_PATHS[problem.family]}}
    for kind, base in bases.items():
        document = yaml.safe_load(resolve(base).read_text(encoding="utf-8"))
        config = load_scenario(base).controller_config()
        controller = dict(document.get("controller") or {})
        for d in problem.space:
            if kind == "open" and d.field in OPEN_LOOP_UNUSED:
                continue
            value = values[d.name]
            if d.factor:
                value = getattr(config, d.field) * value
            controller[d.field] = float(value)
        document["controller"] = controller
        document["description"] = (
            f"Beyond the paper: the run of {base} in the {problem.family} gait and gains that "
            f"`pliobot-study design` found ({provenance}; docs/studies/{problem.title}.md)"
        )
        out[scenario_name(base, bool(problem.min_clearance_m))] = document
    return out


def write_scenarios(documents: dict[str, dict], folder: Path) -> list[Path]:
    """Write scenario documents as folder/NAME.yaml; returns the paths."""
    paths = []
    for name, document in documents.items():
        path = folder / f"{name}.yaml"
        path.write_text(
            yaml.safe_dump(document, sort_keys=False, width=100, default_flow_style=None),
            encoding="utf-8",
        )
        paths.append(path)
    return paths
