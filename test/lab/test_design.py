"""The gait design study (pliobot_control.lab.design): what it may change, how it scores, that it
resumes, and that a design written as scenarios runs what was searched.

The robot is not a design variable: a dimension naming anything but a designable controller field
is refused, and every run of a design runs the family's scenario with the robot's sim parameters
untouched but for the leg model and the start yaw. Scores are checked against their closed forms
on hand-made runs; the command runs a tiny search (runs shortened to 0.2 s) twice on one storage.
"""

from __future__ import annotations

import dataclasses
import json
import math
import os
import subprocess
import sys

import numpy as np
import pytest

from pliobot_control.controller import ControllerConfig
from pliobot_control.lab import design, design_search
from pliobot_control.lab.robustness import Run, job_scenario
from pliobot_control.scenario import load_scenario

ROBOT_NAMES = (
    "leg_damping_ratio",
    "sim.leg_damping_ratio",
    "crank_arm_length_m",
    "leg.crank_arm_length_m",
    "body.leg_mount_z_m",
    "stick_stiffness_n_per_m",
    "stroke_fraction",
    "rate_limit_m_per_s",
    "max_step_m",
    "gait",
)


@pytest.mark.parametrize("name", ROBOT_NAMES)
def test_a_dimension_that_is_not_the_controllers_gait_is_refused(name):
    with pytest.raises(ValueError, match="is not a gait or controller parameter"):
        design.Dimension(name, 0.0, 1.0)


def test_the_space_is_the_controllers_and_holds_the_papers_gait():
    fields = {f.name for f in dataclasses.fields(ControllerConfig)}
    assert {d.field for d in design.SPACE} <= fields - set(design.FIXED_CONTROLLER_FIELDS)
    for family in design.FAMILIES:
        paper = design.paper_values(family)
        for d in design.SPACE:
            assert d.low <= paper[d.name] <= d.high, d.name  # the search may stay at the paper's


def _random_design(seed: int) -> dict:
    rng = np.random.default_rng(seed)
    return {d.name: float(rng.uniform(d.low, d.high)) for d in design.SPACE}


@pytest.mark.parametrize("family", sorted(design.FAMILIES))
def test_a_design_changes_the_controller_only(family):
    """Every run of any design is the family's scenario with the same body, legs and contact:
    its sim section differs from the scenario file's by the leg model and the start yaw only."""
    problem = design.DesignProblem(family)
    for values in (problem.paper(), _random_design(1), _random_design(2)):
        jobs = problem.jobs(values)
        assert len(jobs) == len(problem.leg_models) * len(design.RUNS) * len(problem.starts)
        for job in jobs:
            assert [k for k, _ in job.variant.overrides] == ["sim.leg_compliance"]
            base = load_scenario(job.scenario)
            ran = job_scenario(job)
            changed = {k for k in set(ran.sim) | set(base.sim) if ran.sim.get(k) != base.sim.get(k)}
            assert changed <= {"sim.leg_compliance", "sim.initial_yaw_rad"}
            config = ran.controller_config()  # builds: every value in its declared range
            for d in design.SPACE:
                if base.mission.mode == "open_loop" and d.field in design.OPEN_LOOP_UNUSED:
                    continue
                own = getattr(base.controller_config(), d.field)
                want = values[d.name] * (own if d.factor else 1.0)
                assert getattr(config, d.field) == pytest.approx(want, rel=1e-15), d.name


@pytest.mark.parametrize("family", sorted(design.FAMILIES))
def test_the_papers_design_runs_the_papers_scenarios_exactly(family):
    problem = design.DesignProblem(family)
    for job in problem.jobs(problem.paper()):
        want = load_scenario(job.scenario).controller_config()
        assert job_scenario(job).controller_config() == want


