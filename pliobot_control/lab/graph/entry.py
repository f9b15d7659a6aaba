"""`pliobot-run`'s entry point: the stop signals are caught before anything heavy is imported.

Importing the runner (rclpy, pybullet, numba's kernels) takes about a second; a SIGINT in that
window would end the command with a KeyboardInterrupt traceback. So the console script calls
`main` here, which notes a stop signal (SIGHUP, SIGINT, SIGTERM) from its first instant, then
imports `cli` and hands it the signals noted: the run then stops at once, in its usual words
and with its usual status (128 + N).
"""

from __future__ import annotations

import signal
import sys

from pliobot_msgs_py.names import STOP_SIGNALS


def main(argv=None) -> int:
    stop: list[int] = []
    for sig in STOP_SIGNALS:
        signal.signal(sig, lambda signum, _frame: stop.append(signum))
    from pliobot_control.lab.graph import cli

    return cli.main(argv, stop=stop)


if __name__ == "__main__":
    sys.exit(main())
