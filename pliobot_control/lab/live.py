"""A live view of a running node graph on a Foxglove WebSocket, with no change to the nodes.

    relay = LiveRelay(rclpy_context, port=8765)        # the graph's context; localhost by default
    executor.add_node(relay.node)                      # or relay.spin_in_thread()
    ...                                                # run the graph
    relay.close()

Open it in Foxglove (Open connection, Foxglove WebSocket, ws://127.0.0.1:8765) with
docs/foxglove/pliobot.json. The relay's rclpy node subscribes to every contract topic
(pliobot_msgs_py.ros.contract) with the topic's reliability and durability, as the recorder does:
from the graph's own publishers only (pliobot_msgs_py.ros.senders; a foreign publisher's messages
are counted in `foreign`, never shown), not woken per message but taking what is waiting every
`TAKE_PERIOD_S` in publication order. It forwards each message's CDR bytes untouched on a
channel of the same name, schema (`ros2msg`,
pliobot_msgs_py.schemas) and offered QoS (pliobot_msgs_py.ros.rosbag2_metadata), logged at its own
sim-time stamp; the server's clock is the graph's `/clock`. From what it receives it adds what the
nodes do not publish: `/tf` (tf2_msgs/TFMessage, pliobot_msgs_py.ros.tf_message) from the
odometry and actuator states through pliobot_sim.model.frames, once per `tf_period_s` of sim time
(100 Hz: a viewer draws at its screen's rate, and each /tf costs ~0.4 ms of Python); `/tf_static`;
`/pliobot/scene` (pliobot_msgs_py.ros.scene) once per `scene_period_s` (25 Hz). `/robot_description`
is the sim's (a contract topic); until it arrives the relay serves the URDF of `config`
(pliobot_sim.description). Latched data (`/tf_static`, `/robot_description`, the path) is sent again
to each client that subscribes later, as a transient-local publisher would.

The relay only reads, so a lockstep run's result does not change with it (`pliobot-run --live`,
test/lab/test_live.py); it is not one of the graph's nodes, so the sim does not wait for it
before tick 0: a viewer never holds a run, and one that matches late misses the first ticks.

Needs the `live` extra (`pip install .[live]`: foxglove-sdk); without it, LiveRelay says so.
"""

from __future__ import annotations

import threading

import rclpy
from rclpy.clock import Clock, ClockType
from rclpy.executors import ExternalShutdownException, SingleThreadedExecutor
from rclpy.serialization import deserialize_message, serialize_message
from std_msgs.msg import String

from pliobot_msgs_py.cdr import STAMP_FIRST_TYPES, cdr_leading_stamp_ns, cdr_odometry_pose
from pliobot_msgs_py.ros import contract
from pliobot_msgs_py.ros import tf_message as tfm
from pliobot_msgs_py.ros.robot_tf import (
    ODOM_SLOT,
    STATE_SLOT,
    StampPairs,
    actuator_positions,
    tick_tf_cdr,
)
from pliobot_msgs_py.ros.rosbag2_metadata import offered_qos_profiles
from pliobot_msgs_py.ros.scene import (
    ROBOT_DESCRIPTION_TOPIC,
    SCENE_TOPIC,
    SCENE_TYPE,
    SceneGeometry,
    Trail,
    scene_markers_cdr,
)
from pliobot_msgs_py.ros.senders import identified_subscription, take_in_arrival_order
from pliobot_msgs_py.schemas import ros2msg_schema
from pliobot_sim.config import SimConfig
from pliobot_sim.description import robot_description, robot_frames, scene_dimensions
from pliobot_sim.model.frames import SEGMENTS

try:  # the `live` extra
    import foxglove
    from foxglove.websocket import Capability, ServerListener
except ImportError:  # pragma: no cover - exercised where the extra is missing
    foxglove = None
    ServerListener = object

NODE_NAME = "pliobot_live"
DEFAULT_PORT = 8765
LIVE_HOST = "127.0.0.1"
"""The live view listens on localhost only (a run's data stays on this host)."""
TAKE_PERIOD_S = 0.01
"""Wall time between the relay's takes of what its subscriptions hold (s, > 0): a viewer draws
at its screen's rate, and a wake-up per message on the graph's executor slowed an in-process run
with a client to 0.45x of its speed without the view, against 0.6x taken in batches
(test/benchmarks/bench_live.py; docs/decisions.md#live-batched)."""


class LiveUnavailable(RuntimeError):
    """foxglove-sdk is not installed, or the server cannot listen on the port."""


