"""How much room there is around the paper's yaw gains: a sweep of Kp, Ki, Kd and S0, judged.

The paper tuned its PID (Eq. 47: Kp, Ki, Kd) and its base step S0 (Eq. 48) by hand (Section 3.3:
one set for the straight line, square and circle, one for multi-angle steering). This sweeps
them as factors on those values, each scenario's own profile (config/controller.yaml: a factor 2
on Kp doubles 1.5e-4 m/deg in `straight-trot` and 4e-5 m/deg in `steering-trot`), runs each
gain point in the bounded closed-loop scenarios from perturbed starts (robustness.Job: the core
loop, bit for bit the graph's runs, stopped where a run tips over), in either leg model
(sim.leg_compliance `piezo` or `rigid`), and judges every run against the paper's bound on its
scenario (judge.BOUNDS, by family):

    study = GainStudy(points=grid(kp=(0.5, 1, 2), ki=(0.5, 1, 2)), leg_models=("piezo",))
    runs = robustness.run_jobs(study.jobs(), executor=executor, cache=cache)
    verdicts = study.judge(runs)
    lines = markdown(study, verdicts); plot(study, verdicts, Path("out/gains.png"))

or `pliobot-study gains [--kp 0.5,1,2 ...] [--sample N --seed S] [--scheduler ADDRESS]`.

A run's margin on its bound |figure| <= limit is (limit - |figure|) / limit: 1 at a figure of
zero, 0 on the bound, negative past it; a run that tipped over, failed or has no figure (a step
that never rose) has margin -inf. A gain point's margin on a scenario is its worst over the
starts; its margin is its worst over the scenarios, and it meets every bound when that is >= 0.
Points come from `grid` (every combination of factor lists), `axes` (each factor's values
alone, the others at the paper's: a cross through it) or `sample` (seeded, log-uniform within
SAMPLE_RANGES), always with the paper's point (every factor 1) among them.
"""

from __future__ import annotations

import dataclasses
import itertools
import math
from collections.abc import Sequence
from pathlib import Path

import numpy as np

from pliobot_control.lab.judge import BOUNDS, Bound
from pliobot_control.lab.robustness import Job, Run, Variant
from pliobot_control.lab.study_figures import tipped
from pliobot_control.scenario import load_scenario

FACTORS = {
    "kp": "kp_m_per_deg",
    "ki": "ki_m_per_deg_s",
    "kd": "kd_m_s_per_deg",
    "base_step": "base_step_m",
}
"""The swept values: short name -> the ControllerConfig field the factor multiplies."""

LABELS = {"kp": "Kp", "ki": "Ki", "kd": "Kd", "base_step": "S0"}

SAMPLE_RANGES = {"kp": (0.25, 4.0), "ki": (0.25, 4.0), "kd": (0.1, 1000.0), "base_step": (0.5, 1.5)}
"""The sampler's factor ranges (log-uniform): Kp and Ki a factor 4 either way; Kd up to 1000x,
since the paper's Kd (1e-10 m s/deg) adds below a micrometre of step at the yaw rates a gait
reaches; S0 by half either way (1.5 mm of the 2 mm step limit Smax leaves the PID 0.5 mm)."""

DEFAULT_SCENARIOS = ("straight-trot", "steering-trot", "square-trot")
"""The paper's bounded closed-loop runs (Figs. 32-34) in trot, the gait in which our robot
meets most of them at the paper's gains (docs/decisions.md#trot-alongside-pace)."""

DEFAULT_YAW0_MRAD = (0.0, 3.0, -3.0)
"""Perturbed starts, as the sensitivity study's: a bound met by luck shows as 1 of 3."""


@dataclasses.dataclass(frozen=True)
class GainPoint:
    """Factors on the scenario's own Kp, Ki, Kd and S0 (1: the paper's value)."""

    kp: float = 1.0
    ki: float = 1.0
    kd: float = 1.0
    base_step: float = 1.0

    def __post_init__(self):
        for name in FACTORS:
            value = getattr(self, name)
            if (
                isinstance(value, bool)
                or not isinstance(value, (int, float))
                or not math.isfinite(value)
                or value < 0.0
            ):
                raise ValueError(f"gain factor {name} = {value!r} must be a finite number >= 0")

    @property
    def label(self) -> str:
        return " ".join(f"{LABELS[name]} x{getattr(self, name):.3g}" for name in FACTORS)

    @property
    def paper(self) -> bool:
        return all(getattr(self, name) == 1.0 for name in FACTORS)

    def scale(self) -> tuple:
        """Variant.controller_scale for this point."""
        return tuple((FACTORS[name], float(getattr(self, name))) for name in FACTORS)


