"""The `main()` every node executable shares (the ros2/demos `talker.py` pattern, once)."""

from __future__ import annotations

import re
import signal
import sys
from typing import Callable

import rclpy
from rclpy.signals import SignalHandlerOptions
from rclpy.executors import ExternalShutdownException
from rclpy.experimental import EventsExecutor


def wants_help(argv) -> bool:
    """-h or --help among the arguments before --ros-args."""
    own = list(argv)[:list(argv).index("--ros-args")] if "--ros-args" in argv else list(argv)
    return any(a in ("-h", "--help") for a in own)


def help_text(prog: str, doc: str, parameters: dict | None = None) -> str:
    """Usage, the node's docstring and its parameters (name, range, sentence)."""
    lines = [f"usage: {prog} [-h] [--ros-args [--params-file FILE] [-p NAME:=VALUE] ...]", ""]
    lines += [line.rstrip() for line in (doc or "").strip().splitlines()]
    if parameters:
        lines += ["", "parameters (values from config/*.yaml; override with --params-file or -p):"]
        for name, spec in sorted(parameters.items()):
            bound = spec.range_text()
            lines.append(f"  {name}{' ' + bound if bound else ''}: {spec.description}")
    lines += ["", "Exit status: 0 stopped or done, 2 a parameter or start-up error (one line), "
                  "the sim 1 when it diverged and 8 when its ROS_DOMAIN_ID is in use."]
    return "\n".join(lines)


def _rcl_message(error: Exception) -> str:
    """An rcl error as one line, without rcl's source locations (', at /project/src/...')."""
    text = " ".join(str(error).split())
    return re.sub(r",? at /\S+:\d+", "", text)


def run_node(make_node: Callable[[], object], prog: str, args=None, doc: str = "",
             parameters: Callable[[], dict] | None = None) -> None:
    """Init, build the node, spin until SIGINT/SIGTERM or shutdown, drain, then clean up.

    The node spins on an EventsExecutor: in lockstep every tick is a chain of callbacks across
    processes, and it dispatches them about five times faster than the SingleThreadedExecutor
    here (docs/design.md section 2).

    `-h`/`--help` (before `--ros-args`) prints usage, `doc` and the node's `parameters()`
    ({name: Spec}) and exits 0 without starting anything. A configuration error (any ValueError
    or OSError raised while building the node: ParameterError, ScenarioError, an unwritable
    output path; or rcl refusing the arguments, e.g. an unreadable --params-file) ends the
    process with status 2 and one line naming the parameter or file.

    A node ends its own process by setting `exit_status` (the sim at its duration: 0); its
    `flush()`, if it has one, runs first (every reader acknowledges the last messages). On a
    stop signal the node's `on_stop()` (its input summary) runs, then `drain(executor)` (the
    recorder), and the process exits 0.
    """
    argv = sys.argv[1:] if args is None else list(args)
    if wants_help(argv):
        print(help_text(prog, doc, parameters() if parameters else None))
        raise SystemExit(0)
    # Our own SIGINT/SIGTERM handlers (rclpy's would shut the context down at once): a stop
    # ends the spin loop, then a node with `drain(executor)` (the recorder) takes what already
    # reached it before it is destroyed.
    try:
        rclpy.init(args=args, signal_handler_options=SignalHandlerOptions.NO)
    except RuntimeError as error:     # RCLError: an unreadable --params-file, a bad -p, ...
        print(f"{prog}: cannot start: {_rcl_message(error)}", file=sys.stderr)
        raise SystemExit(2) from None
    stop = []
    previous = {sig: signal.signal(sig, lambda signum, frame: stop.append(signum))
                for sig in (signal.SIGINT, signal.SIGTERM)}
    node = None
    executor = None
    exit_status = None
    try:
        node = make_node()
        executor = EventsExecutor()
        executor.add_node(node)
        while rclpy.ok() and not stop and getattr(node, "exit_status", None) is None:
            executor.spin_once(timeout_sec=0.1)
        if stop and hasattr(node, "on_stop"):   # its last word: the input summary
            node.on_stop()
        if stop and hasattr(node, "drain"):
            node.drain(executor)
        exit_status = None if stop else getattr(node, "exit_status", None)
        if exit_status is not None and hasattr(node, "flush"):
            node.flush(executor)
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    except (ValueError, OSError) as error:
        if node is not None:
            raise
        print(f"{prog}: {error}", file=sys.stderr)
        raise SystemExit(2) from None
    except RuntimeError:
        # SIGINT/SIGTERM can shut the context down while the executor is building its wait
        # set; rclpy then raises RCLError ("context is not valid") instead of
        # ExternalShutdownException. That is a normal stop; anything else is re-raised.
        if rclpy.ok():
            raise
    finally:
        if executor is not None:
            executor.shutdown()
        if node is not None:
            node.destroy_node()
        rclpy.try_shutdown()
        for sig, handler in previous.items():
            signal.signal(sig, handler)
    if exit_status:
        raise SystemExit(exit_status)


def destroyed_if_init_fails(cls):
    """Class decorator for a Node subclass: a constructor that raises (a refused parameter, an
    unwritable file) destroys the half-built node before the error goes on, so its name does not
    linger on the domain (where the next graph would take it for a second one)."""
    init = cls.__init__

    def __init__(self, *args, **kwargs):
        try:
            init(self, *args, **kwargs)
        except BaseException:
            try:
                self.destroy_node()
            except Exception:   # noqa: BLE001  (it may not have got as far as a node)
                pass
            raise

    __init__.__doc__ = init.__doc__
    cls.__init__ = __init__
    return cls
