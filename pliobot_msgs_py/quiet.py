"""Silence a block's output at the file-descriptor level, C libraries' printf included.

    with quiet_fds():            # descriptors 1 and 2 to os.devnull inside
        import pybullet

Python's own redirections (contextlib.redirect_stdout) replace sys.stdout only; a C library
writes to the descriptors. This points them at os.devnull (os.dup / os.dup2, Python's os module
documentation), flushing Python's streams before and C's stdio buffers (libc fflush(NULL)) before
restoring them, so nothing printed inside comes out later and nothing printed outside is lost.
No ROS here (base layer).
"""

from __future__ import annotations

import contextlib
import ctypes
import os
import sys


def _flush_c_streams() -> None:
    try:
        ctypes.CDLL(None).fflush(None)
    except (OSError, AttributeError):
        pass


@contextlib.contextmanager
def quiet_fds(fds=(1, 2)):
    """Descriptors `fds` to os.devnull inside the block (C-level output included)."""
    for stream in (sys.stdout, sys.stderr):
        try:
            stream.flush()
        except (AttributeError, ValueError, OSError):
            pass
    _flush_c_streams()
    saved = []
    devnull = os.open(os.devnull, os.O_WRONLY)
    try:
        for fd in fds:
            try:
                saved.append((fd, os.dup(fd)))
            except OSError:  # a descriptor that is not open: nothing to hide
                continue
            os.dup2(devnull, fd)
        yield
    finally:
        _flush_c_streams()
        for fd, copy in saved:
            os.dup2(copy, fd)
            os.close(copy)
        os.close(devnull)
