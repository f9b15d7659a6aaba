"""How robust a scenario's figures are to a tiny change of its start (beyond the paper).

A gait can be chaotic (the paper's pace is, on our robot: pliobot_sim.model.pace), and then one
run's figure is one sample of a distribution: another machine, whose arithmetic differs in the
last bit somewhere, gets another sample. `study` reruns scenarios through the cores
(pliobot_control.lab.core_loop: the same ticks as the node graph, bit for bit, judged by the
same judge.summarize) with the start yaw perturbed, optionally for several robot `Variant`s (the
report's leg models: `leg_model_variants`), and returns the judged metrics of every run. Two
kinds of start:

- PERTURBATIONS_MRAD, 0 to +-10 mrad (at most 0.57 deg): the distribution a figure is reported
  as when it is chaotic (study_figures.Spread: min / median / max, how many starts meet the bound);
- PROBE_MRAD, 1e-12 rad: a change of the start in its last bits. A figure the probe leaves
  unchanged to EXACT_RELATIVE is reproducible digit for digit on another machine (a periodic
  gait forgets such a difference); one it changes is chaotic, reproducible only in
  distribution.

A run that tips over (judge.TIPPED_TILT_DEG) is stopped there with `stop_when_tipped`: its
figures are no figures of a walking robot, and it counts as missing every bound.
pliobot_control.lab.study_figures turns the runs into figures (`spread`, `markdown`: the report's
table; test/studies/bench_robustness.py and bench_sensitivity.py print it).

The runs go through pliobot_control.lab.executor: the local process pool by default, any Dask
cluster with `executor=DaskExecutor(address)` (`pliobot-study robustness --scheduler ADDRESS`),
with an optional on-disk cache of finished runs (`cache=RunCache(dir)`) and progress report. A
run that raises is a `Run` with its `error` (and `completed` False), and the study goes on.
A `Job` is one run's full inputs; a `Variant` may also scale the scenario's own controller
values (`controller_scale`: the gain study, pliobot_control.lab.gains).
"""

from __future__ import annotations

import contextlib
import dataclasses
import math
from collections.abc import Iterable, Sequence

from pliobot_control.controller import ControllerConfig
from pliobot_control.lab.core_loop import run_core
from pliobot_control.lab.executor import Executor, LocalPool, Progress, run_all
from pliobot_control.lab.judge import gait_figures, summarize, tipped_over
from pliobot_control.lab.metrics import tilt_rad
from pliobot_control.lab.run_cache import RunCache
from pliobot_control.scenario import Scenario, load_scenario, resolve
from pliobot_msgs_py.params import config_files, load_params
from pliobot_sim.config import default_parameters as sim_defaults
from pliobot_sim.model.kinematics import LegKinematics

PERTURBATIONS_MRAD = (0.0, 1.0, -1.0, 3.0, -3.0, 10.0, -10.0)
"""Start-yaw offsets: far below anything the figures are about (10 mrad = 0.57 deg)."""

PROBE_MRAD = 1e-9
"""The reproducibility probe: a start yaw of 1e-12 rad. It moves the start pose's points by
~1e-14 m, some 1e4 times the last bit of their coordinates, far below anything physical: a
figure it leaves unchanged does not depend on the last bits of the arithmetic (measured:
the open-loop trot's figures move by ~1e-11 of themselves, the pace's by 2e-6 after
1 s and by tens of percent after 2 s)."""

EXACT_RELATIVE = 1e-6
"""A figure is exactly reproducible if the probe changes it by at most this much of itself (the
report prints three digits; periodic runs measured agree to ~1e-9 across machines)."""

DEFAULT_SCENARIOS = (
    "open-pace-quintic",
    "open-pace-cycloid",
    "open-trot-quintic",
    "open-trot-cycloid",
    "straight",
    "steering",
    "square",
    "circle",
    "straight-trot",
    "steering-trot",
    "steering-trot-skid",
    "square-trot",
    "straight-pace-overlap",
    "steering-pace-overlap",
    "steering-pace-overlap-skid",
    "square-pace-overlap",
    "path-straight",
    "path-straight-pace-overlap",
    "path-square",
    "path-circle",
)
"""Every scenario with a bound (or the paper's pace pair, Fig. 26), and the paper's circle."""


@dataclasses.dataclass(frozen=True)
class Run:
    scenario: str
    yaw0_mrad: float
    completed: bool
    summary: dict
    variant: str = "default"
    data: object = None  # the run's RunData, when the study keeps it (`keep_data`)
    error: str | None = None  # why the run raised (one line), when it did: then no summary


