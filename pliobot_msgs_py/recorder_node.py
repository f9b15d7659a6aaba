"""`pliobot-record`: the contract's topics into an MCAP file, without deserialising.

Profile `ros2`, `ros2msg` schemas, `cdr` messages, as rosbag2 writes them, so the file opens
in Foxglove and decodes with `mcap_ros2`. Log and publish time are sim time: the stamp read
from the message's leading Time (Header.stamp or Clock.clock; 0 included, tick 0's), or, for
unstamped messages (Float64), the latest sim time seen. Only the graph's own publishers are
recorded (pliobot_msgs_py.ros.senders); a foreign one is counted and named on /diagnostics.
The file is finished on completion, SIGINT and SIGTERM: a signal ends the spin, `drain` takes
the messages already queued in this process, then `destroy_node` finishes the file
(pliobot_msgs_py.ros.node_main).

Nothing is lost (docs/design.md section 6, recording): the recorder publishes on
`/pliobot/recorded` the sim time of the last tick of which it holds every message of the
awaited per-tick topics (`node.await_topics`), at least every `PROGRESS_TICKS` ticks and within
`PROGRESS_PERIOD_S` of wall time, and the sim steps at most `node.recorder_window_ticks` (50)
ahead of it. Every writer keeps the last 100 samples for a reader that has not acknowledged
them, and this reader keeps 10,000, so no sample can be dropped before it is written, however
long the recorder is descheduled: the run waits for it instead.

The file is written as a temporary beside `node.output_path` and renamed onto it only once
finished (pliobot_msgs_py.mcap_target, docs/recording.md): a recorder killed at any moment leaves
the path as it was, and its temporary, recoverable (pliobot_msgs_py.mcap_recover), is recovered
by the next recorder given that path. A path that is a link, a directory, a device, a FIFO, a
socket, an input of the run or being written by another recorder is refused at start-up
(mcap_target.target_problem), in one line, exit 2.

A write that fails (disk full, file size limit) ends the recording, not the run: the temporary
is removed (the path is as it was), the error reported on /diagnostics (ERROR) and kept in
`error`, and the handshake released so the run goes on; pliobot-run then exits with status 5.
"""

from __future__ import annotations

import dataclasses
import datetime
import sys
import time
from pathlib import Path

from rclpy.clock import Clock, ClockType
from rclpy.qos import QoSProfile

from pliobot_msgs_py.cdr import STAMP_FIRST_TYPES, cdr_leading_stamp_ns
from pliobot_msgs_py.mcap_io import McapTopicWriter
from pliobot_msgs_py.mcap_target import run_inputs, target_problem
from pliobot_msgs_py.names import PLIOBOT_METADATA_NAME
from pliobot_msgs_py.params import ParameterError, declared_in, defaults, from_params, param, specs
from pliobot_msgs_py.provenance import provenance
from pliobot_msgs_py.ros import contract
from pliobot_msgs_py.ros.diagnostics import ERROR, WARN
from pliobot_msgs_py.ros.graph_node import GraphNode
from pliobot_msgs_py.ros.node_main import NodeHelp, destroyed_if_init_fails, run_node
from pliobot_msgs_py.ros.readiness import when_heard
from pliobot_msgs_py.ros.ros_params import declare_from_defaults, parameter_values
from pliobot_msgs_py.ros.rosbag2_metadata import (
    ROSBAG2_METADATA_NAME,
    offered_qos_profiles,
    rosbag2_metadata,
    type_hash,
)
from pliobot_msgs_py.ros.senders import (
    HOLD_LIMIT_S,
    identified_subscription,
    take_in_arrival_order,
)
from pliobot_msgs_py.ros.senders import reader_qos as senders_reader_qos
from pliobot_msgs_py.ros.sim_time import StampClock
from pliobot_msgs_py.timing import TimingParams

NODE_NAME = "pliobot_recorder"

READER_DEPTH = 10_000
"""Keep-last depth of the recorder's subscriptions: 10 s of ticks at 1 kHz. The recorder is
outside the lockstep loop, so it may fall behind the run; a reader drops its oldest sample once
`depth` wait untaken. At the contract's 100, a recorder in its own process (`--processes
--record`) lost 0-12 of 2001 yaw setpoints per 2 s run on this 2-core machine; at 10,000, none
(3 runs of 2001 on every topic)."""


