"""One PLioBot graph per ROS_DOMAIN_ID on this host, held by a socket that names its holder.

    with DomainLock(domain, "pliobot-run square-trot"):   # DomainInUse when another holds it
        ...run the graph...
    DomainLock.holder(domain)   # Holder(pid, uid, description) of the run holding it, or None

The lock is a Linux abstract-namespace Unix socket, address b"\\0pliobot-ros-domain-N" (unix(7),
"Abstract sockets"): bound is held, and the kernel unbinds it when the holding process dies, by
any signal, SIGKILL included. It has no file at all, so there is nothing to leave behind, to
follow, to truncate or to squat with a symlink or a directory (the lock this replaces was a
predictable `pliobot-ros-domain-N.lock` in world-writable /tmp, opened with O_CREAT: a symlink
there made a root run truncate its target, a directory gave a traceback, and every domain ever
used left its file). Why not a file in a per-user runtime directory: a DDS domain is host-wide,
not per user (every user's participants on domain N see each other), so a second user's graph
on the same domain really does collide with the first; a per-user lock would let it start.

The holder is named, not guessed: it listens on the socket, and a refused runner connects and
reads the holder's pid, uid and gid from the kernel (SO_PEERCRED, unix(7)); the holder also
sends a one-line description of its run (its `owner`), which the refused runner shows sanitised
and shortened. A daemon thread of the holder accepts, sends that line without waiting and
closes, so a client that connects and never reads cannot hang the holder; a client gives up
reading after HOLDER_TIMEOUT_S, so a stopped or silent holder cannot hang the refused run (it
is then named by pid and user alone). Anyone on the host can bind the name (a DDS domain has
no owner either); the refusal names who did. The socket is close-on-exec (PEP 446), so the
graph's node processes do not inherit it and the lock ends with the process that took it.
Abstract sockets belong to a network namespace: a run in another network namespace (a
container with its own network) does not see this lock, nor, on LOCALHOST discovery, the graph.
"""

from __future__ import annotations

import errno
import pwd
import select
import socket
import struct
import threading
import time

HOLDER_TIMEOUT_S = 1.0
"""Wall time a refused runner waits for the holder's description (connect and read), s."""
DESCRIPTION_MAX_CHARS = 200
"""The holder's description is shown up to this many characters (it comes from another process)."""
ACQUIRE_ATTEMPTS = 3
"""Binds tried before a refusal: a holder that refuses connections (it is exiting, or has bound
but not yet listens) may free the domain a moment later."""
ACQUIRE_RETRY_S = 0.05
"""Wall time between those binds, s."""
_PEERCRED = struct.Struct("3i")  # struct ucred {pid_t pid; uid_t uid; gid_t gid;} (unix(7))


class DomainInUse(RuntimeError):
    """Another graph runs on this ROS_DOMAIN_ID; the message names the domain and what holds it."""


def lock_address(domain: int) -> bytes:
    """The abstract-namespace address of the lock of `domain` (a leading NUL: no file)."""
    return b"\0pliobot-ros-domain-%d" % domain


def _user_name(uid: int) -> str:
    try:
        return pwd.getpwuid(uid).pw_name
    except KeyError:
        return f"uid {uid}"


def _printable(raw: bytes) -> str:
    text = raw.decode("utf-8", "replace").strip()
    text = "".join(c if c.isprintable() else "?" for c in text)
    if len(text) > DESCRIPTION_MAX_CHARS:
        text = text[: DESCRIPTION_MAX_CHARS - 3] + "..."
    return text


class Holder:
    """Who holds a domain: `pid` (0 when in another PID namespace), `uid`, `gid` from the kernel,
    `description` as the holder gave it (sanitised; "" when it said nothing in time)."""

    def __init__(self, pid: int, uid: int, gid: int, description: str):
        self.pid, self.uid, self.gid, self.description = pid, uid, gid, description

    def __str__(self) -> str:
        what = self.description or "a process that did not say what it runs"
        pid = f"pid {self.pid}" if self.pid > 0 else "pid unknown (another PID namespace)"
        return f"{what} ({pid}, user {_user_name(self.uid)})"


