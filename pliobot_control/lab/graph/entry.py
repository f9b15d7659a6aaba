"""`pliobot-run`'s entry point: the stop signals are caught before anything heavy is imported.

Importing the runner (rclpy, pybullet, numba's kernels) takes about a second; a SIGINT in that
window would end the command with a KeyboardInterrupt traceback. So the console script imports
this module, which notes a stop signal (SIGHUP, SIGINT, SIGTERM) from its first lines, before it
imports `cli`, and `main` hands `cli.main` the signals noted: the run then stops at once, in its
usual words and with its usual status (128 + N).
"""

from __future__ import annotations

import signal
import sys

from pliobot_msgs_py.names import STOP_SIGNALS

_STOPS: list[int] = []
for _sig in STOP_SIGNALS:
    signal.signal(_sig, lambda signum, _frame: _STOPS.append(signum))

from pliobot_control.lab.graph import cli  # noqa: E402  (after the handlers, on purpose)


def main(argv=None) -> int:
    return cli.main(argv, stop=_STOPS)


if __name__ == "__main__":
    sys.exit(main())
