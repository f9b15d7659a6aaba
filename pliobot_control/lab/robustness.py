"""How robust a scenario's figures are to a tiny change of its start (beyond the paper).

A gait can be chaotic (ours was, with legs whose body modes sat on the gait's excitation: see
docs/report/sensitivity.md), and then one run's figure can be luck. `study` reruns scenarios
through the cores (pliobot_control.lab.core_loop: the same ticks as the node graph, bit for bit,
judged by the same judge.summarize) with the start yaw perturbed, optionally for several robot
`Variant`s, and returns the judged metrics of every run; `markdown` renders them for the report,
test/studies/bench_robustness.py and bench_sensitivity.py print them.
"""

from __future__ import annotations

import dataclasses
import math
import multiprocessing
from typing import Iterable, Sequence

from pliobot_msgs_py.params import config_files, load_params
from pliobot_sim.config import default_parameters as sim_defaults
from pliobot_sim.model.kinematics import LegKinematics

from pliobot_control.lab.core_loop import run_core
from pliobot_control.lab.judge import BOUNDS, summarize
from pliobot_control.scenario import load_scenario

PERTURBATIONS_MRAD = (0.0, 1.0, -1.0, 3.0, -3.0, 10.0, -10.0)
"""Start-yaw offsets: far below anything the figures are about (10 mrad = 0.57 deg)."""

DEFAULT_SCENARIOS = ("straight-trot", "steering-trot", "steering-trot-skid", "square-trot",
                     "straight-pace-overlap", "steering-pace-overlap",
                     "steering-pace-overlap-skid", "square-pace-overlap",
                     "open-trot-quintic",
                     "open-pace-quintic", "open-pace-cycloid",
                     "path-straight", "path-straight-pace-overlap", "path-square", "path-circle")


@dataclasses.dataclass(frozen=True)
class Judged:
    key: str                  # judge.summarize key
    label: str
    bound: float | None       # the paper's (or our) upper bound, if it gives one

    def met(self, values) -> int:
        """How many of `values` (None or NaN where undefined) meet the bound."""
        return sum(v <= self.bound for v in _finite(values))


def _bounded(family: str, label: str) -> Judged:
    bound = BOUNDS[family]
    return Judged(bound.key, label, bound.limit)


JUDGED = {  # per scenario family (name prefix): the metrics the report holds to bounds
    "straight": (_bounded("straight", "max lateral deviation, cm"),),
    "steering": (_bounded("steering", "worst rise time, s"),
                 Judged("max_steady_state_error_deg", "worst steady-state error, deg", None)),
    "square": (_bounded("square", "worst steady-state error, deg"),
               Judged("end_offset_cm", "end offset, cm", None)),
    "open-trot": (_bounded("open-trot", "max abs yaw, deg"),),
    "open-pace": (Judged("max_abs_yaw_deg", "max abs yaw, deg", None),),  # judged as a pair
    "path-straight": (_bounded("path-straight", "max cross-track, cm"),),
    "path-square": (_bounded("path-square", "end error, cm"),
                    Judged("cross_track_error_max_cm", "max cross-track, cm", None)),
    "path-circle": (_bounded("path-circle", "end error, cm"),
                    Judged("cross_track_error_max_cm", "max cross-track, cm", None)),
}


def judged(name: str) -> tuple[Judged, ...]:
    for family, rows in JUDGED.items():
        if name.startswith(family):
            return rows
    return (Judged("end_offset_cm", "end offset, cm", None),)


@dataclasses.dataclass(frozen=True)
class Run:
    scenario: str
    yaw0_mrad: float
    completed: bool
    summary: dict
    variant: str = "default"


@dataclasses.dataclass(frozen=True)
class Variant:
    """A change of the robot's assumed parameters, as flat sim-node parameters
    (`section.field`: value, e.g. {"sim.leg_damping_ratio": 0.3}), applied over every scenario's
    own sim overrides. Core runs only: the controller takes its leg kinematics from the sim."""

    label: str
    overrides: tuple  # ((flat key, value), ...), hashable and picklable
    note: str = ""

    def check(self) -> "Variant":
        """Refuse keys that no sim-node parameter has (a typo would otherwise change nothing);
        the values are checked by the sim's own config when the run builds it."""
        known = sim_defaults()
        unknown = sorted(k for k, _ in self.overrides if k not in known or k.startswith("node."))
        if unknown:
            raise ValueError(f"variant {self.label!r}: unknown sim parameter(s) "
                             f"{', '.join(unknown)}; write them as section.field, e.g. "
                             "sim.leg_damping_ratio or body.leg_mount_y_m")
        return self


DEFAULT_VARIANT = Variant("default", ())


