"""What a path that is not a regular file is, in a reader's words, for one-line refusals.

    file_kind(os.lstat(path).st_mode)   # 'a FIFO', 'a directory', ...; None for a regular file

Every reader and writer of the project's files (parameter files and scenarios, recordings, the
recorder's target) checks a path's type before it opens it, so a FIFO never blocks and a device
is never written: each says what it found with this one table.
"""

from __future__ import annotations

import stat

_KINDS = (
    (stat.S_ISDIR, "a directory"),
    (stat.S_ISLNK, "a symbolic link"),
    (stat.S_ISFIFO, "a FIFO"),
    (stat.S_ISSOCK, "a socket"),
    (stat.S_ISCHR, "a character device"),
    (stat.S_ISBLK, "a block device"),
)


def file_kind(mode: int) -> str | None:
    """What a file of `mode` (st_mode) is, if it is not a regular file ('a FIFO'); None if it
    is one."""
    if stat.S_ISREG(mode):
        return None
    return next((name for test, name in _KINDS if test(mode)), "not a regular file")
