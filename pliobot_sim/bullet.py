"""pybullet, imported and connected without its start-up banner.

    from pliobot_sim.bullet import pb, connect
    client = connect(pb.DIRECT)           # a pybullet_utils BulletClient

pybullet's C code prints `pybullet build time: ...` when the module is imported and `argv[0]=` when
a client connects, with printf to the process's file descriptors, not through Python's
sys.stdout (bulletphysics/bullet3 issues 3131, 4514; pull request 3192 moved the build line to
stderr), so neither `contextlib.redirect_stdout` nor a logging setting reaches them.
pliobot_msgs_py.quiet.quiet_fds points descriptors 1 and 2 at os.devnull for the duration (os.dup /
os.dup2, Python's os module documentation), flushing Python's streams before and C's stdio buffers
(libc fflush(NULL)) before they are restored, so nothing printed inside comes out later and nothing
printed outside is lost. Every engine module imports pybullet from here, so the first import,
whichever module makes it, is the silenced one.
"""

from __future__ import annotations

from pliobot_msgs_py.quiet import quiet_fds

with quiet_fds():
    import pybullet as pb  # noqa: E402  (the build-time banner, hidden)
    from pybullet_utils import bullet_client  # noqa: E402


def connect(mode: int, options: str = ""):
    """A BulletClient of `mode` (pb.DIRECT, pb.GUI), its `argv[0]=` line hidden."""
    with quiet_fds():
        return bullet_client.BulletClient(connection_mode=mode, options=options)


__all__ = ["pb", "bullet_client", "connect", "quiet_fds"]
