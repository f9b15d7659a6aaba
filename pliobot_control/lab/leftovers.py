"""What killed runs leave behind, found and reclaimed: Fast DDS shared memory and run folders.

    reclaim_and_report("pliobot-run")   # at a runner's start-up: one line on stderr if any
    workdir = make_run_dir()     # a run's own temporary folder, named so a later run can tell
                                 # whether its process is gone

A node killed by SIGKILL cannot clean up, so Fast DDS's shared-memory transport leaves its files
in /dev/shm (measured with the venv's Fast DDS 2.14: a 549,408-byte segment `fastrtps_<16 hex>`
with its lock `fastrtps_<16 hex>_el`, and its ports `fastrtps_port<N>` with their lock
`fastrtps_port<N>_el` (or `_sl`) and their mutex `sem.fastrtps_port<N>_mutex`), and Fast DDS
never reclaims a dead process's segment itself. Fast DDS guards each segment and each port a
process listens on with a lock file the process holds (flock) for as long as it uses it;
`fastdds shm clean` (Fast DDS's tools/fastdds/shm/clean.py) removes the files whose lock no one
holds. This module does the same with a stricter test: a group of files (a segment with its
lock, or a port with its lock and mutex) is stale only when every file of it is a regular file
of this user, and no process holds a flock on it (/proc/locks), maps it (/proc/PID/maps) or has
it open (/proc/PID/fd). The listing is taken before /proc is read, so a file created meanwhile is
not looked at, and a live Fast DDS process keeps each of its files open, mapped or locked from
creation to removal (SharedMemManager: the segment's lock is taken before the segment exists and
dropped after it is removed). A port is reused by the next process that listens on its number,
so a port group is removed only while this process holds its lock file (a process opening the
port meanwhile finds it busy and takes another). A port that has lost its lock file (its listener
left cleanly while a writer to it was killed) is removed only when it is one of the ports of the
domain the caller holds the lock of (DDS-RTPS port numbers): no other graph opens those; any
other such zombie port is left to Fast DDS, which resets it when a listener next opens it.
(Fast DDS itself removes a dead process's segment only when a live process had it open and
notices; what nobody had open stays.) Nothing else in /dev/shm is touched; where /proc cannot
be read nothing is removed.

A run's temporary folder is `pliobot-run-<pid>-<start>-XXXXXXXX` in the temporary directory
(<start>: the process's start time, /proc/PID/stat, so a reused pid is not mistaken for the
run). A later run removes such a folder when it is a real directory (not a symlink) of this
user and its process is gone; nothing else there is touched.
"""

from __future__ import annotations

import dataclasses
import fcntl
import os
import re
import shutil
import stat
import sys
import tempfile
from collections.abc import Callable, Collection, Iterable
from pathlib import Path

from pliobot_msgs_py.proc_stat import PROC, START_TIME, stat_fields

SHM_DIR = Path("/dev/shm")
"""Where Linux keeps POSIX shared memory (shm_overview(7)), so Fast DDS's segments and ports."""
PORT_BASE = 7400
"""DDS-RTPS 9.6.1.1 port base PB: domain d's ports start at PB + DG * d."""
DOMAIN_GAIN = 250
"""DDS-RTPS 9.6.1.1 domain gain DG: the ports of one domain."""
RUN_DIR_PREFIX = "pliobot-run-"
"""A run's temporary folder begins with this, then `<pid>-<start>-` (module docstring)."""

_SEGMENT = re.compile(r"fastrtps_([0-9a-f]{16})(_el|_sl)?")
_PORT = re.compile(r"fastrtps_port([0-9]{1,5})(_el|_sl)?")
_PORT_MUTEX = re.compile(r"sem\.fastrtps_port([0-9]{1,5})_mutex")
_RUN_DIR = re.compile(re.escape(RUN_DIR_PREFIX) + r"([1-9][0-9]*)-([0-9]+)-[a-z0-9_]{8}")
# (tempfile.mkdtemp's random part: 8 of a-z, 0-9 and _)


@dataclasses.dataclass(frozen=True)
class ShmFile:
    """One entry of the shared-memory directory, as lstat saw it."""

    name: str
    inode: int
    uid: int
    size: int
    regular: bool


def fastdds_group(name: str) -> tuple[str, str, bool] | None:
    """(kind, id, is_lock) of a Fast DDS shared-memory file name: ("segment", "<16 hex>", ...)
    or ("port", "<N>", ...); None for any other name."""
    for kind, pattern in (("segment", _SEGMENT), ("port", _PORT)):
        match = pattern.fullmatch(name)
        if match:
            return kind, match[1], match[2] is not None
    match = _PORT_MUTEX.fullmatch(name)
    return ("port", match[1], False) if match else None


def domain_ports(domain: int) -> range:
    """The port numbers of ROS_DOMAIN_ID `domain`: from PB + DG * domain, DG of them (DDS-RTPS
    9.6.1.1: PB 7400, DG 250; every multicast and unicast port of the domain's participants)."""
    return range(PORT_BASE + DOMAIN_GAIN * domain, PORT_BASE + DOMAIN_GAIN * (domain + 1))


