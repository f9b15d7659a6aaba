"""The study executor: a two-worker Dask LocalCluster gives the local pool's runs bit for bit; a
failing run is recorded and the others finish; a worker that dies costs only its own run; an
interrupted study resumes and reruns nothing it had cached; progress on a pipe and a terminal.

The runs are real core runs, shortened (robustness.Job duration_s), compared field by field,
every array by its bytes, with each other and with the same runs made serially in this process.
"""

from __future__ import annotations

import dataclasses
import io
import logging
import math
import os

import distributed
import numpy as np
import pytest

from pliobot_control.lab import robustness, study_figures
from pliobot_control.lab.executor import WORKER_DIED, DaskExecutor, LocalPool, Progress, run_all
from pliobot_control.lab.robustness import Job, Variant
from pliobot_control.lab.run_cache import RunCache, canonical, code_version
from pliobot_control.scenario import resolve

SHORT_S = 0.3
PIEZO, RIGID = robustness.leg_model_variants(("piezo", "rigid"))
BAD = Variant("negative damping", (("sim.leg_damping_ratio", -5.0),))
"""A variant whose value only the sim's config checks, when the run builds it: a run that fails
on its worker."""


def _jobs() -> list[Job]:
    return [
        Job("straight-trot", 0.0, PIEZO, keep_data=True, duration_s=SHORT_S),
        Job("straight-trot", 3.0, PIEZO, keep_data=True, duration_s=SHORT_S),
        Job("square-trot", -1.0, RIGID, keep_data=True, duration_s=SHORT_S),
        Job("straight-trot", 0.0, BAD, duration_s=SHORT_S),
    ]


def _same_bits(a, b) -> bool:
    """Two values equal to the last bit: arrays by dtype, shape and bytes, floats by repr."""
    if isinstance(a, np.ndarray) or isinstance(b, np.ndarray):
        return (
            isinstance(a, np.ndarray)
            and isinstance(b, np.ndarray)
            and a.dtype == b.dtype
            and a.shape == b.shape
            and a.tobytes() == b.tobytes()
        )
    if dataclasses.is_dataclass(a) and not isinstance(a, type):
        return type(a) is type(b) and all(
            _same_bits(getattr(a, f.name), getattr(b, f.name)) for f in dataclasses.fields(a)
        )
    if isinstance(a, dict):
        return (
            isinstance(b, dict) and a.keys() == b.keys() and all(_same_bits(a[k], b[k]) for k in a)
        )
    if isinstance(a, float):
        return isinstance(b, float) and repr(a) == repr(b)
    return a == b


@pytest.fixture(scope="module")
def serial_runs():
    """The jobs made one after another in this process: the reference."""
    return [robustness.run_one(job) if job.variant is not BAD else None for job in _jobs()]


def test_a_two_worker_local_cluster_gives_the_pools_runs_bit_for_bit(serial_runs):
    pool_runs = robustness.run_jobs(_jobs(), executor=LocalPool(2))
    # Two single-threaded worker processes on localhost, no dashboard (LocalCluster API:
    # https://distributed.dask.org/en/stable/api.html#cluster).
    with distributed.LocalCluster(
        n_workers=2,
        threads_per_worker=1,
        processes=True,
        host="127.0.0.1",
        dashboard_address=None,
        silence_logs=logging.ERROR,
    ) as cluster:
        with DaskExecutor(cluster.scheduler_address) as executor:
            assert executor.workers == 2
            cluster_runs = robustness.run_jobs(_jobs(), executor=executor)
    for pool, remote, serial in zip(pool_runs[:3], cluster_runs[:3], serial_runs[:3]):
        assert pool.completed and pool.error is None
        assert len(pool.data.t_s) == round(SHORT_S / 1e-3) + 1
        assert _same_bits(pool, serial), pool.scenario
        assert _same_bits(remote, pool), pool.scenario
    # the three runs differ from each other (a comparison that could not fail would prove nothing)
    assert not _same_bits(pool_runs[0].data.yaw_rad, pool_runs[1].data.yaw_rad)
    for failed in (pool_runs[3], cluster_runs[3]):  # recorded by both engines, alike
        assert not failed.completed and failed.summary == {}
        assert failed.error.startswith("ParameterError: parameter 'sim.leg_damping_ratio'")
    assert pool_runs[3].error == cluster_runs[3].error


def test_a_failing_run_is_recorded_and_the_study_goes_on(serial_runs):
    """study() with a variant that fails on its worker: each of its runs carries its error, the
    others finish with the figures of the serial runs."""
    runs = robustness.study(
        ["straight-trot"], [0.0, 3.0], processes=2, variants=[PIEZO, BAD], duration_s=SHORT_S
    )
    good, bad = runs[:2], runs[2:]
    assert [r.variant for r in runs] == ["piezo", "piezo", BAD.label, BAD.label]
    for run, serial in zip(good, serial_runs[:2]):
        assert run.error is None and _same_bits(run.summary, serial.summary)
    for run in bad:
        assert study_figures.tipped(run) and run.summary == {} and "outside [0, 10]" in run.error
    table = "\n".join(study_figures.markdown(runs))
    assert f"| {BAD.label} | straight-trot | max lateral deviation, cm | n/a / n/a / n/a" in table


