"""Run a study's many independent runs: on this machine's processes, or on a Dask cluster.

    from pliobot_control.lab.executor import open_executor, run_all
    from pliobot_control.lab.run_cache import RunCache

    with open_executor(processes=2) as executor:                  # the local process pool
        outcomes = run_all(robustness.run_one, jobs, executor, cache=RunCache("out/study-cache"))
    with open_executor(scheduler="tcp://10.0.0.5:8786") as executor:   # a Dask scheduler
        outcomes = run_all(robustness.run_one, jobs, executor)

One interface, `Executor.run(fn, jobs)`, yields `(index, Attempt)` as runs finish, whichever
engine runs them: `LocalPool` (a `concurrent.futures.ProcessPoolExecutor` of forked processes,
the default) or `DaskExecutor` (a `dask.distributed.Client` connected to a scheduler address or a
scheduler file, so a laptop, a lab's SLURM allocation through dask-jobqueue or a Kubernetes
cluster run the same study with no code change; `pip install .[cluster]`). A run is a plain
function of one picklable job, each run single-threaded; the runs share nothing, so the engine
changes where a run's arithmetic happens, never what it is (test/lab/test_executor.py: a
two-worker LocalCluster and the pool agree bit for bit).

`run_all` adds what a long study needs (docs/decisions.md#study-executor):

- a failed run is an `Outcome` with its error (one line) and traceback, and the study goes on;
  a worker process that dies takes only its own run with it (the pool retries the runs it had
  in flight one at a time; Dask reschedules them itself);
- with a `RunCache` (pliobot_control.lab.run_cache), each finished run is stored on disk as
  soon as it finishes, keyed by a hash of its full inputs and of `code_version()` (the project's
  sources and config files, and the versions of the libraries that do the arithmetic), so an
  interrupted study, rerun, runs only what it had not finished; failed runs are not stored and
  run again;
- a `Progress` report: a bar on a terminal, one flushed line per run when piped.
"""

from __future__ import annotations

import concurrent.futures
import dataclasses
import io
import math
import sys
import time
import traceback
from collections.abc import Callable, Iterator, Sequence
from concurrent.futures.process import BrokenProcessPool
from pathlib import Path
from typing import Any

from pliobot_control.lab.run_cache import RunCache, code_version

# --------------------------------------------------------------------------------------------
# One run, as a worker runs it


@dataclasses.dataclass(frozen=True)
class Attempt:
    """What one call of a run's function gave: its value, or its error (one line: the
    exception's type and first line) and traceback; `wall_s` on the worker."""

    value: Any = None
    error: str | None = None
    traceback: str = ""
    wall_s: float = math.nan

    @property
    def ok(self) -> bool:
        return self.error is None


def one_line(error: BaseException) -> str:
    """`Type: first line of the message`, as a study records a failed run."""
    text = str(error).strip().splitlines()
    return f"{type(error).__name__}: {text[0]}" if text else type(error).__name__


def attempt(fn: Callable[[Any], Any], job: Any) -> Attempt:
    """Call `fn(job)` and return its value or its error; run on the worker, so that an exception
    comes back as data and never stops the study (KeyboardInterrupt and SystemExit still stop
    the worker)."""
    t0 = time.perf_counter()
    try:
        value = fn(job)
    except Exception as error:  # noqa: BLE001 - every failure of one run is that run's result
        return Attempt(None, one_line(error), traceback.format_exc(), time.perf_counter() - t0)
    return Attempt(value, None, "", time.perf_counter() - t0)


# --------------------------------------------------------------------------------------------
# The engines


class Executor:
    """Runs `fn(job)` for every job; `run` yields (index into jobs, Attempt) as runs finish.
    Use it as a context manager: entering starts (or connects to) the workers."""

    name = "executor"
    workers = 0

    def __enter__(self) -> Executor:
        return self

    def __exit__(self, *exc) -> None:
        self.close()

    def close(self) -> None:
        pass

    def run(self, fn: Callable[[Any], Any], jobs: Sequence[Any]) -> Iterator[tuple[int, Attempt]]:
        raise NotImplementedError


WORKER_DIED = "WorkerDied: the worker process running it exited (crash, or killed)"