PROGRESS_TICKS = 10
"""The recorder tells the sim how far it has recorded at least every this many ticks."""
PROGRESS_PERIOD_S = 0.01
"""... and within this much wall time of its last advance (the run's final ticks)."""
TAKE_PERIOD_S = 0.005
"""Wall time between two takes of every waiting message (in publication order,
senders.take_in_arrival_order): the recorder is not woken per message, which cost about
10 us a message (docs/decisions.md#graph-tick), and at the sim's recorder window of 50 ticks
a take every 5 ms never holds the sim back below a real-time factor of 10."""


def reader_qos(topic: contract.Topic) -> QoSProfile:
    """The QoS the recorder asks for: a reader's (senders.reader_qos), READER_DEPTH deep."""
    return senders_reader_qos(topic, READER_DEPTH)


@dataclasses.dataclass(frozen=True)
@declared_in("nodes", "node", NODE_NAME)
class RecorderNodeConfig:
    """Node-level parameters (config/nodes.yaml, `pliobot_recorder.node`)."""

    output_path: str = param("The MCAP file to write; its parent folders are created.")
    topics: tuple[str, ...] = param(
        "The contract topics to record.", default=tuple(t.name for t in contract.TOPICS)
    )
    scenario_file: str = param(
        "The scenario YAML file whose text the recording's `pliobot` metadata "
        "record keeps (empty: none)."
    )
    await_topics: str = param(
        "Comma-separated recorded topics whose publishers must match before "
        "the recorder subscribes to /clock, which the sim counts before tick 0."
    )

    def __post_init__(self):
        unknown = [n for n in self.topics if n not in contract.TOPICS_BY_NAME]
        if unknown:
            raise ParameterError(
                f"parameter 'node.topics' has unknown topic(s) {unknown}; "
                f"known: {sorted(contract.TOPICS_BY_NAME)}"
            )
        bad = [n for n in self.awaited if n not in self.topics or n == contract.CLOCK.name]
        if bad:
            raise ParameterError(
                f"parameter 'node.await_topics' has {bad}: each must be one of "
                f"the recorded topics except {contract.CLOCK.name} "
                f"({list(self.topics)})"
            )
        if self.scenario_file and not Path(self.scenario_file).is_file():
            raise ParameterError(
                f"parameter 'node.scenario_file' = {self.scenario_file!r} is not a file"
            )

    @property
    def awaited(self) -> list[str]:
        """The topics of `await_topics`, in order."""
        return [n.strip() for n in self.await_topics.split(",") if n.strip()]


METADATA_NAME = PLIOBOT_METADATA_NAME
"""The MCAP metadata record of what made the recording: the scenario, the project's version,
commit, and when the recording was opened (wall time)."""


def recording_metadata(scenario_file: str = "") -> dict[str, str]:
    """The `pliobot` record: `version`, `commit` (pliobot_msgs_py.provenance), `opened_utc`
    (the wall time the recording was opened, ISO 8601: the log times are sim time) and, given a
    scenario file, `scenario_file` and `scenario_yaml` (its text, as run)."""
    data = provenance()
    data["opened_utc"] = datetime.datetime.now(datetime.UTC).isoformat(timespec="milliseconds")
    if scenario_file:
        data["scenario_file"] = str(scenario_file)
        data["scenario_yaml"] = Path(scenario_file).read_text(encoding="utf-8")
    return data


SCHEMAS = ((RecorderNodeConfig, "node"), (TimingParams, "timing"))
"""The node's parameters: each declared class and the prefix of its parameters (the control
period, the run's, set by the runner as for the sim: the ticks the recorder counts)."""


def default_parameters() -> dict:
    """Every parameter this node declares, with the values of config/nodes.yaml and
    config/timing.yaml (read now)."""
    return {name: value for cls, prefix in SCHEMAS for name, value in defaults(cls, prefix).items()}


def parameter_specs() -> dict:
    """The declaration (sentence, range) of every parameter this node declares."""
    return {name: spec for cls, prefix in SCHEMAS for name, spec in specs(cls, prefix).items()}