class _Listener(ServerListener):
    """The server's callbacks (every one must exist): only a subscription needs an answer."""

    def __init__(self, relay: LiveRelay):
        self.relay = relay

    def on_subscribe(self, client, channel) -> None:
        self.relay.resend_latched(client, channel)


class LiveRelay:
    """The graph's topics, its TF and its scene on a Foxglove WebSocket server."""

    def __init__(
        self,
        context,
        port: int = DEFAULT_PORT,
        host: str = LIVE_HOST,
        config: SimConfig | None = None,
        tf_period_s: float = 0.01,
        scene_period_s: float = 0.04,
    ):
        if foxglove is None:
            raise LiveUnavailable("the live view needs foxglove-sdk: pip install 'pliobot[live]'")
        self.config = config if config is not None else SimConfig.from_config()
        self.frames = robot_frames(self.config)
        self.geometry = SceneGeometry(**scene_dimensions(self.config))
        self.tf_period_ns = int(round(tf_period_s * 1e9))
        self.scene_period_ns = int(round(scene_period_s * 1e9))
        self.trail = Trail(spacing_m=self.geometry.link_width_m)
        self._lock = threading.Lock()
        self._latched: dict[str, tuple[bytes, int]] = {}
        self._clock_ns = 0
        self._pairs = StampPairs()  # each tick's odometry and actuator states, by stamp
        self._feet_data = None
        self._path_xy = None
        self._next_tf_ns = 0
        self._next_scene_ns = 0
        self.relayed_count = 0
        self.foreign: dict[str, int] = {}  # "/source on /topic": messages not shown

        self.fox = foxglove.Context()
        try:
            self.server = foxglove.start_server(
                name="pliobot",
                host=host,
                port=port,
                context=self.fox,
                capabilities=[Capability.Time],
                server_listener=_Listener(self),
            )
        except RuntimeError as error:  # FoxgloveError: Failed to bind port: ... in use
            text = str(error).removeprefix("FoxgloveError: ")
            raise LiveUnavailable(
                f"port {port} on {host}: {text}; choose another, or 0 for any free one"
            ) from None
        self.port = self.server.port
        self.channels = {}
        for topic in contract.TOPICS:
            self._channel(topic.name, topic.type_name, ros2msg_schema(topic.type_name), topic.qos)
        self._channel(tfm.TF_TOPIC, tfm.TF_MESSAGE_TYPE, tfm.TF_MESSAGE_SCHEMA, tfm.TF_QOS)
        self._channel(
            tfm.TF_STATIC_TOPIC, tfm.TF_MESSAGE_TYPE, tfm.TF_MESSAGE_SCHEMA, tfm.TF_STATIC_QOS
        )
        self._channel(SCENE_TOPIC, SCENE_TYPE, ros2msg_schema(SCENE_TYPE), contract.TICK_QOS)
        self._log_latched(
            tfm.TF_STATIC_TOPIC, tfm.tf_message_cdr(self.frames.static_transforms(), 0), 0
        )
        # the sim's own (a contract topic, latched) replaces this one when it arrives
        self._log_latched(
            ROBOT_DESCRIPTION_TOPIC,
            serialize_message(String(data=robot_description(self.config))),
            0,
        )

        self.node = rclpy.create_node(NODE_NAME, context=context)
        self._subscriptions = [
            identified_subscription(
                self.node,
                topic,
                self._callback(topic),
                self._on_foreign(topic),
                senders=contract.senders_of(topic),
                wake=False,
            )
            for topic in contract.TOPICS
        ]
        self.node.create_timer(
            TAKE_PERIOD_S, self.drain, clock=Clock(clock_type=ClockType.STEADY_TIME)
        )
        self._executor = None
        self._thread = None

    # -- channels ----------------------------------------------------------------------------

    def _channel(self, name: str, type_name: str, schema_text: str, qos) -> None:
        self.channels[name] = foxglove.Channel(
            name,
            message_encoding="cdr",
            context=self.fox,
            schema=foxglove.Schema(name=type_name, encoding="ros2msg", data=schema_text.encode()),
            metadata={"offered_qos_profiles": offered_qos_profiles([qos])},
        )

    def _log(self, name: str, data: bytes, log_time_ns: int) -> None:
        self.channels[name].log(bytes(data), log_time=int(log_time_ns))
        self.relayed_count += 1

    def _log_latched(self, name: str, data: bytes, log_time_ns: int) -> None:
        with self._lock:
            self._latched[name] = (bytes(data), int(log_time_ns))
        self._log(name, data, log_time_ns)

    def resend_latched(self, client, channel) -> None:
        """A client subscribing late still gets the latched data."""
        with self._lock:
            latched = self._latched.get(channel.topic)
        if latched is not None:
            self.channels[channel.topic].log(latched[0], log_time=latched[1], sink_id=client.id)

    # -- the graph's messages ----------------------------------------------------------------

    def drain(self) -> None:
        """Relay what waits in the subscriptions, in publication order: what the take timer does
        every TAKE_PERIOD_S, and, called as the graph stops, a run's last messages, which the
        timer would otherwise never see."""
        take_in_arrival_order(self._subscriptions)

    def _on_foreign(self, topic):
        def count(source: str) -> None:
            key = f"{source} on {topic.name}"
            self.foreign[key] = self.foreign.get(key, 0) + 1

        return count

    def _callback(self, topic):
        stamped = topic.type_name in STAMP_FIRST_TYPES
        latched = (
            topic is contract.PATH or topic is contract.ROBOT_DESCRIPTION
        )  # resent to late clients

        def relay(data: bytes) -> None:
            stamp_ns = cdr_leading_stamp_ns(data) if stamped else self._clock_ns
            if topic is contract.CLOCK:
                self._clock_ns = stamp_ns
                self.server.broadcast_time(stamp_ns)
            if latched:
                self._log_latched(topic.name, data, stamp_ns)
                if topic is contract.PATH:
                    self._path_xy = [
                        (p.pose.position.x, p.pose.position.y)
                        for p in deserialize_message(data, topic.msg_type).poses
                    ]
            else:
                self._log(topic.name, data, stamp_ns)
            if topic is contract.FOOT_CONTACTS:
                self._feet_data = data  # decoded only when a scene is drawn
            elif topic is contract.ODOM or topic is contract.ACTUATOR_STATES:
                self._pair(topic, data, stamp_ns)

        return relay

    def _pair(self, topic, data: bytes, stamp_ns: int) -> None:
        """Pair each tick's odometry with its actuator states by stamp (their subscriptions deliver
        independently, so either may come first; robot_tf.StampPairs), once per TF period."""
        if stamp_ns < self._next_tf_ns:
            return
        if topic is contract.ODOM:
            paired = self._pairs.offer(ODOM_SLOT, stamp_ns, cdr_odometry_pose(data))
        else:
            paired = self._pairs.offer(STATE_SLOT, *actuator_positions(data))
        if paired is None:
            return
        stamp_ns, pose, actuators = paired
        self._next_tf_ns = stamp_ns + self.tf_period_ns
        if actuators is not None:  # else not the contract's eight actuators: nothing to draw
            self._derive(pose, actuators, stamp_ns)

    def _derive(self, pose, actuators: list[float], stamp_ns: int) -> None:
        """/tf and, once a scene period has passed, /pliobot/scene, from one tick's pose and its
        eight actuator positions."""
        position = (pose.x, pose.y, pose.z)
        orientation = (pose.qx, pose.qy, pose.qz, pose.qw)
        (tf_data,) = tick_tf_cdr(self.frames, [stamp_ns], [position + orientation], [actuators])
        self._log(tfm.TF_TOPIC, tf_data, stamp_ns)
        self.trail.add(position)
        if stamp_ns < self._next_scene_ns or self._feet_data is None:
            return
        forces = list(deserialize_message(self._feet_data, contract.FOOT_CONTACTS.msg_type).effort)
        if len(forces) != 4:
            return
        self._next_scene_ns = stamp_ns + self.scene_period_ns
        points = self.frames.world_points_m(position, orientation, actuators)
        data = scene_markers_cdr(
            stamp_ns,
            self.geometry,
            position,
            orientation,
            points[:, SEGMENTS],
            points[:, 4],
            self.frames.foot_orientations_xyzw(orientation, actuators),
            forces,
            self._path_xy,
            self.trail.points(),
        )
        self._log(SCENE_TOPIC, data, stamp_ns)

    # -- running -----------------------------------------------------------------------------

    def spin_in_thread(self) -> None:
        """Spin the relay's node on an executor of its own, in a daemon thread (for a graph in other
        processes; in-process, add `node` to the graph's executor instead: one thread, no GIL
        contention)."""
        self._executor = SingleThreadedExecutor(context=self.node.context)
        self._executor.add_node(self.node)
        self._thread = threading.Thread(target=self._spin, name=NODE_NAME, daemon=True)
        self._thread.start()

    def _spin(self) -> None:
        try:
            self._executor.spin()
        except ExternalShutdownException:  # the graph's context shut down: the run is over
            pass

    def close(self) -> None:
        if self._executor is not None:
            self._executor.shutdown(timeout_sec=1.0)
        if self._thread is not None:
            self._thread.join(timeout=5.0)
        self.node.destroy_node()
        self.server.stop()