def test_bound_margin_closed_forms():
    m = design.bound_margin
    assert m(0.0, 0.4) == 1.0
    assert m(0.4, 0.4) == 0.0
    assert m(-0.1, 0.4) == pytest.approx(0.75)
    assert m(1.2, 0.4) == pytest.approx(-math.log(3.0))
    assert m(1e9, 0.4) == design.FLOOR_MARGIN
    assert m(None, 0.4) == design.FLOOR_MARGIN and m(math.nan, 0.4) == design.FLOOR_MARGIN
    bound = design.DESIGN_BOUNDS["straight"]
    tipped = Run("straight", 0.0, True, {"tipped_over_at_s": 2.5})
    assert design.run_margin(tipped, bound, 10.0) == pytest.approx(
        design.TIPPED_MARGIN + 0.25 * (design.FLOOR_MARGIN - design.TIPPED_MARGIN)
    )
    failed = Run("straight", 0.0, False, {}, error="boom")
    assert design.run_margin(failed, bound, 10.0) == design.TIPPED_MARGIN


def test_the_score_is_the_worst_margin_with_the_speed_and_clearance_floors():
    problem = design.DesignProblem("trot", ("piezo",))
    jobs = problem.jobs(problem.paper())
    floor = problem.min_speed_cm_per_s()
    assert floor == pytest.approx(0.5 * 1e-3 * 40.0 / 0.5 * 100.0)  # half of 2 S0 f, cm/s
    good = {
        "max_abs_yaw_deg": 5.0,
        "max_lateral_deviation_cm": 0.1,
        "max_rise_time_s": 0.15,
        "max_steady_state_error_deg": 0.3,
        "end_offset_cm": 0.1,
        "forward_speed_cm_per_s": 2.0 * floor,
        "swing_clearance_mm": 0.8,
    }
    runs = [Run(j.scenario, j.yaw0_mrad, True, dict(good)) for j in jobs]
    score = problem.score(runs, jobs)
    # the worst: the open run's 1 - 5/10, the clearance's 1 - 0.5/0.8 and the speed's 1/2
    assert score.worst == pytest.approx(min(0.5, 1 - 0.5 / 0.8, 0.5, 1 - 0.15 / 0.2))
    slow = [
        dataclasses.replace(r, summary={**r.summary, "forward_speed_cm_per_s": floor / 4})
        if j.scenario == "straight-trot"
        else r
        for r, j in zip(runs, jobs)
    ]
    assert problem.score(slow, jobs).worst == pytest.approx(-math.log(4.0))
    assert problem.score(slow, jobs).worst_run.startswith("straight")
    shuffled = [
        dataclasses.replace(r, summary={**r.summary, "swing_clearance_mm": 0.25}) for r in runs
    ]
    assert problem.score(shuffled, jobs).worst == pytest.approx(-math.log(2.0))
    free = dataclasses.replace(problem, min_clearance_m=0.0)
    assert free.score(shuffled, jobs).worst == pytest.approx(0.25)  # rise 0.15 of 0.2


def test_design_values_are_checked():
    problem = design.DesignProblem("pace")
    values = problem.paper()
    with pytest.raises(ValueError, match="missing"):
        problem.check({k: v for k, v in values.items() if k != "lift_m"})
    with pytest.raises(ValueError, match="not dimensions"):
        problem.check({**values, "leg_damping_ratio": 0.3})
    with pytest.raises(ValueError, match="lift_m = nan"):
        problem.check({**values, "lift_m": math.nan})
    with pytest.raises(ValueError, match="gait family"):
        design.DesignProblem("gallop")


def test_the_start_phase_offsets_move_the_designs_start_phase():
    problem = design.DesignProblem("trot", ("piezo",))
    values = {**problem.paper(), "start_phase": 0.8}
    v = problem.variant("piezo", values, design.Start(0.0, 0.25), "x")
    assert dict(v.controller_values)["start_phase"] == pytest.approx(0.05)


