"""The `main()` every node executable shares (the ros2/demos `talker.py` pattern, once), and its
`--help`: what the node does, its topics and its parameters, from the declarations.

    def main(args=None):
        run_node(SimNode, "pliobot-sim", NodeHelp(DESCRIPTION, "sim", parameter_specs,
                                                  default_parameters), args)
"""

from __future__ import annotations

import dataclasses
import re
import signal
import sys
import textwrap
from collections.abc import Callable, Mapping
from typing import Any

import rclpy
from rclpy.exceptions import ParameterException
from rclpy.executors import ExternalShutdownException
from rclpy.experimental import EventsExecutor
from rclpy.qos import HistoryPolicy, QoSProfile
from rclpy.signals import SignalHandlerOptions

from pliobot_msgs_py.names import STOP_SIGNALS
from pliobot_msgs_py.params import ParameterError, Spec
from pliobot_msgs_py.ros import contract
from pliobot_msgs_py.ros.senders import reader_qos
from pliobot_msgs_py.units import unit_of
from pliobot_msgs_py.yaml_files import check_params_files

START_ERROR_STATUS = 2
"""The exit status of a parameter or start-up error (one line names it; nothing started)."""
EXIT_STATUSES = {
    0: "stopped by SIGHUP, SIGINT or SIGTERM",
    START_ERROR_STATUS: "a parameter or start-up error, named in one line; nothing started",
}
"""The exit statuses every node executable shares (`NodeHelp.exit_statuses` adds its own)."""
HELP_WIDTH = 100
"""The column --help wraps its text at."""
USAGE = "usage: {prog} [-h] [--ros-args [--params-file FILE] [-p NAME:=VALUE] ...]"


@dataclasses.dataclass(frozen=True)
class NodeHelp:
    """What a node executable's `--help` says (`help_text`): `description`, a few lines for a
    user; the topics of its `role` in the contract (contract.published_by, contract.READS), each
    subscription with the QoS `reader_qos(topic)` it asks for; the parameters `parameters()`
    ({dotted name: Spec}) with their defaults `defaults()`; its own `exit_statuses` beside the
    shared ones (EXIT_STATUSES)."""

    description: str
    role: str
    parameters: Callable[[], Mapping[str, Spec]]
    defaults: Callable[[], Mapping[str, Any]]
    exit_statuses: Mapping[int, str] = dataclasses.field(default_factory=dict)
    reader_qos: Callable[[contract.Topic], QoSProfile] = reader_qos


def wants_help(argv) -> bool:
    """-h or --help among the arguments before --ros-args."""
    own = list(argv)[: list(argv).index("--ros-args")] if "--ros-args" in argv else list(argv)
    return any(a in ("-h", "--help") for a in own)


def qos_text(qos: QoSProfile) -> str:
    """A QoS profile as a reader writes it: 'reliable, transient local, keep last 1'."""
    history = (
        f"keep last {qos.depth}"
        if qos.history == HistoryPolicy.KEEP_LAST
        else qos.history.name.lower().replace("_", " ")
    )
    return ", ".join(
        (
            qos.reliability.name.lower().replace("_", " "),
            qos.durability.name.lower().replace("_", " "),
            history,
        )
    )


def value_text(value: Any) -> str:
    """A parameter value as a parameter file writes it: true, 0.0001, "out/run.mcap", [a, b]."""
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, str):
        return f'"{value}"'
    if isinstance(value, (list, tuple)):
        return "[" + ", ".join(value_text(v) for v in value) + "]"
    return repr(value)


def _entry(head: str, body: str) -> list[str]:
    """A help entry: `head` at two spaces, `body` wrapped below it at six."""
    lines = textwrap.wrap(
        head, HELP_WIDTH, initial_indent="  ", subsequent_indent="      ", break_on_hyphens=False
    )
    if body:
        lines += textwrap.wrap(
            body,
            HELP_WIDTH,
            initial_indent="      ",
            subsequent_indent="      ",
            break_on_hyphens=False,
        )
    return lines


def topic_lines(topic: contract.Topic, qos: QoSProfile) -> list[str]:
    """A topic's help entry: name, type and QoS, then the contract's note on it."""
    return _entry(f"{topic.name}  {topic.type_name}; {qos_text(qos)}", topic.note)


def parameter_lines(name: str, spec: Spec, default: Any) -> list[str]:
    """A parameter's help entry: name, unit, allowed values and default, then its sentence."""
    facts = [
        f"{label}: {fact}"
        for label, fact in (("unit", unit_of(name)), ("allowed", spec.range_text()))
        if fact
    ]
    facts.append(f"default: {value_text(default)}")
    return _entry(f"{name}  {'; '.join(facts)}", spec.description)