PAPER = GainPoint()


def _with_paper(points: Sequence[GainPoint]) -> list[GainPoint]:
    """The paper's point first, then `points` without repeats."""
    return [PAPER] + [p for p in dict.fromkeys(points) if p != PAPER]


def grid(
    kp: Sequence[float] = (1.0,),
    ki: Sequence[float] = (1.0,),
    kd: Sequence[float] = (1.0,),
    base_step: Sequence[float] = (1.0,),
) -> list[GainPoint]:
    """Every combination of the factor lists, the paper's point first (added if missing)."""
    return _with_paper([GainPoint(*values) for values in itertools.product(kp, ki, kd, base_step)])


def axes(
    kp: Sequence[float] = (),
    ki: Sequence[float] = (),
    kd: Sequence[float] = (),
    base_step: Sequence[float] = (),
) -> list[GainPoint]:
    """The paper's point, then each factor's values alone, the others at 1: a cross through the
    paper's gains, one factor at a time (len(kp) + len(ki) + len(kd) + len(base_step) + 1
    points, against the grid's product)."""
    lists = {"kp": kp, "ki": ki, "kd": kd, "base_step": base_step}
    return _with_paper(
        [GainPoint(**{name: float(v)}) for name, values in lists.items() for v in values]
    )


def sample(n: int, seed: int = 0, ranges: dict | None = None) -> list[GainPoint]:
    """`n` points drawn log-uniformly within `ranges` (default SAMPLE_RANGES; a factor whose
    range is one value stays there) by numpy's seeded generator, after the paper's point."""
    if not isinstance(n, int) or n < 0:
        raise ValueError(f"sample size n = {n!r} must be an integer >= 0")
    ranges = {**SAMPLE_RANGES, **(ranges or {})}
    for name, (low, high) in ranges.items():
        if name not in FACTORS:
            raise ValueError(f"sample range {name!r} is not one of {', '.join(FACTORS)}")
        if not 0.0 < low <= high:
            raise ValueError(f"sample range {name} = ({low!r}, {high!r}) must have 0 < low <= high")
    rng = np.random.default_rng(seed)
    logs = {
        name: rng.uniform(math.log(low), math.log(high), n)
        for name, (low, high) in ((k, ranges[k]) for k in FACTORS)
    }
    return _with_paper(
        [GainPoint(**{name: float(math.exp(logs[name][i])) for name in FACTORS}) for i in range(n)]
    )


def bound_of(scenario: str) -> Bound:
    """The bound a scenario is judged by: judge.BOUNDS of its family (the longest family name
    its name starts with)."""
    families = sorted((f for f in BOUNDS if scenario.startswith(f)), key=len, reverse=True)
    if not families:
        raise ValueError(
            f"scenario {scenario!r} has no bound (judge.BOUNDS families: {', '.join(BOUNDS)})"
        )
    return BOUNDS[families[0]]


def margin(run: Run, bound: Bound) -> float:
    """(limit - |figure|) / limit; -inf for a run that tipped over, failed or has no figure."""
    value = run.summary.get(bound.key)
    if tipped(run) or value is None or not math.isfinite(value):
        return -math.inf
    return (bound.limit - abs(value)) / bound.limit


@dataclasses.dataclass(frozen=True)
class ScenarioVerdict:
    scenario: str
    bound: Bound
    values: tuple  # |figure| per start (None: tipped, failed or undefined)
    margins: tuple  # per start
    errors: tuple  # per start: the run's error, if it failed

    @property
    def worst_margin(self) -> float:
        return min(self.margins) if self.margins else -math.inf

    @property
    def met(self) -> int:
        return sum(m >= 0.0 for m in self.margins)

    @property
    def worst_value(self) -> float | None:
        """The largest |figure| over the starts; None if any start has none."""
        return None if any(v is None for v in self.values) or not self.values else max(self.values)


@dataclasses.dataclass(frozen=True)
class Verdict:
    """One gain point in one leg model, over the scenarios and starts."""

    leg_model: str
    point: GainPoint
    scenarios: tuple  # ScenarioVerdict per scenario

    @property
    def worst_margin(self) -> float:
        return min(s.worst_margin for s in self.scenarios)

    @property
    def meets_every_bound(self) -> bool:
        return self.worst_margin >= 0.0