@destroyed_if_init_fails
class RecorderNode(GraphNode):
    def __init__(self, **node_kwargs):
        super().__init__(NODE_NAME, **node_kwargs)
        declare_from_defaults(self, default_parameters(), parameter_specs(), read_only=True)
        self.config = config = from_params(
            RecorderNodeConfig, parameter_values(self, "node"), "node"
        )
        timing = from_params(TimingParams, parameter_values(self, "timing"), "timing")
        names, awaited = list(config.topics), config.awaited
        self.path = config.output_path
        problem = target_problem(
            self.path,
            run_inputs(config.scenario_file, [*sys.argv, *(node_kwargs.get("cli_args") or [])]),
        )
        if problem:
            raise ParameterError(f"parameter 'node.output_path' = {self.path!r}: {problem}")
        self.writer = McapTopicWriter(self.path)
        for note in self.writer.reclaimed:
            self.get_logger().warning(note)
        self.error: str | None = None  # why the recording stopped, if a write failed
        self.latest_ns = 0
        self.sim_time = StampClock(self)  # the node's clock: the latest stamp it records
        self._awaited = [n for n in awaited if n in names]
        self._ts_ns = round(timing.control_period_s * 1_000_000_000)
        self._progress_pub = self.create_publisher(
            contract.RECORDED.msg_type, contract.RECORDED.name, contract.RECORDED.qos
        )
        self._recorded_ticks = 0  # ticks of which every awaited topic is written
        self._announced_ticks = 0
        if self._awaited:
            self.create_timer(
                PROGRESS_PERIOD_S, self._progress_due, clock=Clock(clock_type=ClockType.STEADY_TIME)
            )
        self.subscribed: dict = {}  # topic name -> its subscription
        self.create_timer(TAKE_PERIOD_S, self._take, clock=Clock(clock_type=ClockType.STEADY_TIME))
        # As rosbag2 records: each channel with its publishers' QoS (the contract's, which every
        # graph publisher declares) and its type hash; the ROS distribution in a `rosbag2` record.
        for name in names:
            topic = contract.TOPICS_BY_NAME[name]
            self.writer.add_topic(
                name, topic.type_name, offered_qos_profiles([topic.qos]), type_hash(topic.type_name)
            )
        self.writer.add_metadata(ROSBAG2_METADATA_NAME, rosbag2_metadata())
        self.writer.add_metadata(METADATA_NAME, recording_metadata(config.scenario_file))
        subscriptions = {
            name: self._subscribe(name)
            for name in names
            if not (awaited and name == contract.CLOCK.name)
        }
        if awaited and contract.CLOCK.name in names:
            self.get_logger().info(
                f"waiting for the publishers of {', '.join(awaited)} (the graph's "
                f"nodes), then {contract.CLOCK.name} from {contract.GRAPH_NODES['sim']}"
            )
            when_heard(self, [subscriptions[n] for n in awaited], self._subscribe_clock)
        else:
            self.get_logger().info(f"recording {len(names)} topics to {self.path}")

    def _subscribe_clock(self) -> None:
        self._subscribe(contract.CLOCK.name)
        self.get_logger().info(
            f"running: every awaited topic has its publisher; recording to {self.path}"
        )
        self.freeze_parameters()

    def _subscribe(self, name: str):
        """A recorded topic, from the graph's own publishers only (pliobot_msgs_py.ros.senders):
        a foreign publisher's messages are counted and named, never written."""
        topic = contract.TOPICS_BY_NAME[name]
        stamped = topic.type_name in STAMP_FIRST_TYPES
        self.subscribed[name] = identified_subscription(
            self,
            topic,
            lambda data: self._on_message(name, stamped, data),
            lambda source: self._on_foreign(name, source),
            senders=contract.senders_of(topic),
            qos=reader_qos(topic),
            wake=False,
        )
        return self.subscribed[name]

    def _take(self) -> None:
        if take_in_arrival_order(self.subscribed.values()):
            self._update_progress()

    def _on_foreign(self, topic: str, source: str) -> None:
        if self.tally.add("foreign", topic, source):
            self.report(
                WARN,
                f"foreign {topic} from {source}: not the graph's; not recorded "
                "(further ones are counted)",
            )

    @property
    def message_count(self) -> dict[str, int]:
        return dict(self.writer.message_count)

    def _on_message(self, topic: str, stamped: bool, data: bytes) -> None:
        # A stamp of 0 is tick 0's, not a missing one: the sim's first state may arrive after
        # its first /clock advance, and must still be logged at 0.
        t_ns = cdr_leading_stamp_ns(data) if stamped else self.latest_ns
        if t_ns > self.latest_ns:
            self.latest_ns = t_ns
            self.sim_time.advance(t_ns)
        if self.error is not None:
            return
        try:
            self.writer.write(topic, data, t_ns)
        except OSError as error:
            self._fail(error)

    def _update_progress(self) -> None:
        """Count the ticks of which every awaited topic is written (after each take); announce
        them once PROGRESS_TICKS more are."""
        if not self._awaited:
            return
        counts = self.writer.message_count
        ticks = min(counts[n] for n in self._awaited)
        if ticks > self._recorded_ticks:
            self._recorded_ticks = ticks
            if ticks - self._announced_ticks >= PROGRESS_TICKS:
                self._announce()

    def _progress_due(self) -> None:
        """Every PROGRESS_PERIOD_S: the count (messages a retry released count too), then the
        announcement if it advanced."""
        self._update_progress()
        self._announce()

    def _announce(self) -> None:
        """`/pliobot/recorded`: the last tick of which every awaited topic is written."""
        if self._recorded_ticks <= self._announced_ticks:
            return
        self._announced_ticks = self._recorded_ticks
        msg = contract.RECORDED.msg_type()
        msg.clock.sec, msg.clock.nanosec = divmod(
            (self._recorded_ticks - 1) * self._ts_ns, 1_000_000_000
        )
        self._progress_pub.publish(msg)

    def _fail(self, error: OSError) -> None:
        """A write failed: remove our temporary (never the target, which stays as it was),
        report, and release the sim (the run goes on; its summary says the recording was not
        written)."""
        try:
            removed = self.writer.abandon()
        except OSError as cleanup:
            removed = f"the partial file {self.writer.temporary} is left ({cleanup.strerror})"
        self.error = f"{error.strerror or error} writing {self.path}; {removed}"
        self.report(ERROR, f"recording failed: {self.error}")
        msg = contract.RECORDED.msg_type()
        msg.clock.sec = 2**31 - 1  # recorded "everything": the sim waits no more
        self._progress_pub.publish(msg)

    def drain(self, executor, idle_s: float = 0.06, max_s: float = 4.0) -> None:
        """After a stop signal: take what already reached this process (callbacks still queued)
        until `idle_s` of wall time in a row writes nothing, at most `max_s` (wall time, not
        spins: a spin that runs a timer returns at once); and while a subscription holds
        messages whose publisher discovery has not yet named (on a loaded host a signal can
        come first), until they are named or become foreign (senders.HOLD_LIMIT_S after they
        came)."""
        total = sum(self.writer.message_count.values())
        start = last_write = time.monotonic()
        deadline = start + HOLD_LIMIT_S + 1.0
        while True:
            executor.spin_once(timeout_sec=0.02)
            self._take()
            now = time.monotonic()
            written = sum(self.writer.message_count.values())
            if written != total:
                total, last_write = written, now
            if any(s.held_count for s in self.subscribed.values()):
                if now > deadline:
                    return
            elif now - last_write >= idle_s or now - start >= max_s:
                return

    def finish(self) -> None:
        if self.error is not None:
            return
        try:
            self.writer.finish()
        except OSError as error:
            self._fail(error)

    def destroy_node(self):
        if getattr(self, "writer", None) is None:  # its constructor failed before the file
            super().destroy_node()
            return
        self.finish()
        if self.error is None:
            print(
                f"pliobot-record: wrote {self.path} ({sum(self.message_count.values())} messages)",
                file=sys.stderr,
            )
        else:
            print(f"pliobot-record: recording failed: {self.error}", file=sys.stderr)
        super().destroy_node()


DESCRIPTION = """\
The recorder: writes the graph's topics (node.topics) to an MCAP file (node.output_path) as
rosbag2 does (profile ros2, CDR messages), to open in Foxglove or read with mcap_ros2; log and
publish times are sim time.

Nothing is lost: it publishes on /pliobot/recorded the last tick of which it holds every message,
and a sim given node.recorder_window_ticks waits for it. Only the graph's own publishers are
recorded; any other is counted and reported on /diagnostics. The file is finished when the run
ends and on SIGINT or SIGTERM; it is written beside node.output_path and renamed onto it once
complete, so a killed recorder leaves the path as it was; a write that fails (a full disk)
removes its partial file and reports the error. A path that is a link, a directory, a device, a
FIFO, an input of the run or being written by another recorder is refused (exit 2).

pliobot-run SCENARIO --record FILE.mcap starts it with the other nodes. By hand:
  pliobot-record --ros-args -p node.output_path:=out/square.mcap"""
"""What `pliobot-record --help` says the node does (help_text adds topics and parameters)."""


def main(args=None):
    run_node(
        RecorderNode,
        "pliobot-record",
        NodeHelp(
            DESCRIPTION, "recorder", parameter_specs, default_parameters, reader_qos=reader_qos
        ),
        args,
    )
