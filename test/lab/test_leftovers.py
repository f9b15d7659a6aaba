"""Nothing a killed run leaves stays, and the domain lock cannot be turned against anyone.

The lock (pliobot_control.lab.domain_lock): a second acquire is refused naming the holder's pid
and user, the lock goes with a SIGKILLed holder, it makes no file, and what lies at the old
/tmp path is not touched. The leftovers (pliobot_control.lab.leftovers): the stale-file rules on
made-up listings, the reclaim on a folder of stand-in files held by a real process, then real
Fast DDS files of a node killed by SIGKILL beside a live one, and the files and run folder of a
`pliobot-run --processes` whose node or whose runner was killed, reclaimed by the next run.
"""

from __future__ import annotations

import fcntl
import os
import pwd
import signal
import socket
import subprocess
import sys
import tempfile
import threading
import time
from pathlib import Path

import pytest
import yaml
from process_tree import descendants

from pliobot_control.lab import leftovers
from pliobot_control.lab.domain_lock import DomainInUse, DomainLock, lock_address
from pliobot_control.lab.leftovers import ShmFile, stale_run_dirs, stale_shm_groups
from pliobot_msgs_py.proc_stat import STATE, stat_fields

BIN = Path(sys.executable).parent
RUN = BIN / "pliobot-run"
DOMAIN = int(os.environ["ROS_DOMAIN_ID"])
"""The test session's own domain (test/conftest.py)."""
LOCK_DOMAIN = 170
"""A domain number for the lock tests alone (they start no DDS participant)."""
USER = pwd.getpwuid(os.geteuid()).pw_name
REFUSAL_TAIL = "; not starting (set ROS_DOMAIN_ID to a free domain)"


def _wait(predicate, timeout_s=60.0, period_s=0.02):
    deadline = time.monotonic() + timeout_s
    while not predicate() and time.monotonic() < deadline:
        time.sleep(period_s)
    return predicate()


def _holder_process(domain, owner):
    """A child process holding `domain`'s lock as `owner`, once it has printed 'held'."""
    child = subprocess.Popen(
        [
            sys.executable,
            "-c",
            "import sys, time; from pliobot_control.lab.domain_lock import DomainLock; "
            "lock = DomainLock(int(sys.argv[1]), sys.argv[2]).acquire(); "
            "print('held', flush=True); time.sleep(120)",
            str(domain),
            owner,
        ],
        stdout=subprocess.PIPE,
        text=True,
    )
    assert child.stdout.readline().strip() == "held"
    return child


# ---------------------------------------------------------------- the domain lock


def test_a_held_domain_is_refused_naming_the_holder_its_pid_and_user():
    child = _holder_process(LOCK_DOMAIN, "pliobot-run square-trot")
    try:
        with pytest.raises(DomainInUse) as refused:
            DomainLock(LOCK_DOMAIN, "second").acquire()
        holder = DomainLock.holder(LOCK_DOMAIN)
    finally:
        child.kill()
        child.wait()
    assert str(refused.value) == (
        f"ROS_DOMAIN_ID {LOCK_DOMAIN} is in use by another graph: pliobot-run square-trot "
        f"(pid {child.pid}, user {USER})" + REFUSAL_TAIL
    )
    assert (holder.pid, holder.uid, holder.gid) == (child.pid, os.geteuid(), os.getegid())


def test_the_lock_goes_with_a_holder_killed_by_sigkill():
    child = _holder_process(LOCK_DOMAIN, "killed")
    assert DomainLock.holder(LOCK_DOMAIN).pid == child.pid
    child.kill()
    child.wait()
    lock = DomainLock(LOCK_DOMAIN, "next").acquire()  # the first try: no wait, no retry
    assert DomainLock.holder(LOCK_DOMAIN).pid == os.getpid()
    lock.release()
    assert DomainLock.holder(LOCK_DOMAIN) is None


