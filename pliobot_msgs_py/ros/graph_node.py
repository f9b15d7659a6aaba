"""The base of the graph's nodes: their input tally, diagnostics, input summary and stop.

    class MissionNode(GraphNode):
        def __init__(self, **node_kwargs):
            super().__init__("pliobot_mission", **node_kwargs)
            self.subscribe_own(contract.CLOCK, self._on_clock)    # another sender's: foreign
            ...
            self.count_fault("stale", topic, f"stale {topic}: stamp 5 ns")
            self.report(WARN, "waiting for ...", tick=5)

Every node of the graph counts what it refuses or ignores in one FaultTally (`tally`,
pliobot_msgs_py.ros.diagnostics): the first input of each (kind, topic, source) is reported at once
on `/diagnostics` and in the node's log, the rest only counted. Its input summary goes out at
most once per SUMMARY_PERIOD_S of wall time while the tally changed, and once more on a stop
signal (`on_stop`, called by pliobot_msgs_py.ros.node_main.run_node); pliobot-run reads the
last summary of each node. A node whose diagnostics carry a stamp, or that counts what it sends,
overrides `diagnostic_stamp` or `send_diagnostic`; one whose tally lags a count kept elsewhere
(the sim's saturated rates) overrides `input_tally`.

A node's parameters are read-only once its tick 0 has run (`freeze_parameters`, called where the
node logs "running"): a run's result is a function of the configuration it started with, which
the recording's metadata holds. A SetParameters request after that is refused with the reason
(PARAMETERS_FROZEN) and counted as foreign input on the node's ~/set_parameters, so pliobot-run
names it in its summary and exits with the foreign-traffic status; the run is unchanged.
"""

from __future__ import annotations

from builtin_interfaces.msg import Time
from diagnostic_msgs.msg import DiagnosticArray
from rcl_interfaces.msg import SetParametersResult
from rclpy.clock import Clock, ClockType
from rclpy.node import Node

from pliobot_msgs_py.ros import contract
from pliobot_msgs_py.ros.diagnostics import ERROR, WARN, FaultTally, diagnostic
from pliobot_msgs_py.ros.membership import member_from_environment
from pliobot_msgs_py.ros.senders import identified_subscription

SUMMARY_PERIOD_S = 1.0
"""At most one input summary on /diagnostics per this much wall time (and one on stop)."""
IGNORED = "ignored (further ones are counted)"
"""How a reported fault ends: the input changed nothing, and the next ones are only counted."""
PARAMETER_CLIENT = "a parameter client"
"""The source a SetParameters request is counted from (a service call carries no node name)."""
PARAMETERS_FROZEN = (
    "parameters are read-only once tick 0 has run: a run's result is a function of the "
    "configuration it started with; restart the graph with the new value (-p or --params-file)"
)
"""The reason a SetParameters request after tick 0 gets."""