CONTROLLER_FIELDS = tuple(f.name for f in dataclasses.fields(ControllerConfig))
"""Every ControllerConfig field (a Variant's `controller_values` may set any)."""
SCALABLE_CONTROLLER_FIELDS = tuple(
    f.name for f in dataclasses.fields(ControllerConfig) if f.type in (float, "float")
)
"""ControllerConfig fields a Variant may scale (the numbers: gains, steps, limits)."""


@dataclasses.dataclass(frozen=True)
class Variant:
    """A change of the robot's assumed parameters, as flat sim-node parameters
    (`section.field`: value, e.g. {"sim.leg_damping_ratio": 0.3}), applied over every scenario's
    own sim overrides. Core runs only: the controller takes its leg kinematics from the sim.
    `controller_scale` ((field, factor), ...) multiplies the scenario's own controller values
    (its gain profile and overrides: e.g. ("kp_m_per_deg", 2.0) doubles the Kp it runs with);
    `controller_values` ((field, value), ...) then sets controller fields outright (a designed
    gait: pliobot_control.lab.design)."""

    label: str
    overrides: tuple  # ((flat key, value), ...), hashable and picklable
    note: str = ""
    controller_scale: tuple = ()  # ((ControllerConfig field, factor), ...)
    controller_values: tuple = ()  # ((ControllerConfig field, value), ...), after the scale

    def check(self) -> Variant:
        """Refuse keys that no sim-node parameter or scalable controller field has (a typo would
        otherwise change nothing), and factors that are not finite and >= 0; the values are
        checked by the sim's and the controller's own config when the run builds them."""
        known = sim_defaults()
        unknown = sorted(k for k, _ in self.overrides if k not in known or k.startswith("node."))
        if unknown:
            raise ValueError(
                f"variant {self.label!r}: unknown sim parameter(s) "
                f"{', '.join(unknown)}; write them as section.field, e.g. "
                "sim.leg_damping_ratio or body.leg_mount_y_m"
            )
        for field, _ in self.controller_values:
            if field not in CONTROLLER_FIELDS:
                raise ValueError(
                    f"variant {self.label!r}: controller_values field {field!r} is "
                    f"not one of {', '.join(CONTROLLER_FIELDS)}"
                )
        for field, factor in self.controller_scale:
            if field not in SCALABLE_CONTROLLER_FIELDS:
                raise ValueError(
                    f"variant {self.label!r}: controller_scale field {field!r} is "
                    f"not one of {', '.join(SCALABLE_CONTROLLER_FIELDS)}"
                )
            if (
                isinstance(factor, bool)
                or not isinstance(factor, (int, float))
                or not math.isfinite(factor)
                or factor < 0.0
            ):
                raise ValueError(
                    f"variant {self.label!r}: controller_scale {field} factor "
                    f"{factor!r} must be a finite number >= 0"
                )
        return self


DEFAULT_VARIANT = Variant("default", ())


def crank_arm(lm_m: float) -> tuple:
    """Variant overrides for another crank arm lm (the transmission 1/lm, config/leg.yaml):
    LegGeometry.with_crank_arm moves the actuators' neutral points with the arm ends. Foot
    stiffness scales as lm^2 (the piezo spring seen through 1/lm), the stroke the trajectories
    need as lm."""
    g = LegKinematics.from_config().geometry.with_crank_arm(lm_m)
    return (
        ("leg.crank_arm_length_m", g.crank_arm_length_m),
        ("leg.actuator1_neutral_point_m", list(g.actuator1_neutral_point_m)),
        ("leg.actuator2_neutral_point_m", list(g.actuator2_neutral_point_m)),
    )


def feet_at_x(feet_x_m: float) -> tuple:
    """Variant (or scenario sim) overrides that put the front feet feet_x_m ahead of and the rear
    feet feet_x_m behind the feet's centre (wheelbase 2 feet_x_m), which stays where
    config/body.yaml puts it, under the centre of mass (docs/decisions.md#com-over-feet): a
    leg's mass sits at its mount, so moving the front and rear mounts apart by the same amount
    moves neither the centre of mass nor the feet's centre. Each mount sits at the leg's neutral
    foot x from its foot (config/leg.yaml, -6 mm: behind the hinge)."""
    offset = float(LegKinematics.from_config().neutral_foot_m[0])
    body = load_params(config_files("body"))
    centre = (
        0.5 * (float(body["body.leg_mount_front_x_m"]) + float(body["body.leg_mount_rear_x_m"]))
        + offset
    )
    return (
        ("body.leg_mount_front_x_m", centre + feet_x_m - offset),
        ("body.leg_mount_rear_x_m", centre - feet_x_m - offset),
    )


