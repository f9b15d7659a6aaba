"""Subscriptions that know which node sent each message: the graph's own, or a foreign one.

    sub = identified_subscription(node, contract.ACTUATOR_RATES, on_own, on_foreign,
                                  senders=("pliobot_controller",))
    # on_own(data: bytes) for each message of the expected node's publisher, in order;
    # on_foreign(source: str) for any other ("/node_name", or an unnamed publisher's GID).

A node of the graph obeys only the graph's own nodes (docs/design.md section 6, "Foreign
traffic"): the sim its controller, the controller its sim and mission, the mission its sim.
Telling them apart needs the publisher of each message. rclpy 7.1 (ROS 2 Jazzy) does not give
it: its MessageInfo carries timestamps and sequence numbers only (`publisher_gid` came to
rclpy after Jazzy), and the EventsExecutor calls a subscription back with the message alone.
So this takes messages itself, through rcl's C API in the librcl rclpy has loaded (ctypes):
`rcl_take_serialized_message` fills an `rmw_message_info_t` whose `publisher_gid` is the
publishing writer's GID, and `Node.get_publishers_info_by_topic` names the node of each GID.

Waking: the rcl subscription is kept out of the node's subscriptions (no executor takes from
it) and handed to the executor as a Waitable of one subscription (`_Waker`). The EventsExecutor
calls a Waitable back from the subscription's own rcl new-message callback, once per message, in
its spinning thread; a wait-set executor (SingleThreadedExecutor) waits on the subscription like
any other. Each call takes one message: one C call and one dictionary look-up, and no message
is decoded before its sender is known, so a flood of foreign messages costs O(1) each. A reader
that needs no wake-up per message (the recorder, the --processes runner's watcher) passes
`wake=False` and takes what is waiting at its own period, several topics merged back into
publication order (`take_in_arrival_order`). (Resetting a canceled timer in
the new-message callback instead would cost a thread hop per message: the EventsExecutor learns
of a timer's expiry through its timer thread; docs/decisions.md#graph-tick.)

Identification: the expected node's first publisher that is a member of the run's graph (the
node's `graph_member`, pliobot_msgs_py.ros.membership: by participant or by the runner's
children; a node started by hand trusts the name) is taken as the graph's own and kept (one
per expected node name); any other GID is foreign, whatever its node's name (a second node of
the same name is a second graph). Expected publishers are learnt before their first message:
every `LEARN_PERIOD_S` while one is unidentified, the topic's publishers are read from
discovery. So a node's last message is its own even when the node has left the graph before the
message is taken (a loaded host delivers a summary after its sender has exited, and a gone
publisher can no longer be named). The first message of a still unknown GID is looked up by
name; one whose node is not yet named (discovery delivers names shortly after endpoints) while
an expected sender is unidentified is held back, in order and bounded, and looked up again
every `RETRY_PERIOD_S` until named or `HOLD_LIMIT_S` passes (then foreign).
"""

from __future__ import annotations

import ctypes
import inspect
import time
from collections import deque
from collections.abc import Callable, Iterable

from rclpy.clock import Clock, ClockType
from rclpy.qos import QoSProfile
from rclpy.waitable import NumberOfEntities, Waitable

from pliobot_msgs_py.ros.rcl_api import (
    GID_SIZE,
    RCL_RET_OK,
    RCL_RET_SUBSCRIPTION_TAKE_FAILED,
    Gid,
    MessageInfo,
    SerializedMessage,
    rcl,
)

RETRY_PERIOD_S = 0.005
LEARN_PERIOD_S = 0.1
"""Period of the discovery read that learns expected publishers before their first message (one
timer per node for all its identified subscriptions, stopped while every sender is known)."""
HOLD_LIMIT_S = 10.0
HOLD_MAX_MESSAGES = 1000
"""Messages of not yet named publishers held back, at most (older ones are counted foreign)."""
UNKNOWN_NAMES = ("", "_NODE_NAME_UNKNOWN_")
READER_DEPTH = 1000
"""Keep-last depth of each reader, at least. A topic's writers share a reader's history, so a
foreign flood pushes out the graph's own messages only if this many arrive before they are
taken (each at O(1), woken or in a batch): at 2 kHz, half a second of a node not
scheduled at all. Then the lockstep stalls and is reported; it never runs on a wrong input."""