class DomainLock:
    """The lock of one ROS_DOMAIN_ID on this host, for the graph's life (module docstring).
    DDS discovery of another graph can take seconds (its participants announce themselves about
    every 3 s); the lock answers at once."""

    def __init__(self, domain: int, owner: str):
        self.domain = domain
        self.owner = owner
        self._listener: socket.socket | None = None
        self._wake: tuple[socket.socket, socket.socket] | None = None
        self._thread: threading.Thread | None = None

    @staticmethod
    def holder(domain: int) -> Holder | None:
        """Who holds `domain`'s lock, or None when nobody answers on it."""
        client = socket.socket(socket.AF_UNIX, socket.SOCK_STREAM)
        client.settimeout(HOLDER_TIMEOUT_S)
        try:
            client.connect(lock_address(domain))
            pid, uid, gid = _PEERCRED.unpack(
                client.getsockopt(socket.SOL_SOCKET, socket.SO_PEERCRED, _PEERCRED.size)
            )
            chunks, size = [], 0
            deadline = time.monotonic() + HOLDER_TIMEOUT_S
            try:
                while size <= 4 * DESCRIPTION_MAX_CHARS:
                    client.settimeout(max(deadline - time.monotonic(), 1e-3))
                    chunk = client.recv(4 * DESCRIPTION_MAX_CHARS)
                    if not chunk:
                        break
                    chunks.append(chunk)
                    size += len(chunk)
            except OSError:  # timed out or reset: named by the kernel's credentials alone
                pass
            return Holder(pid, uid, gid, _printable(b"".join(chunks).split(b"\n")[0]))
        except OSError:  # nobody listens (ECONNREFUSED), or the holder is gone
            return None
        finally:
            client.close()

    def acquire(self) -> DomainLock:
        """Take the lock, or raise DomainInUse naming its holder."""
        for attempt in range(ACQUIRE_ATTEMPTS):
            listener = socket.socket(socket.AF_UNIX, socket.SOCK_STREAM)
            try:
                listener.bind(lock_address(self.domain))
            except OSError as error:
                listener.close()
                if error.errno != errno.EADDRINUSE:
                    raise
                holder = self.holder(self.domain)
                if holder is not None:
                    raise DomainInUse(
                        f"ROS_DOMAIN_ID {self.domain} is in use by another graph: {holder}; "
                        "not starting (set ROS_DOMAIN_ID to a free domain)"
                    ) from None
                if attempt + 1 < ACQUIRE_ATTEMPTS:
                    time.sleep(ACQUIRE_RETRY_S)
                continue
            listener.listen(socket.SOMAXCONN)
            listener.setblocking(False)
            self._listener = listener
            self._wake = socket.socketpair()
            line = (self.owner.replace("\n", " ") + "\n").encode("utf-8", "replace")
            self._thread = threading.Thread(
                target=self._serve, args=(listener, self._wake[1], line), daemon=True
            )
            self._thread.start()
            return self
        raise DomainInUse(
            f"ROS_DOMAIN_ID {self.domain} is in use by another graph: a process that holds its "
            "lock and does not answer; not starting (set ROS_DOMAIN_ID to a free domain)"
        )

    @staticmethod
    def _serve(listener: socket.socket, wake: socket.socket, line: bytes) -> None:
        """Answer each connection with `line`, never waiting on the client, until woken."""
        while True:
            ready, _, _ = select.select([listener, wake], [], [])
            if wake in ready:
                return
            try:
                connection, _ = listener.accept()
            except OSError:  # gone from the queue meanwhile (the client left)
                continue
            try:
                connection.setblocking(False)
                connection.send(line)  # one short line: fits the socket buffer, or is dropped
            except OSError:
                pass
            finally:
                connection.close()

    def release(self) -> None:
        """Give the lock back (dying does too); a lock not held is left as it is."""
        if self._listener is None:
            return
        self._wake[0].send(b"x")
        self._thread.join()
        for sock in (self._listener, *self._wake):
            sock.close()
        self._listener = self._wake = self._thread = None

    def __enter__(self):
        return self.acquire()

    def __exit__(self, *_):
        self.release()