def crank_arm(lm_m: float) -> tuple:
    """Variant overrides for another crank arm lm (the transmission 1/lm, config/leg.yaml):
    LegGeometry.with_crank_arm moves the actuators' neutral points with the arm ends. Foot
    stiffness scales as lm^2 (the piezo spring seen through 1/lm), the stroke the trajectories
    need as lm."""
    g = LegKinematics.from_config().geometry.with_crank_arm(lm_m)
    return (("leg.crank_arm_length_m", g.crank_arm_length_m),
            ("leg.actuator1_neutral_point_m", list(g.actuator1_neutral_point_m)),
            ("leg.actuator2_neutral_point_m", list(g.actuator2_neutral_point_m)))


def feet_at_x(feet_x_m: float) -> tuple:
    """Variant (or scenario sim) overrides that put the front feet feet_x_m ahead of and the rear
    feet feet_x_m behind the feet's centre (wheelbase 2 feet_x_m), which stays where
    config/body.yaml puts it, under the centre of mass (docs/decisions.md#com-over-feet): a
    leg's mass sits at its mount, so moving the front and rear mounts apart by the same amount
    moves neither the centre of mass nor the feet's centre. Each mount sits at the leg's neutral
    foot x from its foot (config/leg.yaml, -6 mm: behind the hinge)."""
    offset = float(LegKinematics.from_config().neutral_foot_m[0])
    body = load_params(config_files("body"))
    centre = 0.5 * (float(body["body.leg_mount_front_x_m"])
                    + float(body["body.leg_mount_rear_x_m"])) + offset
    return (("body.leg_mount_front_x_m", centre + feet_x_m - offset),
            ("body.leg_mount_rear_x_m", centre - feet_x_m - offset))


def run_one(args) -> Run:
    """One core run: (scenario name, start-yaw offset mrad[, Variant])."""
    name, yaw0_mrad, *rest = args
    variant = (rest[0] if rest else DEFAULT_VARIANT).check()
    scenario = load_scenario(name)
    scenario = dataclasses.replace(scenario, sim={**scenario.sim, **dict(variant.overrides),
                                                  "sim.initial_yaw_rad": yaw0_mrad * 1e-3})
    core = run_core(scenario)
    return Run(name, yaw0_mrad, core.completed, summarize(core.to_run_data(), scenario),
               variant.label)


def study(names: Iterable[str] = DEFAULT_SCENARIOS,
          perturbations_mrad: Sequence[float] = PERTURBATIONS_MRAD,
          processes: int = 2, variants: Sequence[Variant] = (DEFAULT_VARIANT,)) -> list[Run]:
    """Every scenario at every start-yaw offset (and for every robot variant), `processes` runs
    at a time."""
    variants = [v.check() for v in variants]   # refuse a typo before any run starts
    jobs = [(name, p, v) for v in variants for name in names for p in perturbations_mrad]
    with multiprocessing.Pool(processes) as pool:
        return pool.map(run_one, jobs)


def pace_pairs(runs: Sequence[Run]) -> tuple[int, int]:
    """Of the starts with both open-loop paces, how many have the quintic's max |yaw| below the
    cycloid's (the paper's Fig. 26 claim), and how many such starts there are."""
    yaw = {(r.scenario, r.yaw0_mrad): r.summary.get("max_abs_yaw_deg") for r in runs}
    starts = [p for (name, p) in yaw if name == "open-pace-quintic"
              and ("open-pace-cycloid", p) in yaw]
    pairs = [(yaw[("open-pace-quintic", p)], yaw[("open-pace-cycloid", p)]) for p in starts]
    pairs = [(q, c) for q, c in pairs if q is not None and c is not None]
    return sum(q < c for q, c in pairs), len(pairs)


def _finite(values) -> list[float]:
    return [v for v in values if v is not None and math.isfinite(v)]


def markdown(runs: Sequence[Run]) -> list[str]:
    """One table row per scenario and judged metric: the range over the runs, how many meet the
    bound, and how many tipped over."""
    names = list(dict.fromkeys(r.scenario for r in runs))
    offsets = ", ".join(f"{p:g}" for p in dict.fromkeys(r.yaw0_mrad for r in runs))
    lines = [f"Each run again through the cores with the start yaw offset by {offsets} mrad "
             "(pliobot_control.lab.robustness; the nominal run is the 0 mrad one, bit for bit the "
             "graph's).", "",
             "| scenario | metric | over the runs | bound met | tipped over |", "|---|---|---|---|---|"]
    for name in names:
        mine = [r for r in runs if r.scenario == name]
        tipped = sum(r.summary.get("tipped_over_at_s") is not None or not r.completed for r in mine)
        for row in judged(name):
            values = _finite(r.summary.get(row.key) for r in mine)
            spread = f"{min(values):.3g} .. {max(values):.3g}" if values else "n/a"
            met = ("-" if row.bound is None else
                   f"{row.met(values)} of {len(mine)} (<= {row.bound:g})")
            lines.append(f"| {name} | {row.label} | {spread} | {met} | {tipped} of {len(mine)} |")
    return lines