@dataclasses.dataclass(frozen=True)
class GainStudy:
    """A gain sweep: points x leg models x scenarios x starts, one core run each."""

    points: tuple = (PAPER,)
    scenarios: tuple = DEFAULT_SCENARIOS
    yaw0_mrad: tuple = DEFAULT_YAW0_MRAD
    leg_models: tuple = ("piezo",)
    duration_s: float | None = None  # None: each scenario's own (shorter: quick checks)

    def __post_init__(self):
        object.__setattr__(self, "points", tuple(_with_paper(self.points)))
        for name in ("scenarios", "yaw0_mrad", "leg_models"):
            object.__setattr__(self, name, tuple(getattr(self, name)))
            if not getattr(self, name):
                raise ValueError(f"gain study {name} is empty")
        for name in self.scenarios:
            bound_of(name)
            scenario = load_scenario(name)
            if scenario.mission.mode == "open_loop":
                raise ValueError(f"scenario {name!r} is open loop: no gain acts on it")
            if self.duration_s is not None:
                scenario = dataclasses.replace(scenario, duration_s=self.duration_s)
            config = scenario.controller_config()
            for point in self.points:  # refuse a value out of its range before any run
                try:
                    dataclasses.replace(
                        config,
                        **{
                            FACTORS[k]: getattr(config, FACTORS[k]) * getattr(point, k)
                            for k in FACTORS
                        },
                    )
                except ValueError as error:
                    raise ValueError(f"gain point {point.label} in {name}: {error}") from None

    def variant(self, leg_model: str, point: GainPoint) -> Variant:
        return Variant(
            f"{leg_model} {point.label}",
            (("sim.leg_compliance", leg_model),),
            controller_scale=point.scale(),
        )

    def jobs(self) -> list[Job]:
        """One Job per leg model, point, scenario and start, in that nesting."""
        return [
            Job(name, float(yaw0), self.variant(leg, point).check(), True, False, self.duration_s)
            for leg in self.leg_models
            for point in self.points
            for name in self.scenarios
            for yaw0 in self.yaw0_mrad
        ]

    @property
    def size(self) -> str:
        return (
            f"{len(self.points)} gain points x {len(self.leg_models)} leg model(s) x "
            f"{len(self.scenarios)} scenarios x {len(self.yaw0_mrad)} starts = "
            f"{len(self.points) * len(self.leg_models) * len(self.scenarios) * len(self.yaw0_mrad)}"
            " core runs"
        )

    def judge(self, runs: Sequence[Run]) -> list[Verdict]:
        """The runs of `jobs()` (in its order) as one Verdict per leg model and point."""
        runs = list(runs)
        per_point = len(self.scenarios) * len(self.yaw0_mrad)
        if len(runs) != per_point * len(self.points) * len(self.leg_models):
            raise ValueError(f"{len(runs)} runs for a study of {self.size}")
        verdicts = []
        k = 0
        for leg in self.leg_models:
            for point in self.points:
                rows = []
                for name in self.scenarios:
                    bound = bound_of(name)
                    mine = runs[k : k + len(self.yaw0_mrad)]
                    k += len(self.yaw0_mrad)
                    margins = tuple(margin(r, bound) for r in mine)
                    values = tuple(
                        None if math.isinf(m) else abs(r.summary[bound.key])
                        for r, m in zip(mine, margins)
                    )
                    rows.append(
                        ScenarioVerdict(name, bound, values, margins, tuple(r.error for r in mine))
                    )
                verdicts.append(Verdict(leg, point, tuple(rows)))
        return verdicts


def _fmt(value: float | None) -> str:
    return "n/a" if value is None else f"{value:.3g}"


def _margin(value: float) -> str:
    return "tipped/none" if math.isinf(value) else f"{value * 100:+.0f} %"