@pytest.mark.parametrize("planted", ["nothing", "symlink", "directory"])
def test_the_lock_makes_no_file_and_leaves_the_old_path_alone(tmp_path, monkeypatch, planted):
    """The old lock was tempfile.gettempdir()/pliobot-ros-domain-N.lock, opened O_CREAT: a
    symlink there had its target truncated, a directory gave a traceback. The lock now touches
    no file: what is planted there stays as it is, and nothing appears in the folder."""
    temp = tmp_path / "tmp"
    temp.mkdir()
    monkeypatch.setattr(tempfile, "tempdir", str(temp))
    old = temp / f"pliobot-ros-domain-{LOCK_DOMAIN}.lock"
    target = tmp_path / "precious.txt"
    target.write_text("keep me\n")
    if planted == "symlink":
        old.symlink_to(target)
    elif planted == "directory":
        old.mkdir()
    before = sorted(os.listdir(temp))
    with DomainLock(LOCK_DOMAIN, "tester"):
        assert DomainLock.holder(LOCK_DOMAIN).description == "tester"
        assert sorted(os.listdir(temp)) == before
    assert sorted(os.listdir(temp)) == before
    assert target.read_text() == "keep me\n"
    assert os.path.lexists(old) == (planted != "nothing")
    if planted == "symlink":
        assert os.readlink(old) == str(target)
    if planted == "directory":
        assert old.is_dir() and not old.is_symlink() and os.listdir(old) == []


def test_a_silent_client_cannot_hang_the_holder_nor_a_stopped_holder_the_client():
    with DomainLock(LOCK_DOMAIN, "busy") as lock:
        silent = socket.socket(socket.AF_UNIX, socket.SOCK_STREAM)
        silent.connect(lock_address(LOCK_DOMAIN))  # connects, never reads, never closes
        assert DomainLock.holder(LOCK_DOMAIN).description == "busy"
        lock.release()  # returns although a client hangs on the socket
        silent.close()
    child = _holder_process(LOCK_DOMAIN, "stopped")
    child.send_signal(signal.SIGSTOP)  # connected to, it never answers
    deadline = time.monotonic() + 30.0
    while _state(child.pid) != "T" and time.monotonic() < deadline:
        time.sleep(0.005)  # a thread of the child may still answer until the stop takes hold
    assert _state(child.pid) == "T"
    try:
        with pytest.raises(DomainInUse) as refused:
            DomainLock(LOCK_DOMAIN, "second").acquire()
    finally:
        child.kill()
        child.wait()
    assert str(refused.value) == (
        f"ROS_DOMAIN_ID {LOCK_DOMAIN} is in use by another graph: a process that did not say "
        f"what it runs (pid {child.pid}, user {USER})" + REFUSAL_TAIL
    )


def _state(pid: int) -> str:
    """The process state letter of /proc/PID/stat (T: stopped)."""
    return stat_fields(pid)[STATE]


# ---------------------------------------------------------------- Fast DDS shared memory

SEG_A, SEG_B = "0123456789abcdef", "fedcba9876543210"


def _file(name, inode, uid=1000, regular=True, size=10):
    return ShmFile(name, inode, uid, size, regular)


def test_stale_groups_are_the_unlocked_unused_ones_of_this_user():
    files = [
        _file(f"fastrtps_{SEG_A}", 1),  # a dead process's segment and its lock
        _file(f"fastrtps_{SEG_A}_el", 2),
        _file(f"fastrtps_{SEG_B}", 3),  # a live one: its lock is held
        _file(f"fastrtps_{SEG_B}_el", 4),
        _file("fastrtps_0000000000000001", 5),  # a segment that lost its lock, unused
        _file("fastrtps_port7011", 6),  # a dead listener's port, its lock and mutex
        _file("fastrtps_port7011_el", 7),
        _file("sem.fastrtps_port7011_mutex", 8),
        _file("fastrtps_port7012", 9),  # a port without its lock: Fast DDS resets it
        _file("sem.fastrtps_port7012_mutex", 10),
        _file("fastrtps_port22911", 22),  # the same, of the domain held (62): stale
        _file("sem.fastrtps_port22911_mutex", 23),
        _file("fastrtps_port23150", 24),  # the next domain's first port: kept
        _file("fastrtps_port7013", 11),  # a port whose mutex a live process maps
        _file("fastrtps_port7013_sl", 12),
        _file("sem.fastrtps_port7013_mutex", 13),
        _file("fastrtps_1111111111111111", 14, uid=1001),  # another user's
        _file("fastrtps_1111111111111111_el", 15, uid=1001),
        _file("fastrtps_2222222222222222", 16, regular=False),  # a symlink planted there
        _file("fastrtps_2222222222222222_el", 17),
        _file(f"fastrtps_{SEG_A}.bak", 18),  # not Fast DDS's names
        _file("fastrtps_port123456_el", 19),
        _file("notmine_el", 20),
        _file("sem.fastrtps_port7014", 21),
    ]
    assert leftovers.domain_ports(62) == range(7400 + 250 * 62, 7400 + 250 * 63)
    stale = stale_shm_groups(files, in_use={4, 13}, uid=1000, own_ports=leftovers.domain_ports(62))
    assert [[f.name for f in group] for group in stale] == [
        ["fastrtps_port22911", "sem.fastrtps_port22911_mutex"],
        ["fastrtps_port7011", "sem.fastrtps_port7011_mutex", "fastrtps_port7011_el"],
        ["fastrtps_0000000000000001"],
        [f"fastrtps_{SEG_A}", f"fastrtps_{SEG_A}_el"],
    ]


