"""Start a node's part of the lockstep loop only once its own publishers reach their readers.

With the nodes as separate processes, DDS discovery of each writer-reader pair finishes in its
own time (on a loaded host, seconds after another pair). The sim waits for the readers of its
own topics before tick 0, but it cannot see whether, say, the mission's setpoint publisher has
matched the recorder; messages published before a reader matches never reach it (volatile
QoS), so a recording would miss the first setpoints. So the mission subscribes to /clock (and
the controller to the state) only when its publisher has matched its readers, and the sim, which
counts those subscriptions before tick 0, does not start before the whole graph is connected.

That is the writer side of each pair. The reader side can lag it: a writer may count a reader
that does not know the writer yet, and what it sends meanwhile is resent only from its history
(100 deep on the per-tick topics). So the recorder, the one reader outside the lockstep loop,
subscribes to /clock (which the sim counts) only once its other per-tick subscriptions have
each matched a publisher from their own side (`when_heard`).
"""

from __future__ import annotations

from collections.abc import Callable

from rclpy.clock import Clock, ClockType


def when_matched(
    node, publisher, min_subscribers: int, then: Callable[[], None], poll_period_s: float = 0.005
) -> None:
    """Call `then()` once `publisher` has matched `min_subscribers` readers: now if it has,
    else from a timer of `node` polling every `poll_period_s` of wall time (destroyed after the
    call). Wall time, not the node's clock: with use_sim_time, sim time stands still until the
    sim starts, which is what this waits for."""
    if min_subscribers < 0:
        raise ValueError(f"min_subscribers = {min_subscribers!r} must be >= 0")
    _when(node, lambda: publisher.get_subscription_count() >= min_subscribers, then, poll_period_s)


def when_heard(node, subscriptions, then: Callable[[], None], poll_period_s: float = 0.005) -> None:
    """Call `then()` once every subscription in `subscriptions` has matched at least one
    publisher from its own side (the reader side of discovery, which may lag the writer side
    that `when_matched` sees); polled as `when_matched` does."""
    subscriptions = list(subscriptions)
    _when(
        node,
        lambda: all(sub.get_publisher_count() >= 1 for sub in subscriptions),
        then,
        poll_period_s,
    )


def _when(node, ready: Callable[[], bool], then: Callable[[], None], poll_period_s: float) -> None:
    """`then()` now if `ready()`, else from a STEADY_TIME timer of `node` that polls `ready`
    and is destroyed before the call."""
    if ready():
        then()
        return
    timer = None

    def poll() -> None:
        if ready():
            node.destroy_timer(timer)
            then()

    timer = node.create_timer(poll_period_s, poll, clock=Clock(clock_type=ClockType.STEADY_TIME))