class LocalPool(Executor):
    """`processes` forked worker processes on this machine (concurrent.futures). The processes
    exist once the pool is entered (fork starts them all at once), so a caller may start threads
    after that without forking them. At most 2 runs per process are in flight; if a process
    dies, the runs then in flight are rerun one at a time in a new pool, and the one that kills
    its process alone is recorded as failed (WORKER_DIED). A run whose value does not pickle is
    recorded as failed too."""

    def __init__(self, processes: int = 2):
        if not isinstance(processes, int) or processes < 1:
            raise ValueError(f"processes = {processes!r} must be an integer >= 1")
        self.workers = processes
        self.name = f"local pool of {processes} processes"
        self._pool: concurrent.futures.ProcessPoolExecutor | None = None

    def __enter__(self) -> LocalPool:
        self._start()
        return self

    def _start(self) -> None:
        self._pool = concurrent.futures.ProcessPoolExecutor(self.workers)
        self._pool.submit(int).result()  # forks every worker now (Python 3.11, fork context)

    def __exit__(self, exc_type, *exc) -> None:
        if exc_type is not None:
            self.stop()
        self.close()

    def close(self) -> None:
        if self._pool is not None:
            self._pool.shutdown(wait=True, cancel_futures=True)
            self._pool = None

    def stop(self) -> None:
        """End the workers now, their runs unfinished (an interrupted study: what finished is
        already stored). concurrent.futures has no public call for it (shutdown waits for the
        runs in flight, or leaves them running), so this terminates the pool's processes
        (`_processes`, the executor's table of them since Python 3.2)."""
        if self._pool is not None:
            for process in list(getattr(self._pool, "_processes", {}).values()):
                process.terminate()
            for process in list(getattr(self._pool, "_processes", {}).values()):
                process.join()
            self._pool.shutdown(wait=True, cancel_futures=True)
            self._pool = None

    def run(self, fn, jobs):
        if self._pool is None:
            self._start()
        queue = list(range(len(jobs)))  # in order: a study puts its longest runs first
        suspects: list[int] = []  # in flight when a process died: rerun one at a time
        in_flight: dict[concurrent.futures.Future, int] = {}
        solo = False  # the one run in flight is a suspect, alone
        while queue or suspects or in_flight:
            if suspects and not in_flight:
                i = suspects.pop(0)
                in_flight[self._pool.submit(attempt, fn, jobs[i])] = i
                solo = True
            elif not suspects:
                while queue and len(in_flight) < 2 * self.workers:
                    i = queue.pop(0)
                    in_flight[self._pool.submit(attempt, fn, jobs[i])] = i
                solo = False
            done, _ = concurrent.futures.wait(in_flight, return_when="FIRST_COMPLETED")
            broken = []
            for future in done:
                i = in_flight.pop(future)
                try:
                    result = future.result()
                except BrokenProcessPool:
                    broken.append(i)
                    continue
                except Exception as error:  # noqa: BLE001 - e.g. a value that does not pickle
                    result = Attempt(None, one_line(error), traceback.format_exc(), math.nan)
                yield i, result
            if broken:
                broken += in_flight.values()  # the rest of that pool's runs broke too
                in_flight.clear()
                self.close()
                self._start()
                if solo:  # it broke a pool with nothing else running: it is the cause
                    yield broken[0], Attempt(None, WORKER_DIED, "", math.nan)
                else:
                    suspects += sorted(broken)


class DaskExecutor(Executor):
    """A `dask.distributed.Client` on a running scheduler: an address (`tcp://host:8786`,
    `host:8786`) or the path of a scheduler file (dask-scheduler --scheduler-file). Every worker
    must run this project's code: entering compares each worker's `code_version` with this
    process's and refuses a mismatch (a run's bits would then depend on which worker ran it).
    Dask reschedules the runs of a worker that dies (distributed.scheduler.allowed-failures),
    then reports them as failed (KilledWorker)."""

    def __init__(self, scheduler: str, timeout_s: float = 30.0):
        self.scheduler = str(scheduler)
        self.timeout_s = timeout_s
        self.name = f"Dask scheduler {self.scheduler}"
        self._client = None

    def __enter__(self) -> DaskExecutor:
        try:
            import distributed  # optional: pip install .[cluster]
        except ImportError:
            raise RuntimeError(
                "--scheduler needs dask.distributed: pip install 'pliobot[cluster]' "
                "(or .[cluster] in a checkout)"
            ) from None
        # Client(address) or Client(scheduler_file=...): the Client API,
        # https://distributed.dask.org/en/stable/api.html#distributed.Client
        path = Path(self.scheduler)
        try:
            if self.scheduler.endswith(".json") and path.is_file():
                self._client = distributed.Client(scheduler_file=str(path), timeout=self.timeout_s)
            else:
                self._client = distributed.Client(self.scheduler, timeout=self.timeout_s)
        except (OSError, TimeoutError) as error:
            raise RuntimeError(
                f"--scheduler {self.scheduler}: cannot connect ({one_line(error)})"
            ) from None
        # client.run calls a function once on every worker (https://distributed.dask.org/en/
        # stable/api.html#distributed.Client.run): here, to compare the code they run.
        mine = code_version()
        theirs = self._client.run(code_version)
        other = sorted(addr for addr, version in theirs.items() if version != mine)
        if other:
            self.close()
            raise RuntimeError(
                f"--scheduler {self.scheduler}: worker(s) {', '.join(other)} run "
                "other code or libraries than this process (code_version "
                "differs); install the same commit on every worker"
            )
        self.workers = len(theirs)
        self.name = f"Dask scheduler {self.scheduler} ({self.workers} workers)"
        return self

    def close(self) -> None:
        if self._client is not None:
            self._client.close()
            self._client = None

    def run(self, fn, jobs):
        import distributed

        # One task per run, not pure (a run is never deduplicated or shared between studies);
        # a higher priority runs first, so the study's order holds (futures API:
        # https://docs.dask.org/en/stable/futures.html, Client.submit and as_completed).
        futures = {
            self._client.submit(attempt, fn, job, pure=False, priority=len(jobs) - i): i
            for i, job in enumerate(jobs)
        }
        try:
            for future in distributed.as_completed(list(futures)):
                i = futures.pop(future)
                try:
                    result = future.result()
                except Exception as error:  # noqa: BLE001 - the task never returned: KilledWorker
                    result = Attempt(None, one_line(error), traceback.format_exc(), math.nan)
                future.release()
                yield i, result
        finally:
            if futures:
                self._client.cancel(list(futures))