def stale_shm_groups(
    files: Iterable[ShmFile], in_use: Collection[int], uid: int, own_ports: range = range(0)
) -> list[list[ShmFile]]:
    """The groups of Fast DDS files (module docstring) that are stale: every file a regular file
    of `uid` whose inode is not `in_use`; a port without its lock file only when its number is
    in `own_ports` (the ports of the domain this run holds). Each group's lock file comes last.
    Files that are not Fast DDS's are in no group."""
    groups: dict[tuple[str, str], list[ShmFile]] = {}
    for file in files:
        group = fastdds_group(file.name)
        if group is not None:
            groups.setdefault(group[:2], []).append(file)
    stale = []
    for (kind, number), members in sorted(groups.items()):
        locks = [f for f in members if fastdds_group(f.name)[2]]
        if kind == "port" and not locks and int(number) not in own_ports:
            continue  # a zombie port Fast DDS resets itself; a listener may be opening it
        if all(f.regular and f.uid == uid and f.inode not in in_use for f in members):
            stale.append([f for f in members if f not in locks] + locks)
    return stale


def shm_files(directory: Path = SHM_DIR) -> list[ShmFile]:
    """The Fast DDS entries of `directory` (lstat: a symlink is not followed)."""
    files = []
    try:
        names = os.listdir(directory)
    except OSError:
        return []
    for name in names:
        if fastdds_group(name) is None:
            continue
        try:
            st = os.lstat(directory / name)
        except OSError:
            continue
        files.append(ShmFile(name, st.st_ino, st.st_uid, st.st_size, stat.S_ISREG(st.st_mode)))
    return files


def inodes_in_use(device: int, prefix: str, proc: Path = PROC) -> set[int] | None:
    """Inodes on `device` that a process holds a file lock on, maps or has open (the fds whose
    target path begins with `prefix`: no other target is looked at); None when /proc/locks
    cannot be read. Processes this user may not look into are skipped (their fds and maps;
    their locks are in /proc/locks all the same)."""
    used: set[int] = set()
    major, minor = os.major(device), os.minor(device)
    try:
        locks = (proc / "locks").read_text()
    except OSError:
        return None
    for line in locks.splitlines():
        for field in line.split():  # "1: FLOCK ADVISORY WRITE 31382 00:1f:107556 0 EOF"
            parts = field.split(":")
            if len(parts) == 3 and all(parts):
                try:
                    if (int(parts[0], 16), int(parts[1], 16)) == (major, minor):
                        used.add(int(parts[2]))
                except ValueError:
                    pass
    for pid in (p for p in os.listdir(proc) if p.isdigit()):
        try:
            maps = (proc / pid / "maps").read_text()
        except OSError:
            maps = ""
        for line in maps.splitlines():  # "addr perms offset 00:1f 107547 /dev/shm/..."
            fields = line.split(maxsplit=5)
            if len(fields) >= 5 and ":" in fields[3]:
                dev_major, _, dev_minor = fields[3].partition(":")
                try:
                    if (int(dev_major, 16), int(dev_minor, 16)) == (major, minor):
                        used.add(int(fields[4]))
                except ValueError:
                    pass
        try:
            fds = os.listdir(proc / pid / "fd")
        except OSError:
            continue
        for fd in fds:
            link = proc / pid / "fd" / fd
            try:
                if os.readlink(link).startswith(prefix):
                    st = os.stat(link)
                    if st.st_dev == device:
                        used.add(st.st_ino)
            except OSError:
                continue
    return used


def _unlink_if_same(directory: Path, file: ShmFile) -> bool:
    """Remove `file` if the name still is that regular file; whether it was removed."""
    path = directory / file.name
    try:
        st = os.lstat(path)
        if st.st_ino != file.inode or not stat.S_ISREG(st.st_mode):
            return False
        os.unlink(path)
    except OSError:
        return False
    return True


def _remove_group(directory: Path, group: list[ShmFile]) -> tuple[int, int]:
    """Remove one stale group, holding its lock file (the last) meanwhile; (files, bytes)."""
    lock = group[-1] if fastdds_group(group[-1].name)[2] else None
    fd = None
    if lock is not None:
        flags = os.O_RDONLY | os.O_NOFOLLOW | os.O_NONBLOCK | os.O_CLOEXEC
        try:
            fd = os.open(directory / lock.name, flags)
            if os.fstat(fd).st_ino != lock.inode:
                raise OSError("replaced")
            fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except OSError:  # taken meanwhile, replaced or gone: left alone
            if fd is not None:
                os.close(fd)
            return 0, 0
    try:
        removed = [f for f in group if _unlink_if_same(directory, f)]
    finally:
        if fd is not None:
            os.close(fd)
    return len(removed), sum(f.size for f in removed)