_HOLDER = """
import fcntl, mmap, os, sys, time
d = sys.argv[1]
locked = os.open(os.path.join(d, "fastrtps_%s_el" % sys.argv[2]), os.O_RDONLY)
fcntl.flock(locked, fcntl.LOCK_EX)
mapped = open(os.path.join(d, "fastrtps_%s" % sys.argv[3]), "r+b")
view = mmap.mmap(mapped.fileno(), 0)
mapped.close()
opened = open(os.path.join(d, "fastrtps_port7021_el"), "rb")
print("holding", flush=True)
time.sleep(120)
"""


def test_reclaim_removes_only_stale_fastdds_files_and_holds_their_lock(tmp_path):
    """Stand-in files in a folder of their own, held by a real process as Fast DDS holds its
    own: a flock on a segment's lock, a mapped segment without a lock, an open port lock. What
    nobody holds goes; what is held, planted links and other names stay."""
    names = {
        f"fastrtps_{SEG_A}": 100,
        f"fastrtps_{SEG_A}_el": 0,
        f"fastrtps_{SEG_B}": 200,  # its lock is flocked
        f"fastrtps_{SEG_B}_el": 0,
        "fastrtps_3333333333333333": 300,  # lockless, mapped
        "fastrtps_4444444444444444": 400,  # lockless, unused
        "fastrtps_port7020": 50,
        "fastrtps_port7020_el": 0,
        "sem.fastrtps_port7020_mutex": 32,
        "fastrtps_port7021": 60,  # its lock is open
        "fastrtps_port7021_el": 0,
        "unrelated_el": 7,
        f"fastrtps_{SEG_A}.keep": 8,
    }
    for name, size in names.items():
        (tmp_path / name).write_bytes(b"\0" * size)
    outside = tmp_path.parent / f"{tmp_path.name}-target"
    outside.write_text("not in the folder\n")
    (tmp_path / "fastrtps_5555555555555555").symlink_to(outside)
    (tmp_path / "fastrtps_5555555555555555_el").write_bytes(b"")
    holder = subprocess.Popen(
        [sys.executable, "-c", _HOLDER, str(tmp_path), SEG_B, "3333333333333333"],
        stdout=subprocess.PIPE,
        text=True,
    )
    try:
        assert holder.stdout.readline().strip() == "holding"
        removed = leftovers.reclaim_shm(tmp_path)
        left = sorted(os.listdir(tmp_path))
    finally:
        holder.kill()
        holder.wait()
    gone = [
        f"fastrtps_{SEG_A}",
        f"fastrtps_{SEG_A}_el",
        "fastrtps_4444444444444444",
        "fastrtps_port7020",
        "fastrtps_port7020_el",
        "sem.fastrtps_port7020_mutex",
    ]
    assert removed == (len(gone), sum(names[n] for n in gone))
    expected = sorted(set(names) - set(gone) | {"fastrtps_5555555555555555"})
    assert left == sorted(expected + ["fastrtps_5555555555555555_el"])
    assert outside.read_text() == "not in the folder\n"


_NODE = """
import rclpy
from std_msgs.msg import String
rclpy.init()
node = rclpy.create_node("shm_probe")
publisher = node.create_publisher(String, "probe", 10)
node.create_subscription(String, "probe", lambda m: None, 10)
publisher.publish(String(data="x"))
rclpy.spin_once(node, timeout_sec=0.5)
print("up", flush=True)
while True:
    publisher.publish(String(data="x"))
    rclpy.spin_once(node, timeout_sec=0.1)
"""


