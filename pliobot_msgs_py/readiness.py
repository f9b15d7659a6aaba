"""Start a node's part of the lockstep loop only once its own publishers reach their readers.

With the nodes as separate processes, DDS discovery of each writer-reader pair finishes in its
own time (on a loaded host, seconds after another pair). The sim waits for the readers of its
own topics before tick 0, but it cannot see whether, say, the mission's setpoint publisher has
matched the recorder; messages published before a reader matches never reach it (volatile
QoS), so a recording would miss the first setpoints. So the mission subscribes to /clock (and
the controller to the state) only when its publisher has matched its readers, and the sim, which
counts those subscriptions before tick 0, does not start before the whole graph is connected.
"""

from __future__ import annotations

from typing import Callable

from rclpy.clock import Clock, ClockType


def when_matched(node, publisher, min_subscribers: int, then: Callable[[], None],
                 poll_period_s: float = 0.005) -> None:
    """Call `then()` once `publisher` has matched `min_subscribers` readers: now if it has,
    else from a timer of `node` polling every `poll_period_s` of wall time (destroyed after the
    call). Wall time, not the node's clock: with use_sim_time, sim time stands still until the
    sim starts, which is what this waits for."""
    if min_subscribers < 0:
        raise ValueError(f"min_subscribers = {min_subscribers!r} must be >= 0")
    if publisher.get_subscription_count() >= min_subscribers:
        then()
        return
    timer = None

    def poll() -> None:
        if publisher.get_subscription_count() >= min_subscribers:
            node.destroy_timer(timer)
            then()

    timer = node.create_timer(poll_period_s, poll, clock=Clock(clock_type=ClockType.STEADY_TIME))