def markdown(study: GainStudy, verdicts: Sequence[Verdict]) -> list[str]:
    """Per leg model: how many points meet every bound, then one row per point, best margin
    first (the paper's point marked): each scenario's worst |figure| over the starts and how many
    starts meet its bound, the point's worst margin."""
    lines = []
    for leg in study.leg_models:
        mine = [v for v in verdicts if v.leg_model == leg]
        meeting = [v for v in mine if v.meets_every_bound]
        paper = next(v for v in mine if v.point.paper)
        binding = {}
        for v in mine:
            worst = min(v.scenarios, key=lambda s: s.worst_margin)
            binding[worst.scenario] = binding.get(worst.scenario, 0) + 1
        limits = "; ".join(
            f"{name}'s {bound_of(name).key} <= {bound_of(name).limit:g} for {count}"
            for name, count in sorted(binding.items(), key=lambda kv: -kv[1])
        )
        best = max(mine, key=lambda v: v.worst_margin)
        lines += [
            f"### {leg} legs",
            "",
            f"{len(meeting)} of {len(mine)} gain points meet every bound from every start; "
            f"the paper's gains: worst margin {_margin(paper.worst_margin)}"
            + (" (meets every bound)" if paper.meets_every_bound else "")
            + f"; the best point, {best.point.label}: {_margin(best.worst_margin)}. "
            f"The bound with the worst margin (points): {limits}.",
            "",
        ]
        head = ["Kp x", "Ki x", "Kd x", "S0 x"]
        head += [f"{s.scenario} {s.bound.key} <= {s.bound.limit:g}" for s in paper.scenarios]
        head += ["worst margin", "every bound"]
        lines += ["| " + " | ".join(head) + " |", "|" + "---|" * len(head)]
        for v in sorted(mine, key=lambda v: (-v.worst_margin, not v.point.paper)):
            cells = [
                f"{getattr(v.point, name):.3g}"
                + (" (paper)" if v.point.paper and name == "kp" else "")
                for name in FACTORS
            ]
            cells += [f"{_fmt(s.worst_value)} ({s.met}/{len(s.margins)})" for s in v.scenarios]
            cells += [_margin(v.worst_margin), "meets" if v.meets_every_bound else "misses"]
            lines.append("| " + " | ".join(cells) + " |")
        lines.append("")
    return lines


def plot(study: GainStudy, verdicts: Sequence[Verdict], path: Path) -> None:
    """Per leg model (a row), the worst margin of every point against each factor (a panel,
    log axis): the paper's value at 1, the bound at margin 0, green where a point meets every
    bound; a point that tipped (margin -inf) drawn at the panel's floor as an x. The points on
    the panel's axis through the paper's point (every other factor 1) are joined by a line and
    drawn solid, the others faded."""
    import matplotlib  # only the figure needs it: loaded when it is drawn

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    from matplotlib.ticker import NullFormatter

    legs = list(study.leg_models)
    fig, axes = plt.subplots(
        len(legs),
        len(FACTORS),
        figsize=(3.2 * len(FACTORS), 2.8 * len(legs)),
        dpi=80,
        squeeze=False,
        sharey="row",
    )
    for row, leg in enumerate(legs):
        mine = [v for v in verdicts if v.leg_model == leg]
        finite = [v.worst_margin for v in mine if math.isfinite(v.worst_margin)]
        floor = min(finite + [0.0]) - 0.2
        for col, name in enumerate(FACTORS):
            ax = axes[row][col]
            line = []
            for v in mine:
                x = getattr(v.point, name)
                if x <= 0.0:
                    continue
                y = v.worst_margin if math.isfinite(v.worst_margin) else floor
                on_axis = all(getattr(v.point, other) == 1.0 for other in FACTORS if other != name)
                if on_axis:
                    line.append((x, y))
                marker = "*" if v.point.paper else ("o" if math.isfinite(v.worst_margin) else "x")
                style = {"edgecolors": "k", "linewidths": 0.5} if v.point.paper else {}
                ax.scatter(
                    [x],
                    [y],
                    marker=marker,
                    s=80 if v.point.paper else 24,
                    c="tab:green" if v.meets_every_bound else "tab:red",
                    alpha=1.0 if on_axis else 0.35,
                    zorder=3,
                    **style,
                )
            if len(line) > 1:
                xs, ys = zip(*sorted(line))
                ax.plot(xs, ys, color="0.3", lw=0.8, zorder=2)
            ax.axhline(0.0, color="k", lw=0.8)
            ax.axvline(1.0, color="0.6", lw=0.8, ls="--")
            ax.set_xscale("log")
            ticks = sorted({getattr(v.point, name) for v in mine if getattr(v.point, name) > 0})
            ax.set_xticks(ticks, [f"{t:g}" for t in ticks])
            ax.xaxis.set_minor_formatter(NullFormatter())
            ax.set_xlim(min(ticks) / 1.5, max(ticks) * 1.5)
            ax.set(xlabel=f"{LABELS[name]} factor (1: the paper's)")
            if col == 0:
                ax.set_ylabel(f"{leg}: worst margin")
    fig.suptitle(
        "Gain points: worst margin on the bounds over scenarios and starts "
        "(green: meets every bound; star: the paper's gains; x: tipped or no figure)",
        fontsize=9,
    )
    fig.tight_layout()
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path)
    plt.close(fig)


__all__ = [
    "DEFAULT_SCENARIOS",
    "FACTORS",
    "GainPoint",
    "GainStudy",
    "PAPER",
    "SAMPLE_RANGES",
    "Verdict",
    "axes",
    "bound_of",
    "grid",
    "margin",
    "markdown",
    "plot",
    "sample",
]