def open_executor(scheduler: str | None = None, processes: int = 2) -> Executor:
    """The local pool of `processes` by default, a Dask client when given a scheduler."""
    return DaskExecutor(scheduler) if scheduler else LocalPool(processes)


# --------------------------------------------------------------------------------------------
# Progress


class Progress:
    """A study's progress on `stream` (stderr by default): on a terminal one bar redrawn in
    place; otherwise (piped, a log, CI) one flushed line per finished run."""

    BAR_CELLS = 30

    def __init__(self, total: int, title: str = "study", stream: io.TextIOBase | None = None):
        self.total, self.title = total, title
        self.stream = stream if stream is not None else sys.stderr
        self.tty = bool(getattr(self.stream, "isatty", lambda: False)())
        self.done = self.failed = self.cached = 0
        self.t0 = time.monotonic()

    def update(self, outcome: Outcome, label: str) -> None:
        self.done += 1
        self.failed += not outcome.ok
        self.cached += outcome.cached
        elapsed = time.monotonic() - self.t0
        ran = self.done - self.cached
        left = (self.total - self.done) * elapsed / ran if ran else math.nan
        extra = ", ".join(
            ([f"{self.failed} failed"] if self.failed else [])
            + ([f"{self.cached} cached"] if self.cached else [])
        )
        counts = f"{self.done}/{self.total}" + (f" ({extra})" if extra else "")
        if self.tty:
            filled = round(self.BAR_CELLS * self.done / max(self.total, 1))
            eta = "" if math.isnan(left) else f", ~{left:.0f} s left"
            self.stream.write(
                f"\r[{self.title}] [{'#' * filled}{'.' * (self.BAR_CELLS - filled)}] "
                f"{counts}{eta}\033[K"
            )
            if self.done == self.total:
                self.stream.write("\n")
        else:
            what = (
                "cached"
                if outcome.cached
                else f"{outcome.wall_s:.1f} s"
                if outcome.ok
                else f"FAILED {outcome.error}"
            )
            self.stream.write(f"[{self.title}] {counts} {label}: {what}\n")
        self.stream.flush()


# --------------------------------------------------------------------------------------------
# A study's runs


@dataclasses.dataclass(frozen=True)
class Outcome:
    """One run of a study: its value or its error, whether it came from the cache (`wall_s`:
    the run's time on its worker, when it ran)."""

    value: Any
    error: str | None
    traceback: str
    wall_s: float
    cached: bool

    @property
    def ok(self) -> bool:
        return self.error is None


def run_all(
    fn: Callable[[Any], Any],
    jobs: Sequence[Any],
    executor: Executor,
    cache: RunCache | None = None,
    progress: Progress | None = None,
    inputs: Callable[[Any], Any] = lambda job: job,
    label: Callable[[Any], str] = str,
    on_outcome: Callable[[int, Outcome], None] | None = None,
) -> list[Outcome]:
    """`fn(job)` for every job on `executor`, one Outcome per job in the order of `jobs`. With a
    cache, runs whose `inputs(job)` (default: the job itself) it holds are not run, and each
    finished run is stored as it finishes. `on_outcome(index, outcome)` sees each as it comes
    (after it is stored)."""
    jobs = list(jobs)
    outcomes: list[Outcome | None] = [None] * len(jobs)
    keys = [cache.key(inputs(job)) for job in jobs] if cache is not None else []

    def finish(i: int, outcome: Outcome) -> None:
        outcomes[i] = outcome
        if progress is not None:
            progress.update(outcome, label(jobs[i]))
        if on_outcome is not None:
            on_outcome(i, outcome)

    pending = []
    for i in range(len(jobs)):
        entry = cache.load(keys[i]) if cache is not None else RunCache.MISSING
        if entry is RunCache.MISSING:
            pending.append(i)
        else:
            finish(i, Outcome(entry[0], None, "", entry[1], True))
    if not pending:
        return outcomes
    for k, result in executor.run(fn, [jobs[i] for i in pending]):
        i = pending[k]
        if result.ok and cache is not None:
            cache.store(keys[i], inputs(jobs[i]), result.value, result.wall_s)
        finish(i, Outcome(result.value, result.error, result.traceback, result.wall_s, False))
    return outcomes


__all__ = [
    "Attempt",
    "DaskExecutor",
    "Executor",
    "LocalPool",
    "Outcome",
    "Progress",
    "attempt",
    "open_executor",
    "run_all",
]