class GraphNode(Node):
    """A node of the graph, named `node_name`: its tally, its diagnostics, its summary."""

    def __init__(self, node_name: str, **node_kwargs):
        super().__init__(node_name, **node_kwargs)
        self._diagnostic_name = node_name
        self.tally = FaultTally()
        self._diag_pub = self.create_publisher(
            contract.DIAGNOSTICS.msg_type, contract.DIAGNOSTICS.name, contract.DIAGNOSTICS.qos
        )
        # Which publishers are the run's (pliobot_msgs_py.ros.membership): the runner's children
        # when started by one as processes; the in-process runner sets its own participant.
        self.graph_member = member_from_environment(self._diag_pub)
        self.create_timer(
            SUMMARY_PERIOD_S, self._on_summary_timer, clock=Clock(clock_type=ClockType.STEADY_TIME)
        )

    # --- diagnostics -----------------------------------------------------------------------
    def diagnostic_stamp(self) -> Time | None:
        """The header stamp of this node's diagnostics (None: unstamped)."""
        return None

    def send_diagnostic(self, array: DiagnosticArray) -> None:
        """Publish `array` on /diagnostics."""
        self._diag_pub.publish(array)

    def publish_diagnostic(
        self, level: int, message: str, stamp: Time | None = None, **values
    ) -> None:
        """One status of this node on /diagnostics, stamped `stamp` (default
        `diagnostic_stamp()`); keyword values become its key/value pairs."""
        self.send_diagnostic(
            diagnostic(
                self._diagnostic_name,
                level,
                message,
                self.diagnostic_stamp() if stamp is None else stamp,
                **values,
            )
        )

    def report(self, level: int, message: str, **values) -> None:
        """`message` with its values in the log at `level`'s severity, and on /diagnostics."""
        text = message + "".join(f" {k}={v}" for k, v in values.items())
        # One call site per severity: rclpy refuses a call site whose severity changes
        # ("Logger severity cannot be changed between calls"), which ended a run that had
        # warned before its final "duration reached".
        if level == ERROR:
            self.get_logger().error(text)
        elif level == WARN:
            self.get_logger().warning(text)
        else:
            self.get_logger().info(text)
        self.publish_diagnostic(level, message, **values)

    # --- inputs ----------------------------------------------------------------------------
    def count_fault(self, kind: str, topic: str, message: str, source: str = "", **values) -> None:
        """Count an input of `topic` that changes nothing (a FAULT_KINDS `kind`); the first of
        its (kind, topic, source) is reported at once: "`message`; ignored (further ones are
        counted)"."""
        if self.tally.add(kind, topic, source):
            self.report(WARN, f"{message}; {IGNORED}", **values)

    def fault_values(self) -> dict:
        """Key/values every fault report of this node carries (the sim: its tick)."""
        return {}

    def subscribe_own(self, topic, on_own, **kwargs):
        """A subscription to `topic` that obeys the graph's own publisher of it alone
        (pliobot_msgs_py.ros.senders): `on_own(data)` for its messages, any other publisher's
        counted and reported as foreign (`on_foreign`). `kwargs` go to identified_subscription."""
        return identified_subscription(
            self,
            topic,
            on_own,
            lambda source: self.on_foreign(topic, source),
            senders=contract.senders_of(topic),
            **kwargs,
        )

    def on_foreign(self, topic, source: str) -> None:
        """A message on `topic` from `source`, not the graph's publisher of it: never read."""
        self.count_fault(
            "foreign",
            topic.name,
            f"foreign {topic.name} from {source}: not the graph's {contract.senders_of(topic)[0]}",
            source,
            **self.fault_values(),
        )

    # --- parameters ------------------------------------------------------------------------
    def freeze_parameters(self) -> None:
        """From now on refuse every parameter change (PARAMETERS_FROZEN), counting each request
        as foreign input. Idempotent."""
        if getattr(self, "_parameters_frozen", False):
            return
        self._parameters_frozen = True

        def count(parameters):  # before rclpy's read-only check, so every request is counted
            names = ", ".join(p.name for p in parameters)
            service = f"{self.get_fully_qualified_name()}/set_parameters"
            self.count_fault(
                "foreign",
                service,
                f"parameter change after tick 0 on {service} ({names}): refused, "
                + PARAMETERS_FROZEN,
                PARAMETER_CLIENT,
                **self.fault_values(),
            )
            return parameters

        self.add_pre_set_parameters_callback(count)
        # Inserted first (rclpy calls the newest on-set callback first), so no core sees it.
        self.add_on_set_parameters_callback(
            lambda _: SetParametersResult(successful=False, reason=PARAMETERS_FROZEN)
        )

    # --- the summary and the stop ----------------------------------------------------------
    def input_tally(self) -> FaultTally:
        """The tally, up to date (what pliobot-run counts in process)."""
        return self.tally

    def publish_summary(self) -> None:
        """The input counts on /diagnostics (pliobot-run reads the last one of each node)."""
        self.send_diagnostic(
            self.input_tally().report(self._diagnostic_name, self.diagnostic_stamp())
        )

    def _on_summary_timer(self) -> None:
        if self.tally.changed:
            self.publish_summary()

    def on_stop(self) -> None:
        """Called by run_node on SIGINT/SIGTERM: the final input counts."""
        self.publish_summary()