def reclaim_shm(
    directory: Path = SHM_DIR, proc: Path = PROC, domain: int | None = None
) -> tuple[int, int]:
    """Remove the stale Fast DDS files of this user in `directory` (module docstring), the
    lockless ports of `domain` too (the caller holds its lock); (files removed, their bytes)."""
    files = shm_files(directory)  # listed before /proc is read (module docstring)
    if not files:
        return 0, 0
    try:
        device = os.stat(directory).st_dev
    except OSError:
        return 0, 0
    in_use = inodes_in_use(device, str(directory) + os.sep, proc)
    if in_use is None:
        return 0, 0
    count = size = 0
    own = range(0) if domain is None else domain_ports(domain)
    for group in stale_shm_groups(files, in_use, os.geteuid(), own):
        n, b = _remove_group(directory, group)
        count, size = count + n, size + b
    return count, size


def process_start(pid: int, proc: Path = PROC) -> int | None:
    """Process `pid`'s start time (clock ticks since boot, proc(5) /proc/PID/stat field 22), or
    None when there is no such process."""
    fields = stat_fields(pid, proc)
    try:
        return None if fields is None else int(fields[START_TIME])
    except (IndexError, ValueError):
        return None


def make_run_dir(directory: str | None = None, proc: Path = PROC) -> Path:
    """A new temporary folder for this run, named after this process (module docstring)."""
    start = process_start(os.getpid(), proc)
    prefix = f"{RUN_DIR_PREFIX}{os.getpid()}-{0 if start is None else start}-"
    return Path(tempfile.mkdtemp(prefix=prefix, dir=directory))


def stale_run_dirs(
    entries: Iterable[tuple[str, bool, int]], uid: int, start_of: Callable[[int], int | None]
) -> list[str]:
    """The names of dead runs' folders among (name, is a real directory, owner uid) entries:
    named as make_run_dir names them, real directories of `uid`, whose process is gone
    (`start_of(pid)` is None or another start time than the name's)."""
    stale = []
    for name, is_dir, owner in entries:
        match = _RUN_DIR.fullmatch(name)
        if match and is_dir and owner == uid and start_of(int(match[1])) != int(match[2]):
            stale.append(name)
    return stale


def _tree_bytes(path: Path) -> int:
    total = 0
    for root, _, names in os.walk(path):
        for name in names:
            try:
                total += os.lstat(os.path.join(root, name)).st_size
            except OSError:
                pass
    return total


def reclaim_run_dirs(directory: str | None = None, proc: Path = PROC) -> tuple[int, int]:
    """Remove dead runs' folders in `directory` (the temporary directory); (folders, bytes).
    Nothing is removed where /proc cannot tell a live process, or where shutil.rmtree could be
    led out of the folder by a symlink."""
    if process_start(os.getpid(), proc) is None or not shutil.rmtree.avoids_symlink_attacks:
        return 0, 0
    root = Path(directory or tempfile.gettempdir())
    entries = []
    try:
        names = [n for n in os.listdir(root) if n.startswith(RUN_DIR_PREFIX)]
    except OSError:
        return 0, 0
    for name in names:
        try:
            st = os.lstat(root / name)
        except OSError:
            continue
        entries.append((name, stat.S_ISDIR(st.st_mode), st.st_uid))
    count = size = 0
    for name in stale_run_dirs(entries, os.geteuid(), lambda pid: process_start(pid, proc)):
        bytes_ = _tree_bytes(root / name)
        try:
            shutil.rmtree(root / name)
        except OSError:
            continue
        count, size = count + 1, size + bytes_
    return count, size


def _amount(size: int) -> str:
    return f"{size / 1e6:.1f} MB" if size >= 100_000 else f"{size / 1e3:.1f} kB"


def describe_reclaimed(shm: tuple[int, int], run_dirs: tuple[int, int]) -> str | None:
    """'reclaimed what killed processes left: 7 Fast DDS shared-memory files (1.1 MB) in
    /dev/shm, 1 run folder (0.2 kB)', or None when nothing was reclaimed."""
    parts = []
    if shm[0]:
        parts.append(f"{shm[0]} Fast DDS shared-memory files ({_amount(shm[1])}) in {SHM_DIR}")
    if run_dirs[0]:
        folders = "folder" if run_dirs[0] == 1 else "folders"
        parts.append(f"{run_dirs[0]} run {folders} ({_amount(run_dirs[1])})")
    return "reclaimed what killed processes left: " + ", ".join(parts) if parts else None


def reclaim_leftovers(domain: int | None = None) -> str | None:
    """Reclaim stale Fast DDS shared memory and dead runs' folders (module docstring; `domain`:
    the ROS_DOMAIN_ID whose lock the caller holds); the line describe_reclaimed gives, or None."""
    return describe_reclaimed(reclaim_shm(domain=domain), reclaim_run_dirs())


def reclaim_and_report(program: str, domain: int | None = None) -> str | None:
    """reclaim_leftovers(domain), its line printed to stderr as '<program>: reclaimed ...'; the
    line."""
    line = reclaim_leftovers(domain)
    if line:
        print(f"{program}: {line}", file=sys.stderr, flush=True)
    return line