def _no_argument(method: Callable[[], None]) -> Callable[[], None]:
    """`method` as a timer callback whose signature is known up front: the EventsExecutor asks
    inspect.signature of a timer's callback at every call (whether it takes a TimerInfo), ~20 us
    for a bound method, ~2 us with `__signature__` set."""

    def callback():
        method()

    callback.__signature__ = inspect.Signature()
    return callback


def raw_publish(publisher) -> Callable[[bytes], None]:
    """`publisher`'s own entry for CDR bytes (rclpy 7.1's `Publisher.handle.publish_raw`), for a
    per-tick message: `Publisher.publish` checks the argument's type and enters the handle's
    in-use guard first, ~4 us a call here. Only for a publisher its node keeps until it is
    destroyed, from the node's executor thread (the guard protects a destruction from another
    thread); a call after the publisher is destroyed raises, as `publish` does."""
    return publisher.handle.publish_raw


def full_name(name: str, namespace: str) -> str:
    """'/name' or '/ns/name'."""
    return (namespace.rstrip("/") + "/" + name) if namespace not in ("", "/") else "/" + name


class IdentifiedSubscription:
    """A subscription to `topic` that calls `on_own(bytes)` for messages of the expected nodes'
    publishers and `on_foreign(source)` for the others (module docstring)."""

    def __init__(
        self,
        node,
        topic_name: str,
        msg_type,
        qos: QoSProfile,
        on_own: Callable[[bytes], None],
        on_foreign: Callable[[str], None],
        senders: Iterable[str],
        wake: bool = True,
    ):
        self.node = node
        self.topic_name = topic_name
        self.senders = tuple(senders)
        self._own_names = {full_name(n, node.get_namespace()): n for n in self.senders}
        self._on_own = on_own
        self._on_foreign = on_foreign
        self.own: dict[bytes, str] = {}  # GID -> node name (the graph's)
        self.foreign: dict[bytes, str] = {}  # GID -> source text
        self._held: deque[tuple[bytes, bytes, float]] = deque()
        self._rcl = rcl()
        self._message = SerializedMessage()
        allocator = self._rcl.default_allocator()
        if self._rcl.array_init(ctypes.byref(self._message), 0, ctypes.byref(allocator)):
            raise RuntimeError("rcutils_uint8_array_init failed")
        self._info = MessageInfo()
        # Built once: the take's arguments and the GID's address (the hot path's allocations).
        self._refs = (ctypes.byref(self._message), ctypes.byref(self._info))
        self._gid_address = (
            ctypes.addressof(self._info) + MessageInfo.publisher_gid.offset + Gid.data.offset
        )
        # The rcl subscription, kept out of the node's list so no executor takes from it.
        self._sub = node.create_subscription(msg_type, topic_name, lambda _: None, qos, raw=True)
        node._subscriptions.remove(self._sub)
        self._pointer = self._sub.handle.pointer
        steady = Clock(clock_type=ClockType.STEADY_TIME)
        self._retry = node.create_timer(
            RETRY_PERIOD_S, _no_argument(self._retry_held), clock=steady
        )
        self._retry.cancel()
        self._destroyed = False
        self._waker = _Waker(self) if wake else None
        if self._waker is not None:
            node.add_waitable(self._waker)
        _register(node, self)

    # the parts of rclpy's Subscription that readiness checks use
    def get_publisher_count(self) -> int:
        return self._sub.get_publisher_count()

    @property
    def subscription(self):
        """The underlying rclpy subscription (counting, QoS); never spun by an executor."""
        return self._sub

    @property
    def held_count(self) -> int:
        """Messages held back until discovery names their publisher."""
        return len(self._held)

    def take_waiting(self) -> list[tuple[int, bytes, bytes]]:
        """Every waiting message, taken but not yet dispatched (the owner's call with
        `wake=False`): (source timestamp, ns of the publisher's clock; GID; CDR bytes), in order.
        Pass each to `dispatch`; `take_in_arrival_order` does both for several subscriptions."""
        taken = []
        while (message := self._take_one()) is not None:
            taken.append(message)
        return taken

    def dispatch(self, gid: bytes, data: bytes) -> None:
        """A message taken by `take_waiting`, to `on_own` or `on_foreign` by its publisher."""
        if not self._destroyed:
            self._dispatch(gid, data)

    def _take(self) -> None:
        """Take one waiting message, if any, and dispatch it by its publisher (the Waker's call)."""
        message = self._take_one()
        if message is not None:
            self._dispatch(message[1], message[2])

    def _take_one(self) -> tuple[int, bytes, bytes] | None:
        """One waiting message as (source timestamp ns, GID, CDR bytes), or None."""
        if self._destroyed:
            return None
        ret = self._rcl.take(self._pointer, *self._refs, None)
        if ret == RCL_RET_SUBSCRIPTION_TAKE_FAILED:
            return None
        if ret != RCL_RET_OK:
            raise RuntimeError(f"rcl_take_serialized_message on {self.topic_name} failed ({ret})")
        message = self._message
        return (
            self._info.source_timestamp,
            ctypes.string_at(self._gid_address, GID_SIZE),
            ctypes.string_at(message.buffer, message.buffer_length),
        )

    def _dispatch(self, gid: bytes, data: bytes) -> None:
        if gid in self.own:
            self._on_own(data)
            return
        source = self.foreign.get(gid)
        if source is not None:
            self._on_foreign(source)
            return
        if self._held and any(g == gid for g, _, _ in self._held):
            self._hold(gid, data)  # keep its order behind its earlier held messages
            return
        verdict = self._identify(gid)
        if verdict is True:
            self._on_own(data)
        elif verdict is None:
            self._hold(gid, data)
        else:
            self._on_foreign(verdict)

    @property
    def identified(self) -> bool:
        """Whether every expected sender's publisher is known."""
        return len(set(self.own.values())) == len(self._own_names)

    def _member(self, gid: bytes) -> bool:
        """Whether `gid` is a publisher of the run's graph (pliobot_msgs_py.ros.membership: the
        node's `graph_member`; a node without one trusts the names)."""
        member = getattr(self.node, "graph_member", None)
        return member is None or member(gid)

    def _learn(self) -> dict[bytes, str | None]:
        """Read the topic's publishers from discovery and keep each expected node's first one as
        own. Returns GID -> node name (None if not yet named) of every publisher listed."""
        names: dict[bytes, str | None] = {}
        for info in self.node.get_publishers_info_by_topic(self.topic_name):
            gid = bytes(info.endpoint_gid)[:GID_SIZE]
            name = (
                None
                if info.node_name in UNKNOWN_NAMES
                else full_name(info.node_name, info.node_namespace)
            )
            names[gid] = name
            if (
                name in self._own_names
                and self._member(gid)
                and gid not in self.own
                and gid not in self.foreign
                and self._own_names[name] not in self.own.values()
            ):
                self.own[gid] = self._own_names[name]
        return names

    def _identify(self, gid: bytes, give_up: bool = False):
        """True (an expected node's publisher, now kept as own), a foreign source text, or None
        (not yet named while an expected sender is unidentified: hold its messages back)."""
        name = self._learn().get(gid)
        if gid in self.own:
            return True
        if (
            name in self._own_names
            and self._member(gid)
            and self._own_names[name] not in self.own.values()
        ):
            self.own[gid] = self._own_names[name]
            return True
        if name is None and not give_up and not self.identified:
            return None
        if name is None:
            source = f"an unnamed publisher (GID {gid.hex()})"
        elif name in self._own_names and not self._member(gid):
            source = f"{name} (not the run's own node of that name)"
        elif name in self._own_names:
            source = f"{name} (a second node of that name: another graph on this domain?)"
        else:
            source = name
        self.foreign[gid] = source
        return source

    def _hold(self, gid: bytes, data: bytes) -> None:
        if len(self._held) >= HOLD_MAX_MESSAGES:
            old_gid, _, _ = self._held.popleft()
            self._on_foreign(
                self.foreign.get(old_gid) or f"an unnamed publisher (GID {old_gid.hex()})"
            )
        self._held.append((gid, data, time.monotonic()))
        if self._retry.is_canceled():
            self._retry.reset()

    def _retry_held(self) -> None:
        if not self._held:
            self._retry.cancel()
            return
        verdicts: dict[bytes, object] = {}
        now = time.monotonic()
        kept: deque = deque()
        for gid, data, since in self._held:
            if gid in self.own:
                verdict = True
            elif gid in self.foreign:
                verdict = self.foreign[gid]
            elif gid in verdicts:
                verdict = verdicts[gid]
            else:
                verdict = self._identify(gid, give_up=now - since > HOLD_LIMIT_S)
                verdicts[gid] = verdict
            if verdict is None:
                kept.append((gid, data, since))
            elif verdict is True:
                self._on_own(data)
            else:
                self._on_foreign(verdict)
        self._held = kept
        if not kept:
            self._retry.cancel()

    def destroy(self) -> None:
        """Stop the new-message callback, then free the subscription and the timers."""
        if self._destroyed:
            return
        self._destroyed = True
        if self._waker is not None:
            self.node.remove_waitable(self._waker)
        self._sub.destroy()
        self.node.destroy_timer(self._retry)
        self._rcl.array_fini(ctypes.byref(self._message))