def _shm_files_of(pid):
    """{name: inode} of the Fast DDS files in /dev/shm that process `pid` maps or has open."""
    paths = set()
    for line in Path(f"/proc/{pid}/maps").read_text().splitlines():
        fields = line.split(maxsplit=5)
        if len(fields) == 6 and fields[5].startswith(str(leftovers.SHM_DIR) + "/"):
            paths.add(fields[5])
    for fd in os.listdir(f"/proc/{pid}/fd"):
        try:
            paths.add(os.readlink(f"/proc/{pid}/fd/{fd}"))
        except OSError:
            pass
    found = {}
    for path in paths:
        name = os.path.basename(path)
        if path.startswith(str(leftovers.SHM_DIR) + "/") and leftovers.fastdds_group(name):
            try:
                found[name] = os.lstat(path).st_ino
            except OSError:
                pass
    return found


def _existing(files):
    """The (name, inode) pairs of `files` still in /dev/shm as they were."""
    out = set()
    for name, inode in files.items():
        try:
            if os.lstat(leftovers.SHM_DIR / name).st_ino == inode:
                out.add((name, inode))
        except FileNotFoundError:
            pass
    return out


def _reused_port(name):
    """Whether a port file's group lock is held now (a later process listens on that number)."""
    group = leftovers.fastdds_group(name)
    if group is None or group[0] != "port":
        return False
    for suffix in ("_el", "_sl"):
        try:
            fd = os.open(leftovers.SHM_DIR / f"fastrtps_port{group[1]}{suffix}", os.O_RDONLY)
        except OSError:
            continue
        try:
            fcntl.flock(fd, fcntl.LOCK_SH | fcntl.LOCK_NB)
        except OSError:
            return True
        finally:
            os.close(fd)
    return False


def _may_stay(name, domain):
    """Whether a file a killed process used may outlive the next run's reclaim: a port a later
    process listens on now, or another domain's port that lost its lock file (module docstring
    of leftovers: Fast DDS resets it)."""
    if _reused_port(name):
        return True
    kind, number, _ = leftovers.fastdds_group(name)
    lockless = not any(
        os.path.lexists(leftovers.SHM_DIR / f"fastrtps_port{number}{s}") for s in ("_el", "_sl")
    )
    return kind == "port" and lockless and int(number) not in leftovers.domain_ports(domain)


def _node(domain):
    env = {**os.environ, "ROS_DOMAIN_ID": str(domain)}
    node = subprocess.Popen(
        [sys.executable, "-c", _NODE], env=env, stdout=subprocess.PIPE, text=True
    )
    assert node.stdout.readline().strip() == "up"
    return node


def test_a_killed_nodes_shared_memory_is_reclaimed_and_a_live_nodes_is_not():
    """Two rclpy nodes on domains of their own (neither maps the other's segments); one killed
    by SIGKILL leaves its Fast DDS files; the reclaim removes them and nothing of the live one."""
    live = _node(171)
    killed = _node(172)
    try:
        live_files, killed_files = _shm_files_of(live.pid), _shm_files_of(killed.pid)
        killed.kill()
        killed.wait()
        left = _existing(killed_files)
        own = {name for name in killed_files if leftovers.fastdds_group(name)[0] == "segment"}
        assert len(own) == 2 and own <= {name for name, _ in left}  # the segment and its lock
        # (nobody else had the killed node's segment open: it is the only node of its domain)
        count, size = leftovers.reclaim_shm()
        after = _existing(killed_files)
        assert live.poll() is None
        assert _existing(live_files) == set(live_files.items())  # the live node's, all kept
    finally:
        for node in (live, killed):
            node.kill()
            node.wait()
    assert count >= len(left) - len(after) > 0 and size > 0
    assert not [name for name, _ in after if not _may_stay(name, 172)], after


# ---------------------------------------------------------------- run folders


def test_stale_run_dirs_are_dead_processes_real_folders_of_this_user():
    starts = {11: 500, 12: 600}  # the live processes and their start times
    entries = [
        ("pliobot-run-10-400-abcd_123", True, 1000),  # dead
        ("pliobot-run-11-500-abcdefgh", True, 1000),  # alive
        ("pliobot-run-12-599-abcdefgh", True, 1000),  # pid 12 reused by a later process
        ("pliobot-run-10-400-zzzzzzzz", False, 1000),  # a symlink or a file
        ("pliobot-run-10-400-yyyyyyyy", True, 1001),  # another user's
        ("pliobot-run-10-400-yyyyyyyy.bak", True, 1000),
        ("pliobot-run-abcdefgh", True, 1000),  # the old unnamed form: its owner is unknown
        ("other-10-400-abcdefgh", True, 1000),
    ]
    assert stale_run_dirs(entries, 1000, starts.get) == [
        "pliobot-run-10-400-abcd_123",
        "pliobot-run-12-599-abcdefgh",
    ]


