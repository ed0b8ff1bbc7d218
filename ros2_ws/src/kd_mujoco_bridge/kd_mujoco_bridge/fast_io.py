r"""Executor-free waiting on a few subscriptions (the 1 kHz paths of the bridge and the hold node).

rclpy's executors rebuild a wait set over every entity of the node (services,
the six parameter services, timers, guard conditions) and go through a
generator of tasks for each callback; measured here that costs several hundred
microseconds of CPU per callback, i.e. most of a 1 ms lockstep step.
``SubscriptionPoller`` waits on the given subscriptions only and takes their
messages directly; the node's executor is still spun (rarely) for services and
parameter requests. If the executor takes a message first, it runs the same
callback, so both paths are equivalent.

It uses ``rclpy``'s implementation module (``_rclpy.WaitSet``, the object the
executors use); nothing else of rclpy's internals.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

from rclpy.context import Context
from rclpy.impl.implementation_singleton import rclpy_implementation as _rclpy
from rclpy.subscription import Subscription


class SubscriptionPoller:
    """Block until one of ``subscriptions`` has data, then take its messages."""

    def __init__(self, context: Context, subscriptions: Sequence[Subscription]) -> None:
        self.context = context
        self.subscriptions = list(subscriptions)
        with context.handle:  # type: ignore[union-attr]
            self._wait_set = _rclpy.WaitSet(len(self.subscriptions), 0, 0, 0, 0, 0, context.handle)

    def wait(self, timeout_sec: float) -> list[Subscription]:
        """Wait up to ``timeout_sec`` (wall) for data; the subscriptions that have some (maybe none).

        A wait that finds data ready costs ~10 us; one that times out with a
        zero timeout ~100 us (rmw_fastrtps), so callers wait with real timeouts.
        """
        timeout_ns = max(0, int(timeout_sec * 1e9))
        handles = [s.handle for s in self.subscriptions]
        with self.context.handle:  # type: ignore[union-attr]
            for h in handles:
                h.__enter__()
            try:
                wait_set = self._wait_set
                wait_set.clear_entities()
                for h in handles:
                    wait_set.add_subscription(h)
                wait_set.wait(timeout_ns)
                ready = set(wait_set.get_ready_entities("subscription"))
                return [s for s, h in zip(self.subscriptions, handles) if h.pointer in ready]
            finally:
                for h in handles:
                    h.__exit__(None, None, None)

    @staticmethod
    def take(subscription: Subscription) -> Any | None:
        """The next message of ``subscription``, or None."""
        with subscription.handle:
            taken = subscription.handle.take_message(subscription.msg_type, subscription.raw)
        return None if taken is None else taken[0]

    def dispatch(self, ready: list[Subscription] | None = None) -> int:
        """Take one message of each ``ready`` subscription (default: all) and run its callback.

        Returns how many callbacks ran. One take per readiness keeps the cost
        at one ``take_message`` per message (a take that finds nothing costs as
        much as one that finds a message); remaining messages make the next
        ``wait`` return at once.
        """
        count = 0
        for subscription in self.subscriptions if ready is None else ready:
            msg = self.take(subscription)
            if msg is not None:
                subscription.callback(msg)
                count += 1
        return count