class _Waker(Waitable):
    """The executor's view of an IdentifiedSubscription: one rcl subscription; `take_data` takes
    one message and dispatches it (the EventsExecutor calls it once per message)."""

    def __init__(self, sub: IdentifiedSubscription):
        super().__init__(sub.node.default_callback_group)
        self._sub = sub
        self._handle = sub._sub.handle
        self._index = None

    def __enter__(self):
        self._handle.__enter__()

    def __exit__(self, t, v, tb):
        self._handle.__exit__(t, v, tb)

    def get_num_entities(self):
        return NumberOfEntities(num_subs=1)

    def add_to_wait_set(self, wait_set):
        self._index = wait_set.add_subscription(self._handle)

    def is_ready(self, wait_set):
        return self._index is not None and wait_set.is_ready("subscription", self._index)

    def take_data(self):
        self._sub._take()

    async def execute(self, taken_data):
        return None


def take_in_arrival_order(subscriptions: Iterable[IdentifiedSubscription]) -> int:
    """Take every waiting message of `subscriptions` (each made with `wake=False`) and dispatch
    them in the order they were published (their source timestamps; one subscription's own
    order kept among equal ones), as a per-message wake-up would have: a reader that stamps an
    unstamped message with the latest time it has seen (the recorder) sees the same sequence.
    Returns how many."""
    batch = []
    for rank, sub in enumerate(subscriptions):
        batch.extend(
            (stamp, rank, index, sub, gid, data)
            for index, (stamp, gid, data) in enumerate(sub.take_waiting())
        )
    batch.sort(key=lambda entry: entry[:3])
    for _, _, _, sub, gid, data in batch:
        sub.dispatch(gid, data)
    return len(batch)


