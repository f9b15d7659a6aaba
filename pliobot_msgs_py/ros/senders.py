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

Waking without a thread of its own: the subscription's rcl new-message callback is set to
`rcl_timer_reset` on a canceled zero-period timer of the node. A message arriving (on a DDS
thread, without the GIL) un-cancels that timer, and the node's executor, whichever it is (the
EventsExecutor through the timer's reset callback, a wait set through the timer's guard
condition), runs `_drain` in its own thread: it cancels the timer, then takes every waiting
message. Per message that is one C call and one dictionary look-up; no message is decoded
before its sender is known, so a flood of foreign messages costs O(1) each.

Identification: the expected node's first publisher is taken as the graph's own and kept (one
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
from typing import Callable, Iterable

from rclpy.clock import Clock, ClockType
from rclpy.qos import QoSProfile

RCL_RET_OK = 0
RCL_RET_SUBSCRIPTION_TAKE_FAILED = 401
GID_SIZE = 16                       # RMW_GID_STORAGE_SIZE in ROS 2 Jazzy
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
foreign flood pushes out the graph's own messages only if this many arrive between two drains
(each drain takes every waiting message at O(1) apiece): at 2 kHz, half a second of a node not
scheduled at all. Then the lockstep stalls and is reported; it never runs on a wrong input."""


class _Allocator(ctypes.Structure):
    _fields_ = [("allocate", ctypes.c_void_p), ("deallocate", ctypes.c_void_p),
                ("reallocate", ctypes.c_void_p), ("zero_allocate", ctypes.c_void_p),
                ("state", ctypes.c_void_p)]


class _SerializedMessage(ctypes.Structure):        # rcutils_uint8_array_t
    _fields_ = [("buffer", ctypes.POINTER(ctypes.c_uint8)), ("buffer_length", ctypes.c_size_t),
                ("buffer_capacity", ctypes.c_size_t), ("allocator", _Allocator)]


class _Gid(ctypes.Structure):                      # rmw_gid_t
    _fields_ = [("implementation_identifier", ctypes.c_char_p),
                ("data", ctypes.c_uint8 * GID_SIZE)]


class _MessageInfo(ctypes.Structure):              # rmw_message_info_t
    _fields_ = [("source_timestamp", ctypes.c_int64), ("received_timestamp", ctypes.c_int64),
                ("publication_sequence_number", ctypes.c_uint64),
                ("reception_sequence_number", ctypes.c_uint64),
                ("publisher_gid", _Gid), ("from_intra_process", ctypes.c_bool)]


def _loaded_library(name: str) -> ctypes.CDLL:
    """The copy of `name` this process already runs (rclpy's), found in /proc/self/maps."""
    try:
        with open("/proc/self/maps") as maps:
            for line in maps:
                path = line.rsplit(None, 1)[-1]
                if path.endswith("/" + name):
                    return ctypes.CDLL(path)
    except OSError:
        pass
    return ctypes.CDLL(name)


class _Rcl:
    """The few rcl and rcutils functions this module calls, bound once."""

    def __init__(self):
        from rclpy.impl.implementation_singleton import rclpy_implementation  # noqa: F401 (librcl)

        rcl, rcutils = _loaded_library("librcl.so"), _loaded_library("librcutils.so")
        self.take = rcl.rcl_take_serialized_message
        self.take.argtypes = [ctypes.c_void_p, ctypes.POINTER(_SerializedMessage),
                              ctypes.POINTER(_MessageInfo), ctypes.c_void_p]
        self.take.restype = ctypes.c_int
        self.set_callback = rcl.rcl_subscription_set_on_new_message_callback
        self.set_callback.argtypes = [ctypes.c_void_p, ctypes.c_void_p, ctypes.c_void_p]
        self.set_callback.restype = ctypes.c_int
        self.timer_reset = ctypes.cast(rcl.rcl_timer_reset, ctypes.c_void_p).value
        rcutils.rcutils_get_default_allocator.restype = _Allocator
        self.default_allocator = rcutils.rcutils_get_default_allocator
        self.array_init = rcutils.rcutils_uint8_array_init
        self.array_init.argtypes = [ctypes.POINTER(_SerializedMessage), ctypes.c_size_t,
                                    ctypes.POINTER(_Allocator)]
        self.array_init.restype = ctypes.c_int
        self.array_fini = rcutils.rcutils_uint8_array_fini
        self.array_fini.argtypes = [ctypes.POINTER(_SerializedMessage)]
        self.array_fini.restype = ctypes.c_int


_RCL: _Rcl | None = None


def _rcl() -> _Rcl:
    global _RCL
    if _RCL is None:
        _RCL = _Rcl()
    return _RCL


def _no_argument(method: Callable[[], None]) -> Callable[[], None]:
    """`method` as a timer callback whose signature is known up front: the EventsExecutor asks
    inspect.signature of a timer's callback at every call (whether it takes a TimerInfo), ~20 us
    for a bound method, ~2 us with `__signature__` set; the doorbell rings for every message."""
    def callback():
        method()
    callback.__signature__ = inspect.Signature()
    return callback


def full_name(name: str, namespace: str) -> str:
    """'/name' or '/ns/name'."""
    return (namespace.rstrip("/") + "/" + name) if namespace not in ("", "/") else "/" + name


class IdentifiedSubscription:
    """A subscription to `topic` that calls `on_own(bytes)` for messages of the expected nodes'
    publishers and `on_foreign(source)` for the others (module docstring)."""

    def __init__(self, node, topic_name: str, msg_type, qos: QoSProfile,
                 on_own: Callable[[bytes], None], on_foreign: Callable[[str], None],
                 senders: Iterable[str]):
        self.node = node
        self.topic_name = topic_name
        self.senders = tuple(senders)
        self._own_names = {full_name(n, node.get_namespace()): n for n in self.senders}
        self._on_own = on_own
        self._on_foreign = on_foreign
        self.own: dict[bytes, str] = {}          # GID -> node name (the graph's)
        self.foreign: dict[bytes, str] = {}      # GID -> source text
        self._held: deque[tuple[bytes, bytes, float]] = deque()
        self._rcl = _rcl()
        self._message = _SerializedMessage()
        allocator = self._rcl.default_allocator()
        if self._rcl.array_init(ctypes.byref(self._message), 0, ctypes.byref(allocator)):
            raise RuntimeError("rcutils_uint8_array_init failed")
        self._info = _MessageInfo()
        # Built once: the take's arguments and the GID's address (the hot path's allocations).
        self._refs = (ctypes.byref(self._message), ctypes.byref(self._info))
        self._gid_address = ctypes.addressof(self._info) + _MessageInfo.publisher_gid.offset + \
            _Gid.data.offset
        # The rcl subscription, kept out of the node's list so no executor takes from it.
        self._sub = node.create_subscription(msg_type, topic_name, lambda _: None, qos, raw=True)
        node._subscriptions.remove(self._sub)
        steady = Clock(clock_type=ClockType.STEADY_TIME)
        self._doorbell = node.create_timer(0.0, _no_argument(self._drain), clock=steady)
        self._doorbell.cancel()
        self._retry = node.create_timer(RETRY_PERIOD_S, _no_argument(self._retry_held),
                                        clock=steady)
        self._retry.cancel()
        self._destroyed = False
        if self._rcl.set_callback(self._sub.handle.pointer, self._rcl.timer_reset,
                                  self._doorbell.handle.pointer) != RCL_RET_OK:
            raise RuntimeError(f"cannot watch {topic_name}: rcl refused the new-message callback")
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

    def _drain(self) -> None:
        self._doorbell.cancel()     # first: a message arriving from now on rings again
        if self._destroyed:
            return
        take, pointer = self._rcl.take, self._sub.handle.pointer
        message = self._message
        message_ref, info_ref = self._refs
        gid_address, string_at = self._gid_address, ctypes.string_at
        while True:
            ret = take(pointer, message_ref, info_ref, None)
            if ret == RCL_RET_SUBSCRIPTION_TAKE_FAILED:
                return
            if ret != RCL_RET_OK:
                raise RuntimeError(f"rcl_take_serialized_message on {self.topic_name} failed ({ret})")
            data = string_at(message.buffer, message.buffer_length)
            self._dispatch(string_at(gid_address, GID_SIZE), data)
            if self._destroyed:     # a callback ended the node
                return

    def _dispatch(self, gid: bytes, data: bytes) -> None:
        if gid in self.own:
            self._on_own(data)
            return
        source = self.foreign.get(gid)
        if source is not None:
            self._on_foreign(source)
            return
        if self._held and any(g == gid for g, _, _ in self._held):
            self._hold(gid, data)       # keep its order behind its earlier held messages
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

    def _learn(self) -> dict[bytes, str | None]:
        """Read the topic's publishers from discovery and keep each expected node's first one as
        own. Returns GID -> node name (None if not yet named) of every publisher listed."""
        names: dict[bytes, str | None] = {}
        for info in self.node.get_publishers_info_by_topic(self.topic_name):
            gid = bytes(info.endpoint_gid)[:GID_SIZE]
            name = (None if info.node_name in UNKNOWN_NAMES
                    else full_name(info.node_name, info.node_namespace))
            names[gid] = name
            if (name in self._own_names and gid not in self.own and gid not in self.foreign
                    and self._own_names[name] not in self.own.values()):
                self.own[gid] = self._own_names[name]
        return names

    def _identify(self, gid: bytes, give_up: bool = False):
        """True (an expected node's publisher, now kept as own), a foreign source text, or None
        (not yet named while an expected sender is unidentified: hold its messages back)."""
        name = self._learn().get(gid)
        if gid in self.own:
            return True
        if name in self._own_names and self._own_names[name] not in self.own.values():
            self.own[gid] = self._own_names[name]
            return True
        if name is None and not give_up and not self.identified:
            return None
        if name is None:
            source = f"an unnamed publisher (GID {gid.hex()})"
        elif name in self._own_names:
            source = f"{name} (a second node of that name: another graph on this domain?)"
        else:
            source = name
        self.foreign[gid] = source
        return source

    def _hold(self, gid: bytes, data: bytes) -> None:
        if len(self._held) >= HOLD_MAX_MESSAGES:
            old_gid, _, _ = self._held.popleft()
            self._on_foreign(self.foreign.get(old_gid) or
                             f"an unnamed publisher (GID {old_gid.hex()})")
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
        self._rcl.set_callback(self._sub.handle.pointer, None, None)
        self._sub.destroy()
        self.node.destroy_timer(self._doorbell)
        self.node.destroy_timer(self._retry)
        self._rcl.array_fini(ctypes.byref(self._message))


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
            LEARN_PERIOD_S, _no_argument(learn), clock=Clock(clock_type=ClockType.STEADY_TIME))
        node.destroy_node = destroy_node
    subs.append(sub)
    sub._learn()
    if not sub.identified and node._sender_learner.is_canceled():
        node._sender_learner.reset()


def identified_subscription(node, topic, on_own: Callable[[bytes], None],
                            on_foreign: Callable[[str], None], senders: Iterable[str],
                            qos: QoSProfile | None = None) -> IdentifiedSubscription:
    """An IdentifiedSubscription to a contract Topic (its name, type and QoS with a depth of at
    least READER_DEPTH, or `qos`)."""
    if qos is None:
        qos = QoSProfile(history=topic.qos.history, depth=max(topic.qos.depth, READER_DEPTH),
                         reliability=topic.qos.reliability, durability=topic.qos.durability)
    return IdentifiedSubscription(node, topic.name, topic.msg_type, qos, on_own, on_foreign,
                                  senders)