def help_text(prog: str, node: NodeHelp) -> str:
    """The node's --help: usage, description, topics, parameters and exit statuses (NodeHelp)."""
    lines = [USAGE.format(prog=prog), "", *node.description.strip().splitlines(), ""]
    lines.append("topics published (name  type; QoS):")
    for topic in contract.published_by(node.role):
        lines += topic_lines(topic, topic.qos)
    lines += ["", "topics subscribed (name  type; the QoS this node asks for):"]
    for topic in contract.READS[node.role]:
        lines += topic_lines(topic, node.reader_qos(topic))
    defaults = node.defaults()
    lines += [
        "",
        "parameters (defaults from config/*.yaml; set with --ros-args -p NAME:=VALUE "
        "or --params-file FILE):",
    ]
    for name, spec in node.parameters().items():
        lines += parameter_lines(name, spec, defaults[name])
    lines += ["", "exit status:"]
    for status, meaning in sorted({**EXIT_STATUSES, **node.exit_statuses}.items()):
        lines += textwrap.wrap(
            f"{status:<3} {meaning}", HELP_WIDTH, initial_indent="  ", subsequent_indent="      "
        )
    return "\n".join(line.rstrip() for line in lines)


def _rcl_message(error: Exception) -> str:
    """An rcl error as one line, without rcl's source locations (', at /project/src/...')."""
    text = " ".join(str(error).split())
    return re.sub(r",? at /\S+:\d+", "", text)


def run_node(make_node: Callable[[], object], prog: str, node_help: NodeHelp, args=None) -> None:
    """Init, build the node, spin until SIGHUP/SIGINT/SIGTERM or shutdown, drain, then clean up.

    The node spins on an EventsExecutor: in lockstep every tick is a chain of callbacks across
    processes, and it dispatches them about five times faster than the SingleThreadedExecutor
    here (docs/design.md section 2).

    `-h`/`--help` (before `--ros-args`) prints `help_text(prog, node_help)` and exits 0 without
    initialising rclpy. A configuration error (any ValueError or OSError raised while building
    the node: ParameterError, ScenarioError, an unwritable output path; or rcl refusing the
    arguments, e.g. an unreadable --params-file) ends the process with START_ERROR_STATUS and one
    line naming the parameter or file.

    A node ends its own process by setting `exit_status` (the sim at its duration: 0); its
    `flush()`, if it has one, runs first (every reader acknowledges the last messages). On a
    stop signal the node's `on_stop()` (its input summary) runs, then `drain(executor)` (the
    recorder), and the process exits 0.
    """
    argv = sys.argv[1:] if args is None else list(args)
    if wants_help(argv):
        try:
            text = help_text(prog, node_help)
        except ParameterError as error:  # the config files cannot be read
            print(f"{prog}: {error}", file=sys.stderr)
            raise SystemExit(START_ERROR_STATUS) from None
        print(text)
        raise SystemExit(0)
    # Our own SIGINT/SIGTERM handlers (rclpy's would shut the context down at once): a stop
    # ends the spin loop, then a node with `drain(executor)` (the recorder) takes what already
    # reached it before it is destroyed.
    try:
        check_params_files(argv)  # before rcl, whose reader blocks on a FIFO
    except ParameterError as error:
        print(f"{prog}: cannot start: {error}", file=sys.stderr)
        raise SystemExit(START_ERROR_STATUS) from None
    try:
        rclpy.init(args=args, signal_handler_options=SignalHandlerOptions.NO)
    except RuntimeError as error:  # RCLError: an unreadable --params-file, a bad -p, ...
        print(f"{prog}: cannot start: {_rcl_message(error)}", file=sys.stderr)
        raise SystemExit(START_ERROR_STATUS) from None
    stop = []
    previous = {
        sig: signal.signal(sig, lambda signum, frame: stop.append(signum)) for sig in STOP_SIGNALS
    }
    # A runner starts its nodes with these blocked (start_nodes): one that came while this
    # process imported its modules is delivered now, to the handler, and stops the node.
    signal.pthread_sigmask(signal.SIG_UNBLOCK, STOP_SIGNALS)
    node = None
    executor = None
    exit_status = None
    try:
        node = make_node()
        executor = EventsExecutor()
        executor.add_node(node)
        while rclpy.ok() and not stop and getattr(node, "exit_status", None) is None:
            executor.spin_once(timeout_sec=0.1)
        if stop and hasattr(node, "on_stop"):  # its last word: the input summary
            node.on_stop()
        if stop and hasattr(node, "drain"):
            node.drain(executor)
        exit_status = None if stop else getattr(node, "exit_status", None)
        if exit_status is not None and hasattr(node, "flush"):
            node.flush(executor)
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    except (ValueError, OSError, ParameterException) as error:
        if node is not None:
            raise
        # rclpy's own (use_sim_time: "true" in a params file) carries its own words, in one line
        print(f"{prog}: {' '.join(str(error).split())}", file=sys.stderr)
        raise SystemExit(START_ERROR_STATUS) from None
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
            except Exception:  # noqa: BLE001  (it may not have got as far as a node)
                pass
            raise

    __init__.__doc__ = init.__doc__
    cls.__init__ = __init__
    return cls