class _Tipped(Exception):
    """Raised from a core run's tick callback when the body has tipped over."""

    def __init__(self, time_s: float, tilt_rad_: float):
        super().__init__(f"tipped over at {time_s:.3f} s")
        self.time_s, self.tilt_rad = time_s, tilt_rad_


def _stop_when_tipped(state) -> None:
    if tipped_over(state.orientation_xyzw):
        raise _Tipped(state.time_s, tilt_rad(*state.orientation_xyzw.tolist()))


@dataclasses.dataclass(frozen=True)
class Job:
    """One core run's inputs: a scenario (name or path) from a start-yaw offset, for a robot
    Variant; `stop_when_tipped`, `keep_data` as in `run_one`; `duration_s` shortens (or
    lengthens) the scenario (None: its own); `gait_figures` adds judge.gait_figures (clearance,
    actuator travel) to the run's summary."""

    scenario: str
    yaw0_mrad: float
    variant: Variant = DEFAULT_VARIANT
    stop_when_tipped: bool = False
    keep_data: bool = False
    duration_s: float | None = None
    gait_figures: bool = False

    def __post_init__(self):
        if self.duration_s is not None and not (
            isinstance(self.duration_s, (int, float)) and 0.0 < self.duration_s <= 3600.0
        ):
            raise ValueError(f"duration_s = {self.duration_s!r} must be in (0, 3600] s")

    @classmethod
    def of(cls, args) -> Job:
        """A Job, or the tuple (scenario, yaw0_mrad[, Variant[, stop_when_tipped[, keep_data]]])."""
        if isinstance(args, Job):
            return args
        name, yaw0_mrad, *rest = args
        return cls(
            str(name),
            float(yaw0_mrad),
            rest[0] if rest else DEFAULT_VARIANT,
            bool(rest[1]) if len(rest) > 1 else False,
            bool(rest[2]) if len(rest) > 2 else False,
        )

    @property
    def label(self) -> str:
        return f"{self.variant.label} {self.scenario} {self.yaw0_mrad:g} mrad"

    def inputs(self) -> tuple:
        """What the run's result depends on besides the code (run_cache.code_version): the job
        and the scenario file's text (a scenario outside config/ may change between runs)."""
        return (self, resolve(self.scenario).read_text(encoding="utf-8"))


def job_scenario(job: Job) -> Scenario:
    """The scenario a Job runs: its scenario file with the variant's sim overrides and the start
    yaw, its duration, and the variant's controller (scaled, then set)."""
    variant = job.variant.check()
    scenario = load_scenario(job.scenario)
    scenario = dataclasses.replace(
        scenario,
        sim={
            **scenario.sim,
            **dict(variant.overrides),
            "sim.initial_yaw_rad": job.yaw0_mrad * 1e-3,
        },
    )
    if job.duration_s is not None:
        scenario = dataclasses.replace(scenario, duration_s=float(job.duration_s))
    if variant.controller_scale or variant.controller_values:
        config = scenario.controller_config()
        scaled = {
            field: getattr(config, field) * factor for field, factor in variant.controller_scale
        }
        scenario = dataclasses.replace(
            scenario,
            controller={**scenario.controller, **scaled, **dict(variant.controller_values)},
        )
    return scenario


def run_one(args) -> Run:
    """One core run of a `Job` (or its tuple form: (scenario name, start-yaw offset mrad[,
    Variant[, stop_when_tipped[, keep_data]]])). With `keep_data` the Run carries its RunData; a
    run stopped when it tipped is then run again up to TIP_MARGIN_S past the tip (the same
    ticks), for its data and a summary of the figures it had until then."""
    job = Job.of(args)
    name, yaw0_mrad = job.scenario, job.yaw0_mrad
    variant = job.variant.check()
    stop, keep = job.stop_when_tipped, job.keep_data
    scenario = job_scenario(job)
    try:
        core = run_core(scenario, on_tick=_stop_when_tipped if stop else None)
    except _Tipped as tip:
        if not keep:
            return Run(
                name,
                yaw0_mrad,
                True,
                {"tipped_over_at_s": tip.time_s, "max_tilt_deg": math.degrees(tip.tilt_rad)},
                variant.label,
            )
        scenario = dataclasses.replace(scenario, duration_s=tip.time_s + TIP_MARGIN_S)
        core = run_core(scenario)
    data = core.to_run_data()
    summary = summarize(data, scenario)
    if job.gait_figures:
        summary.update(gait_figures(data, scenario))
    return Run(name, yaw0_mrad, core.completed, summary, variant.label, data if keep else None)