def _register(node, sub: IdentifiedSubscription) -> None:
    """Keep `sub` on `node`, learn its senders on the node's one learning timer, and have
    node.destroy_node() destroy it first (its rcl callback points at one of the node's timers)."""
    subs = getattr(node, "_identified_subscriptions", None)
    if subs is None:
        subs = node._identified_subscriptions = []
        original = node.destroy_node

        def learn():
            pending = [each for each in subs if not each.identified]
            for each in pending:
                each._learn()
            if all(each.identified for each in pending):
                node._sender_learner.cancel()

        def destroy_node():
            for each in list(subs):
                each.destroy()
            subs.clear()
            node.destroy_timer(node._sender_learner)
            return original()

        node._sender_learner = node.create_timer(
            LEARN_PERIOD_S, _no_argument(learn), clock=Clock(clock_type=ClockType.STEADY_TIME)
        )
        node.destroy_node = destroy_node
    subs.append(sub)
    sub._learn()
    if not sub.identified and node._sender_learner.is_canceled():
        node._sender_learner.reset()


def reader_qos(topic, depth: int = READER_DEPTH) -> QoSProfile:
    """The QoS a reader of the contract Topic `topic` asks for: the topic's (history,
    reliability, durability: what matching needs) with a depth of at least `depth`."""
    return QoSProfile(
        history=topic.qos.history,
        depth=max(topic.qos.depth, depth),
        reliability=topic.qos.reliability,
        durability=topic.qos.durability,
    )


def identified_subscription(
    node,
    topic,
    on_own: Callable[[bytes], None],
    on_foreign: Callable[[str], None],
    senders: Iterable[str],
    qos: QoSProfile | None = None,
    wake: bool = True,
) -> IdentifiedSubscription:
    """An IdentifiedSubscription to a contract Topic (its name, type and `reader_qos`, or `qos`);
    with `wake=False` the owner takes its messages (`take_all`)."""
    if qos is None:
        qos = reader_qos(topic)
    return IdentifiedSubscription(
        node, topic.name, topic.msg_type, qos, on_own, on_foreign, senders, wake
    )