def test_designed_scenarios_run_what_was_searched(tmp_path):
    problem = design.DesignProblem("pace")
    values = _random_design(3)
    documents = design.designed_scenarios(problem, values, "a test")
    paths = design.write_scenarios(documents, tmp_path)
    bases = [*problem.scenarios().values(), *design.FAMILY_PATHS["pace"]]
    assert sorted(p.stem for p in paths) == sorted(f"{base}-designed" for base in bases)
    assert {p.stem for p in paths} <= set(design.designed_suite())
    for base in bases:
        written = load_scenario(tmp_path / f"{base}-designed.yaml")
        job = next(j for j in problem.jobs(values) if j.scenario == base)
        assert written.controller_config() == job_scenario(job).controller_config()
        assert written.mission == load_scenario(base).mission
        assert written.sim == load_scenario(base).sim


def _study(tmp_path, *args):
    env = dict(os.environ, PYTHONHASHSEED="0")
    return subprocess.run(
        [sys.executable, "-m", "pliobot_control.lab.study_cli", "design", *args],
        capture_output=True,
        text=True,
        env=env,
        cwd=tmp_path,
        timeout=900,
    )


def test_the_command_searches_resumes_judges_and_writes(tmp_path):
    common = [
        "--family",
        "trot",
        "--leg-models",
        "piezo",
        "--duration-s",
        "0.2",
        "--out",
        str(tmp_path / "out"),
        "--cache",
        str(tmp_path / "cache"),
    ]
    first = _study(tmp_path, *common, "--trials", "2", "--no-judge")
    assert first.returncode == 0, first.stderr[-3000:]
    assert "generation of trials 0-1" in first.stderr
    second = _study(
        tmp_path,
        *common,
        "--trials",
        "3",
        "--write-scenarios",
        "--scenarios-dir",
        str(tmp_path),
    )
    assert second.returncode == 0, second.stderr[-3000:]
    assert "generation of trials 2-2" in second.stderr  # resumed: one more trial, not three
    record = json.loads((tmp_path / "out" / "design-trot-piezo.json").read_text())
    assert [t["number"] for t in record["trials"]] == [0, 1, 2]
    assert record["trials"][0]["paper"] is True
    text = (tmp_path / "out" / "design-trot-piezo.md").read_text()
    for heading in ("Judged from starts the search did not see", "neighbouring robots", "costs"):
        assert heading in text
    for base in ("straight-trot", "open-trot-quintic", "path-circle"):
        written = load_scenario(tmp_path / f"{base}-designed.yaml")
        assert written.mission == load_scenario(base).mission
    bad = _study(tmp_path, *common, "--trials", "-1")
    assert bad.returncode == 2 and bad.stderr.strip().count("\n") == 0
    assert "--trials" in bad.stderr


def test_a_storage_holds_one_problem_per_study(tmp_path):
    storage = f"sqlite:///{tmp_path / 'design.db'}"
    problem = design.DesignProblem("trot", ("piezo",), duration_s=0.2)
    study = design_search.open_study(problem, storage)
    assert len(study.trials) == 1 and study.trials[0].params == {}  # the paper's, enqueued
    assert problem.title == "design-trot-piezo"
    assert design_search.open_study(problem, storage).user_attrs["problem"]["duration_s"] == 0.2
    with pytest.raises(ValueError, match="searched for another problem"):
        design_search.open_study(dataclasses.replace(problem, duration_s=0.3), storage)
    both = design.DesignProblem("trot", ("piezo", "rigid"), 0.0)
    assert both.title == "design-trot-unconstrained"


def test_a_range_may_be_moved_within_the_fields_declared_range():
    wide = design.with_ranges(design.SPACE, {"swing_fraction": (0.05, 0.6)})
    assert next(d for d in wide if d.name == "swing_fraction").low == 0.05
    assert [d.name for d in wide] == [d.name for d in design.SPACE]
    with pytest.raises(ValueError, match="not a dimension"):
        design.with_ranges(design.SPACE, {"leg_damping_ratio": (0.1, 0.3)})
    with pytest.raises(ValueError, match="swing_fraction"):
        design.with_ranges(design.SPACE, {"swing_fraction": (0.0, 0.5)})  # (0, 1) open
