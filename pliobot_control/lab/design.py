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

The search is lab.design_search (Optuna's CMA-ES a generation at a time on the study
executor, resumable from its storage), the judging from starts the search never saw
(JUDGE_STARTS: JUDGE_YAW0_MRAD and JUDGE_PHASE_OFFSETS) and on the sensitivity study's
neighbouring robots lab.design_judge, and `pliobot-study design` (lab.design_cli) the command:
it writes the study to OUT/TITLE.md and .json and, with `--write-scenarios`, the designed gait
as named scenarios (`designed_scenarios`), NAME-designed.yaml in config/scenarios/ for each
scenario NAME it was designed from (straight-trot-designed, straight-designed for the pace, ...).
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Sequence
from pathlib import Path

import yaml

from pliobot_control.controller import ControllerConfig
from pliobot_control.lab.judge import BOUNDS, Bound
from pliobot_control.lab.robustness import (
    PERTURBATIONS_MRAD,
    Job,
    Run,
    Variant,
)
from pliobot_control.scenario import load_scenario, resolve
from pliobot_sim.config import LEG_COMPLIANCE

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
            if kind == "straight" and not failed(run):
                speed = run.summary.get("forward_speed_cm_per_s")
                speeds.append(speed)
                m = min(m, _ratio_margin(speed, floor))
            if self.min_clearance_m and not failed(run):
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


def failed(run: Run) -> bool:
    """Whether a run failed or tipped over: it has no figures of a walking robot."""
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
