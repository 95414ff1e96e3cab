"""High-rate subscriptions taken in a thread of their own, outside the node's executor.

At each wake-up rclpy's executor builds a wait set of every entity of the node (six parameter
services, the QoS event handlers, the rosout and /diagnostics publishers, the timers) and
waits on it: at 2 kHz that, not the callback, is most of what a stream costs
(``bench/latency.py --py-spy``: ~80 % of the segmenter's CPU, 0.3 of a core). A StreamThread's
subscriptions sit on a node of their own, without parameter services or rosout, which no
executor spins; one thread waits on them alone, with a guard condition that wakes it, as
``rclpy.wait_for_message`` does, and hands each subscription's waiting messages to its callback
as one batch. Topics are resolved by the parent node (its namespace and remappings).
"""
from __future__ import annotations

import threading

import rclpy
from rclpy.event_handler import SubscriptionEventCallbacks
from rclpy.guard_condition import GuardCondition
from rclpy.impl.implementation_singleton import rclpy_implementation as _rclpy

from grf_modal.errors import stopped_by
from grf_modal.nodes.qos import queued

WAIT_NS = 100_000_000           # the longest wait (0.1 s): how soon a stop is seen at worst
BATCH_MAX = 1000                # messages handed over at once, at most


class StreamThread:
    """Subscriptions of parent, each batch of messages given to its callback in one thread."""

    def __init__(self, parent):
        self.parent = parent
        self.node = rclpy.create_node(f'{parent.get_name()}_stream',
                                      namespace=parent.get_namespace(), context=parent.context,
                                      start_parameter_services=False, enable_rosout=False,
                                      use_global_arguments=False)
        self._wake = GuardCondition(None, None, context=parent.context)
        self._lock = threading.Lock()
        self._subs: list = []            # (subscription, callback of a list of messages, info)
        self._changed = True
        self._stopping = False
        self._thread: threading.Thread | None = None

    def subscribe(self, msg_type, topic: str, on_batch, qos, raw: bool = True,
                  with_info: bool = False):
        """Subscribe to topic (as parent resolves it); on_batch(messages) in the thread.

        with_info: each message as (message, its rmw message info) (grf_modal.nodes.qos.queued).
        """
        sub = self.node.create_subscription(
            msg_type, self.parent.resolve_topic_name(topic), lambda _: None, qos, raw=raw,
            event_callbacks=SubscriptionEventCallbacks(use_default_callbacks=False))
        with self._lock:
            self._subs.append((sub, on_batch, with_info))
            self._changed = True
        self._wake.trigger()
        return sub

    def start(self, on_error) -> None:
        """Start the thread; on_error(text) if a callback raises (the thread then ends)."""
        self._thread = threading.Thread(target=self._run, args=(on_error,), daemon=True,
                                        name=f'{self.node.get_name()}')
        self._thread.start()

    def stop(self, timeout_s: float) -> bool:
        """Stop the thread and destroy the subscriptions; False if it did not end in time."""
        self._stopping = True
        self._wake.trigger()
        if self._thread is not None:
            self._thread.join(timeout_s)
            if self._thread.is_alive():
                return False
        self.node.destroy_node()
        self._wake.destroy()
        return True

    def _run(self, on_error) -> None:
        context = self.parent.context
        try:
            while not self._stopping:
                if self._changed:
                    with self._lock:
                        subs, self._changed = list(self._subs), False
                    wait_set = _rclpy.WaitSet(len(subs), 1, 0, 0, 0, 0, context.handle)
                wait_set.clear_entities()
                for sub, _, _ in subs:
                    wait_set.add_subscription(sub.handle)
                wait_set.add_guard_condition(self._wake.handle)
                wait_set.wait(WAIT_NS)
                ready = wait_set.get_ready_entities('subscription')
                for sub, on_batch, with_info in subs:
                    if sub.handle.pointer in ready:
                        batch = list(queued(sub, BATCH_MAX, with_info))
                        if batch:
                            on_batch(batch)
        except BaseException as exc:     # the node can no longer do its job
            on_error(stopped_by('in its stream thread', exc))