def _square_or_die(x):
    """A run that kills its worker process for "die", raises for "raise", else squares."""
    if x == "die":
        os._exit(3)
    if x == "raise":
        raise ZeroDivisionError("no such run\nsecond line")
    return x * x


def test_a_worker_that_dies_costs_only_its_own_run():
    jobs = [1, 2, "die", 3, "raise", 4, 5, 6]
    with LocalPool(2) as pool:
        outcomes = run_all(_square_or_die, jobs, pool)
    assert [o.value for o in outcomes] == [1, 4, None, 9, None, 16, 25, 36]
    assert outcomes[2].error == WORKER_DIED
    assert outcomes[4].error == "ZeroDivisionError: no such run"
    assert "ZeroDivisionError" in outcomes[4].traceback
    assert [o.ok for o in outcomes] == [True, True, False, True, False, True, True, True]


class _Counting(LocalPool):
    """A local pool that records how many runs it was given."""

    def __init__(self, processes):
        super().__init__(processes)
        self.given = []

    def run(self, fn, jobs):
        self.given.append(len(jobs))
        return super().run(fn, jobs)


class _Interrupt(Exception):
    pass


def test_an_interrupted_study_resumes_and_reruns_nothing_it_had_cached(tmp_path, serial_runs):
    jobs = _jobs()[:3]
    cache = RunCache(tmp_path / "cache")

    def stop_after_first(i, outcome):
        raise _Interrupt  # as Ctrl-C would, once the first run is stored

    with _Counting(2) as pool:
        with pytest.raises(_Interrupt):
            run_all(
                robustness.run_one,
                jobs,
                pool,
                cache=cache,
                inputs=Job.inputs,
                on_outcome=stop_after_first,
            )
    stored = list((tmp_path / "cache").rglob("*.pkl"))
    assert len(stored) == 1
    with _Counting(2) as pool:
        resumed = run_all(robustness.run_one, jobs, pool, cache=cache, inputs=Job.inputs)
        assert pool.given == [2]  # the two it had not finished, not the stored one
        again = run_all(robustness.run_one, jobs, pool, cache=cache, inputs=Job.inputs)
        assert pool.given == [2]  # everything cached: the pool is not even asked
    assert sum(o.cached for o in resumed) == 1 and all(o.cached for o in again)
    for first, second, serial in zip(resumed, again, serial_runs):
        assert _same_bits(first.value, serial) and _same_bits(second.value, serial)
    assert all(o.wall_s > 0.0 for o in again)  # the time the run took when it ran, kept


def test_the_cache_key_is_every_input_and_the_code_version(tmp_path):
    cache = RunCache(tmp_path)
    job = Job("straight-trot", 0.0, PIEZO, duration_s=SHORT_S)
    keys = {cache.key(job.inputs())}
    for changed in (
        dataclasses.replace(job, yaw0_mrad=-0.0),  # -0.0 is another float
        dataclasses.replace(job, yaw0_mrad=1e-9),
        dataclasses.replace(job, variant=RIGID),
        dataclasses.replace(
            job, variant=dataclasses.replace(PIEZO, controller_scale=(("kp_m_per_deg", 2.0),))
        ),
        dataclasses.replace(job, stop_when_tipped=True),
        dataclasses.replace(job, duration_s=2 * SHORT_S),
    ):
        keys.add(cache.key(changed.inputs()))
    assert len(keys) == 7
    rebuilt = Job(
        "straight-trot", 0.0, robustness.leg_model_variants(("piezo",))[0], duration_s=SHORT_S
    )
    assert rebuilt is not job and cache.key(rebuilt.inputs()) == cache.key(job.inputs())
    # the scenario file's text is part of the inputs, and the code version is in every key
    assert job.inputs()[1] == resolve("straight-trot").read_text(encoding="utf-8")
    assert len(code_version()) == 16 and code_version() == code_version()
    with pytest.raises(TypeError, match="cannot hash a run input of type object"):
        canonical(object())


def test_progress_is_a_bar_on_a_terminal_and_a_flushed_line_per_run_on_a_pipe():
    from pliobot_control.lab.executor import Outcome

    class Terminal(io.StringIO):
        def isatty(self):
            return True

    ok = Outcome(1, None, "", 2.5, False)
    cached = Outcome(1, None, "", 2.5, True)
    failed = Outcome(None, "ValueError: bad", "", math.nan, False)
    piped, terminal = io.StringIO(), Terminal()
    for stream in (piped, terminal):
        progress = Progress(3, "demo", stream)
        for outcome, label in ((ok, "run a"), (cached, "run b"), (failed, "run c")):
            progress.update(outcome, label)
    assert piped.getvalue().splitlines() == [
        "[demo] 1/3 run a: 2.5 s",
        "[demo] 2/3 (1 cached) run b: cached",
        "[demo] 3/3 (1 failed, 1 cached) run c: FAILED ValueError: bad",
    ]
    bar = terminal.getvalue()
    assert bar.count("\r") == 3 and bar.endswith("\n") and "\n" not in bar[:-1]
    assert f"[{'#' * 30}] 3/3 (1 failed, 1 cached)" in bar


def test_an_unreachable_scheduler_is_one_line_naming_it():
    with pytest.raises(RuntimeError, match=r"--scheduler tcp://127\.0\.0\.1:9: cannot connect"):
        with DaskExecutor("tcp://127.0.0.1:9", timeout_s=2.0):
            pass
