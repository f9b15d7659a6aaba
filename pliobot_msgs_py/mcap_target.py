"""Where a recording is written: the target path checked, a temporary beside it, renamed in.

    problem = target_problem("out/run.mcap", [("the scenario file", "square.yaml")])
    if problem: raise SystemExit(f"--record out/run.mcap: {problem}")   # one line, nothing started
    with PartialFile("out/run.mcap", RECORDING) as partial:   # out/run.mcap.recording-PID.partial
        write(partial.stream)
        partial.commit()                                     # os.replace onto out/run.mcap

The writer never writes the path it is given: it creates a regular file of its own beside it
(`NAME.KIND-PID.partial`: what it is, and the process that writes it), opened with
O_CREAT|O_EXCL|O_NOFOLLOW (so never a file, link, device or FIFO that was already there), mode
0o644 less the umask, and holds an advisory lock on it (flock, released by the kernel when the
process dies, however it dies). Only a complete file is renamed onto the target (os.replace,
atomic within a directory), so a run killed at any moment leaves the target as it was or the
complete new file. The only paths it ever removes are its own temporaries.

`target_problem` refuses, in one line, a target that is a symbolic link (live or dangling: the
rename would replace the link itself, not the file it names, and writing through it would write
wherever it points; rosbag2 refuses an output that exists, and the safe reading for a path given
on a shared lab machine, often as root, is the same: name the file itself), a directory, a
device, a FIFO or a socket, one of the run's inputs (the scenario, a parameter file: the same
st_dev and st_ino, os.path.samefile), or a target another live process is writing (its
temporary's lock is held).

`stale` names the temporaries of dead writers (lock free, their pid gone), which
pliobot_msgs_py.mcap_recover.reclaim recovers or removes, saying so.
"""

from __future__ import annotations

import contextlib
import errno
import fcntl
import os
import signal
import stat
import threading
from collections.abc import Iterable, Iterator
from pathlib import Path

from pliobot_msgs_py.file_kinds import file_kind
from pliobot_msgs_py.yaml_files import params_files

RECORDING = "recording"
"""The kind of the recorder's temporary (pliobot_msgs_py.mcap_io.McapTopicWriter)."""
ADDING_TF = "adding-tf"
"""The kind of the /tf rewrite's temporary (pliobot_control.lab.visual_channels)."""
RECOVERING = "recovering"
"""The kind of a recovery's temporary (pliobot_msgs_py.mcap_recover's output)."""
KINDS = (RECORDING, ADDING_TF, RECOVERING)
SUFFIX = ".partial"
FILE_MODE = 0o644
"""A temporary's mode before the umask (what `open(path, "wb")` gives a new file, as before)."""
CHECK = "write-check"
"""The kind of the empty probe `target_problem` creates and removes at once (can we write?)."""


def temporary_path(target: str | Path, kind: str, pid: int | None = None) -> Path:
    """`NAME.KIND-PID.partial` beside `target` (this process's pid unless given)."""
    target = Path(target)
    return target.with_name(f"{target.name}.{kind}-{os.getpid() if pid is None else pid}{SUFFIX}")


def temporaries(target: str | Path) -> list[tuple[Path, str, int]]:
    """(path, kind, pid) of every temporary of `target` in its folder, by name."""
    target = Path(target)
    try:
        names = os.listdir(target.parent)
    except OSError:
        return []
    found = []
    for name in sorted(names):
        rest = name.removeprefix(f"{target.name}.")
        if rest == name or not rest.endswith(SUFFIX):
            continue
        kind, _, pid = rest.removesuffix(SUFFIX).rpartition("-")
        if kind in KINDS and pid.isdigit():
            found.append((target.with_name(name), kind, int(pid)))
    return found


def _locked(path: Path) -> bool | None:
    """Whether another open file holds `path`'s lock (None: not a regular file to probe)."""
    try:
        fd = os.open(path, os.O_RDONLY | os.O_NOFOLLOW | os.O_NONBLOCK | os.O_CLOEXEC)
    except OSError:
        return None
    try:
        if not stat.S_ISREG(os.fstat(fd).st_mode):
            return None
        try:
            fcntl.flock(fd, fcntl.LOCK_SH | fcntl.LOCK_NB)  # conflicts with the writer's LOCK_EX
        except BlockingIOError:
            return True
        return False
    finally:
        os.close(fd)


def _alive(pid: int) -> bool:
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except PermissionError:  # another user's process
        return True
    return True


def writers(target: str | Path) -> list[tuple[Path, int]]:
    """(temporary, pid) of each live writer of `target`: a temporary whose lock is held."""
    return [(path, pid) for path, _, pid in temporaries(target) if _locked(path)]


def stale(target: str | Path) -> list[tuple[Path, str, int]]:
    """The temporaries of `target` left by dead writers: lock free and the pid gone (a pid alive
    with the lock free is a writer between its create and its lock, or a reused pid: left
    alone)."""
    return [
        (path, kind, pid)
        for path, kind, pid in temporaries(target)
        if _locked(path) is False and not _alive(pid)
    ]


def run_inputs(scenario_file, args: Iterable[str] = ()) -> list[tuple[str, str]]:
    """(what it is, path) of each file a run reads, which its recording must not be: the
    scenario file (if any) and every `--params-file` among `args`."""
    inputs = [("the scenario file", str(scenario_file))] if scenario_file else []
    return inputs + [("a parameter file", path) for path in params_files(list(args))]