def test_a_run_folder_is_named_after_its_process(tmp_path):
    folder = leftovers.make_run_dir(str(tmp_path))
    pid, start = folder.name.split("-")[2:4]
    assert (int(pid), int(start)) == (os.getpid(), leftovers.process_start(os.getpid()))
    assert leftovers.reclaim_run_dirs(str(tmp_path)) == (0, 0)  # its process is alive
    assert folder.is_dir()


def _scenario(tmp_path, name, duration_s):
    path = tmp_path / f"{name}.yaml"
    path.write_text(
        yaml.safe_dump(
            {
                "duration_s": duration_s,
                "controller": {"gait": "trot", "trajectory": "quintic"},
                "mission": {"mode": "yaw_schedule", "yaw_schedule_deg": [[0.0, 0.0]]},
            }
        )
    )
    return path


def _cmdline(pid):
    try:
        return Path(f"/proc/{pid}/cmdline").read_bytes().replace(b"\0", b" ").decode()
    except OSError:
        return ""


@pytest.mark.parametrize("victim", ["controller", "runner"])
def test_what_a_killed_run_leaves_the_next_run_reclaims(tmp_path, victim):
    """`pliobot-run --processes` with its controller, or itself, killed by SIGKILL: its Fast
    DDS files (and, for the runner, its temporary folder) stay behind; the next run reclaims
    them and says so in one line. Counted in /dev/shm and in the temporary folder."""
    temp = tmp_path / "tmp"
    temp.mkdir()
    env = {**os.environ, "TMPDIR": str(temp), "PYTHONUNBUFFERED": "1"}
    run = subprocess.Popen(
        [str(RUN), str(_scenario(tmp_path, "long", 60.0)), "--processes"],
        env=env,
        stdout=subprocess.PIPE,
        stderr=subprocess.DEVNULL,
        text=True,
    )
    try:
        for line in run.stdout:  # the first progress line: every node runs
            if "long: sim time" in line:
                break
        threading.Thread(target=run.stdout.read, daemon=True).start()  # drained from now on
        children = descendants(run.pid)
        controller = [p for p in children if "pliobot_control.controller_node" in _cmdline(p)]
        target = run.pid if victim == "runner" else controller[0]
        files = _shm_files_of(target)
        folders = os.listdir(temp)
        os.kill(target, signal.SIGKILL)
        if victim == "controller":
            run.wait(timeout=120)  # the runner names it and stops the others
        else:
            run.wait(timeout=10)
            assert _wait(lambda: not any(os.path.exists(f"/proc/{p}") for p in children))
    finally:
        if run.poll() is None:
            run.kill()
    assert len(folders) == 1 and folders[0].startswith(f"pliobot-run-{run.pid}-"), folders
    # What the next run must reclaim: the victim's files still there (Fast DDS removes a dead
    # process's segment itself only if a live one had it open and noticed), but those _may_stay
    reclaimable = [n for n, _ in _existing(files) if not _may_stay(n, DOMAIN)]
    assert reclaimable, files
    assert sorted(os.listdir(temp)) == (folders if victim == "runner" else [])
    after_run = subprocess.run(
        [str(RUN), str(_scenario(tmp_path, "next", 0.3))],
        env=env,
        capture_output=True,
        text=True,
        timeout=300,
    )
    assert after_run.returncode == 0, after_run.stdout + after_run.stderr
    lines = [
        line
        for line in after_run.stderr.splitlines()
        if line.startswith("pliobot-run: reclaimed what killed processes left: ")
    ]
    assert len(lines) == 1, after_run.stderr
    assert "Fast DDS shared-memory files" in lines[0]
    assert ("1 run folder" in lines[0]) == (victim == "runner")
    assert os.listdir(temp) == []
    assert not [n for n in reclaimable if os.path.lexists(leftovers.SHM_DIR / n)]
    assert not [n for n, _ in _existing(files) if not _may_stay(n, DOMAIN)]
