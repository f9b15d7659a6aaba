"""The design study's search: Optuna's CMA-ES over a DesignProblem's space (lab.design).

    study = open_study(problem, "sqlite:///out/design.db")   # created, or resumed
    cost = search(problem, study, 70, executor, cache)       # to 70 finished trials
    values, worst, number = best_design(study)

A generation (POPULATION trials) is asked at once, its runs go to the study executor together
(robustness.run_jobs: the local pool, or Dask with `--scheduler`), and each trial is told its
score (DesignProblem.score) with its per-run margins, clearance, speed and cost as user
attributes. The trials live in the storage, so a search stopped anywhere resumes with the next
generation; a trial left running by a killed search is marked failed. Optuna is imported when a
study is opened (the `design` extra).
"""

from __future__ import annotations

import dataclasses
import time
from collections.abc import Callable, Sequence

from pliobot_control.lab.design import SPACE, DesignProblem, Dimension, space_attrs
from pliobot_control.lab.robustness import run_jobs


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