def target_problem(target: str | Path, inputs: Iterable[tuple[str, str | Path]] = ()) -> str | None:
    """Why the recorder must not write `target` (one line, to follow "--record PATH: "), or None.

    `inputs`: (what it is, path) of the run's input files, e.g. ("the scenario file", path).
    Creates the target's missing parent folders (the recorder would) and an empty probe file
    beside it, removed at once, to learn whether it can write there."""
    path = Path(target)
    if path.name in ("", ".", ".."):
        return "names no file; give a file name (.mcap)"
    for parent in path.parents:
        if parent.exists() and not parent.is_dir():
            return f"{parent} is a file, not a folder"
    try:
        st = os.lstat(path)
    except FileNotFoundError:
        st = None
    except OSError as error:
        return f"cannot look at it ({error.strerror or error})"
    if st is not None:
        if stat.S_ISLNK(st.st_mode):
            return (
                f"is a symbolic link (to {os.readlink(path)}); the recorder does not write "
                "through links: give the file itself or a new name"
            )
        if stat.S_ISDIR(st.st_mode):
            return "is a directory; give a file name (.mcap)"
        kind = file_kind(st.st_mode)
        if kind is not None:
            return f"is {kind}, not a regular file; the recorder writes only regular files"
        for what, other in inputs:
            try:
                theirs = os.stat(other)
            except (OSError, TypeError, ValueError):
                continue
            if (theirs.st_dev, theirs.st_ino) == (st.st_dev, st.st_ino):
                return f"is {what} of the run ({other}); give another file name"
    busy = writers(path)
    if busy:
        temporary, pid = busy[0]
        return (
            f"is being written by another run (pid {pid}, into {temporary.name}); wait for it "
            "or give another file name"
        )
    try:
        path.parent.mkdir(parents=True, exist_ok=True)
        probe = temporary_path(path, f"{CHECK}-{os.urandom(4).hex()}")  # never one left before
        os.close(_create(probe))
        os.unlink(probe)
    except OSError as error:
        return f"cannot write it ({error.strerror or error})"
    return None


def _create(path: Path) -> int:
    """A new regular file of our own at `path` (never an existing one, never through a link)."""
    flags = os.O_WRONLY | os.O_CREAT | os.O_EXCL | os.O_NOFOLLOW | os.O_CLOEXEC
    return os.open(path, flags, FILE_MODE)


class PartialFile:
    """A temporary beside `target`, locked, renamed onto it by `commit` (see the module
    docstring). `stream` is its binary file object. Leaving a `with` block without a commit, or
    by an exception, removes the temporary (ours only)."""

    def __init__(self, target: str | Path, kind: str = RECORDING):
        self.target = Path(target)
        self.path = temporary_path(self.target, kind)
        fd = _create(self.path)
        try:
            fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
            self._identity = _identity(os.fstat(fd))
            self.stream = os.fdopen(fd, "wb")
        except BaseException:
            os.close(fd)
            os.unlink(self.path)
            raise
        self.committed = False
        self.kept = False  # complete, but the target became something not to replace

    def commit(self) -> None:
        """Flush and sync the temporary, rename it onto the target, release the lock. OSError if
        the target has meanwhile become what `target_problem` refuses (a link, a device...): then
        the complete file is kept as the temporary, which the next run recovers."""
        self.stream.flush()
        os.fsync(self.stream.fileno())
        try:
            st = os.lstat(self.target)
        except FileNotFoundError:
            st = None
        if st is not None and not stat.S_ISREG(st.st_mode):
            self.stream.close()
            self.kept = True
            raise OSError(
                errno.EEXIST,
                f"{self.target} is no longer a regular file; the complete recording is kept "
                f"as {self.path}",
            )
        os.replace(self.path, self.target)
        self.committed = True
        self.stream.close()

    def discard(self) -> bool:
        """Close and remove the temporary, if it is still the file we created; True if removed."""
        with contextlib.suppress(OSError):
            self.stream.close()
        if self.committed or self.kept:
            return False
        try:
            if _identity(os.lstat(self.path)) != self._identity:
                return False
            os.unlink(self.path)
        except FileNotFoundError:
            return False
        return True

    def __enter__(self) -> PartialFile:
        return self

    def __exit__(self, *_) -> None:
        if not self.committed:
            self.discard()


def _identity(st: os.stat_result) -> tuple[int, int]:
    return st.st_dev, st.st_ino


class StoppedBySignal(OSError):
    """SIGINT, SIGTERM or SIGHUP came during `stop_signals_raise`: an OSError (EINTR) so the
    writer's clean-up removes its temporary and its caller reports it like a failed write."""

    def __init__(self, signum: int):
        self.signum = signum
        super().__init__(errno.EINTR, f"stopped by {signal.Signals(signum).name}")


@contextlib.contextmanager
def stop_signals_raise() -> Iterator[None]:
    """Within the block (main thread only), SIGINT, SIGTERM and SIGHUP raise StoppedBySignal
    instead of killing the process, so a long write removes its temporary on the way out."""
    if threading.current_thread() is not threading.main_thread():
        yield
        return

    def raise_it(signum, _frame):
        raise StoppedBySignal(signum)

    signals = (signal.SIGINT, signal.SIGTERM, signal.SIGHUP)
    previous = {sig: signal.signal(sig, raise_it) for sig in signals}
    try:
        yield
    finally:
        for sig, handler in previous.items():
            signal.signal(sig, handler)


__all__ = [
    "ADDING_TF",
    "RECORDING",
    "RECOVERING",
    "PartialFile",
    "StoppedBySignal",
    "stale",
    "stop_signals_raise",
    "target_problem",
    "temporaries",
    "temporary_path",
    "writers",
]