TIP_MARGIN_S = 0.05
"""How long past its tip a kept run is recorded (its last figure shows the fall)."""


def leg_model_variants(leg_models: Sequence[str]) -> tuple[Variant, ...]:
    """One Variant per leg model, labelled by its `sim.leg_compliance` name."""
    return tuple(Variant(leg, (("sim.leg_compliance", leg),)) for leg in leg_models)


def study_jobs(
    names: Iterable[str] = DEFAULT_SCENARIOS,
    perturbations_mrad: Sequence[float] = PERTURBATIONS_MRAD,
    variants: Sequence[Variant] = (DEFAULT_VARIANT,),
    probe: bool = False,
    stop_when_tipped: bool = False,
    keep_data: Sequence[str] = (),
    duration_s: float | None = None,
) -> list[Job]:
    """The study's Jobs, variant by variant, scenario by scenario, start by start (see `study`);
    every variant and scenario checked first, so a typo is refused before any run starts."""
    variants = [v.check() for v in variants]
    names = list(names)
    for name in dict.fromkeys(names):
        load_scenario(name)
    offsets = list(perturbations_mrad) + ([PROBE_MRAD] if probe else [])
    return [
        Job(name, float(p), v, stop_when_tipped, p == 0.0 and v.label in keep_data, duration_s)
        for v in variants
        for name in names
        for p in offsets
    ]


def run_jobs(
    jobs: Sequence[Job],
    processes: int = 2,
    executor: Executor | None = None,
    cache: RunCache | None = None,
    progress: Progress | None = None,
    started=None,
    outcomes: list | None = None,
) -> list[Run]:
    """Run `jobs` (in their order; the longest first on the workers, so that the study does not
    end waiting on one long run) on `executor` (default: a LocalPool of `processes`, opened and
    closed here), with an optional cache and progress; one Run per job, a failed one with its
    `error`. `started()`, if given, is called once the workers exist (work begun there, e.g. in
    a thread, is not forked into them). A list given as `outcomes` gets the executor's Outcome
    of every job (its wall time, whether it came from the cache), in the order of `jobs`."""
    jobs = list(jobs)
    own_duration = {
        name: load_scenario(name).duration_s for name in dict.fromkeys(job.scenario for job in jobs)
    }
    order = sorted(
        range(len(jobs)), key=lambda i: -(jobs[i].duration_s or own_duration[jobs[i].scenario])
    )
    own = executor is None
    with LocalPool(processes) if own else contextlib.nullcontext(executor) as engine:
        if started is not None:
            started()
        done = run_all(
            run_one,
            [jobs[i] for i in order],
            engine,
            cache=cache,
            progress=progress,
            inputs=Job.inputs,
            label=lambda job: job.label,
        )
    runs: list[Run] = [None] * len(jobs)  # back in the order of `jobs`
    in_order = [None] * len(jobs)
    for i, outcome in zip(order, done):
        job = jobs[i]
        in_order[i] = outcome
        runs[i] = (
            outcome.value
            if outcome.ok
            else Run(job.scenario, job.yaw0_mrad, False, {}, job.variant.label, None, outcome.error)
        )
    if outcomes is not None:
        outcomes.extend(in_order)
    return runs


def study(
    names: Iterable[str] = DEFAULT_SCENARIOS,
    perturbations_mrad: Sequence[float] = PERTURBATIONS_MRAD,
    processes: int = 2,
    variants: Sequence[Variant] = (DEFAULT_VARIANT,),
    probe: bool = False,
    stop_when_tipped: bool = False,
    keep_data: Sequence[str] = (),
    started=None,
    executor: Executor | None = None,
    cache: RunCache | None = None,
    progress: Progress | None = None,
    duration_s: float | None = None,
) -> list[Run]:
    """Every scenario at every start-yaw offset (and for every robot variant), on `executor`
    (default: `processes` local processes); with `probe` also at PROBE_MRAD; with
    `stop_when_tipped` a run ends when it tips; the unperturbed runs of the variants labelled in
    `keep_data` keep their RunData; `duration_s` shortens every run (quick checks). `started`,
    `cache` and `progress` as in `run_jobs`."""
    jobs = study_jobs(
        names, perturbations_mrad, variants, probe, stop_when_tipped, keep_data, duration_s
    )
    return run_jobs(jobs, processes, executor, cache, progress, started)
