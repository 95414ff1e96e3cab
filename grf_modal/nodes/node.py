"""GrfNode, the base of every node, and run(), the main() of every node."""
from __future__ import annotations

import faulthandler
import signal
import sys
import threading

import rclpy
from rclpy.duration import Duration
from rclpy.node import Node
from rclpy.task import Future
from rclpy.event_handler import PublisherEventCallbacks
from rclpy.executors import SingleThreadedExecutor
from rclpy.signals import SignalHandlerOptions

from grf_modal import heap
from grf_modal.errors import ConfigError
from grf_modal.errors import stopped_by
from grf_modal.nodes.diagnostics import Diagnostics
from grf_modal.nodes.stream import StreamThread


EXIT_CONFIG = 2


EXIT_ERROR = 1                  # a callback raised: the node stopped


SPIN_WAIT_S = 0.1               # the spinner's longest wait: how soon it sees a stop


JOIN_S = 5.0                    # how long a stop waits for a callback in progress


class GrfNode(Node):
    """Base of every grf_modal node: a config, diagnostics and a finished Future.

    The Future completes when the node's job is done (players at the end of their data).
    """

    NAME = 'grf_modal'

    def __init__(self, name: str):
        super().__init__(name)
        self.finished = Future()
        self.diagnostics = Diagnostics(self)
        self.streams: StreamThread | None = None
        self._on_stream_error = None             # set by run(), which starts the stream thread

    def stream_subscription(self, msg_type, topic: str, on_batch, qos, raw: bool = True,
                            with_info: bool = False):
        """Subscribe to a high-rate topic outside the executor (grf_modal.nodes.stream).

        on_batch(messages) runs in the stream thread, with each batch of waiting messages
        (with_info: each with its rmw message info).
        """
        if self.streams is None:
            self.streams = StreamThread(self)
            if self._on_stream_error is not None:      # made after run() started the node
                self.streams.start(self._on_stream_error)
        return self.streams.subscribe(msg_type, topic, on_batch, qos, raw=raw,
                                      with_info=with_info)

    def start_streams(self, on_error) -> None:
        """Start the stream thread, now or once made; on_error(text) if it fails."""
        self._on_stream_error = on_error
        if self.streams is not None:
            self.streams.start(on_error)

    def thread_failed(self, reason: str) -> None:
        """End the node as a failed callback does (exit 1): a thread of its own raised.

        reason: grf_modal.errors.stopped_by's. Before run() started the node, only logged.
        """
        if self._on_stream_error is not None:
            self._on_stream_error(reason)
        else:
            self.get_logger().error(reason)

    def on_config(self, config) -> None:
        """React to a run-time parameter change once it is accepted (a hook)."""

    def diagnostic_values(self) -> dict:
        """Counters of the node's core objects, merged into each /diagnostics message."""
        return {}

    def matched_publisher(self, msg_type, topic: str, qos):
        """Create a publisher that logs each change of its matched subscriptions.

        A publisher that logs each change of its matched subscriptions ("<topic>: N
        subscriber(s) matched"): discovery is visible in the log, and tests wait on it.
        """
        def on_matched(info):
            self.get_logger().info(f'{topic}: {info.current_count} subscriber(s) matched')
        return self.create_publisher(msg_type, topic, qos,
                                     event_callbacks=PublisherEventCallbacks(matched=on_matched))

    def wait_acked(self, publishers, timeout_s: float) -> None:
        """Block until every subscriber acknowledged every message of these publishers.

        Reliable publishers only: a writer that exits at once loses what is still in
        flight. A timeout is counted and logged.
        """
        for pub in publishers:
            if pub is not None and not pub.wait_for_all_acked(Duration(seconds=timeout_s)):
                self.diagnostics.count('ack_timeouts')
                self.get_logger().warning(f'{pub.topic_name}: not acknowledged by every '
                                          f'subscriber in {timeout_s} s')

    def finish(self, message: str) -> None:
        """End the node's job: log, publish the diagnostics, let main() return."""
        if not self.finished.done():
            self.get_logger().info(message)
            self.diagnostics.publish()
            self.finished.set_result(True)

    def close(self) -> None:
        """Release resources before destroy_node: final diagnostics, published and logged."""
        self.diagnostics.publish()
        values = {**self.diagnostics.counters, **self.diagnostic_values()}
        self.get_logger().info('counters: ' + ', '.join(
            f'{k}={v:g}' if isinstance(v, (int, float)) else f'{k}={v}'
            for k, v in sorted(values.items())))


def run(node_cls, args=None) -> int:
    """Build a node, spin it in a background thread and wait for the end.

    main() of every node: build it, spin it in a background thread, and wait in the main thread
    (where Python signal handlers run) for SIGINT/SIGTERM, node.finished or the end of the
    spinner. The spinner takes one wait at a time (at most SPIN_WAIT_S each) and ends once
    asked to, so it is joined (and the node's stream thread, if it has one) before
    executor.shutdown(), which destroys what a running wait uses. close() then runs while the
    context is still valid (final stances, diagnostics, the bag summary), and only then is
    rclpy shut down. A ConfigError at start-up ends with exit code 2; an exception in a
    callback (of the executor, of the stream thread or of a player's pacing thread) is logged
    with its traceback and ends the node at once, still closed in order, with exit code 1 (it
    never sits idle until stopped). SIGUSR1 writes every thread's stack to stderr (Graph.stop
    asks for it before it kills a node). Once built (its fit kernels warmed up), the node's
    objects are frozen out of the collector (heap.freeze): a full collection then scans only
    what the stream allocates.
    """
    rclpy.init(args=args, signal_handler_options=SignalHandlerOptions.NO)
    faulthandler.register(signal.SIGUSR1, all_threads=True)   # every thread's stack, to stderr
    stop = threading.Event()
    # A handler only notes the signal: Event.set() there could deadlock the main thread, which
    # may hold the Event's lock inside stop.wait() when the signal comes (a segmenter hung so).
    signalled: list[int] = []
    for sig in (signal.SIGINT, signal.SIGTERM):
        signal.signal(sig, lambda signum, _: signalled.append(signum))
    node = None
    try:
        node = node_cls()
    except ConfigError as exc:
        print(f'{node_cls.NAME}: invalid parameter: {exc}', file=sys.stderr)
        rclpy.try_shutdown()
        return EXIT_CONFIG
    heap.freeze()
    executor = SingleThreadedExecutor()
    executor.add_node(node)
    failed: list[str] = []

    def spin():
        try:
            while not stop.is_set():
                executor.spin_once(timeout_sec=SPIN_WAIT_S)
        except BaseException as exc:     # a callback raised: the node can no longer do its job
            failed.append(stopped_by('in a callback', exc))
        finally:
            stop.set()

    def fail(reason: str) -> None:
        failed.append(reason)
        stop.set()

    spinner = threading.Thread(target=spin, daemon=True)
    node.start_streams(fail)             # first: a callback's threads can report a failure
    spinner.start()
    node.finished.add_done_callback(lambda _: stop.set())
    try:
        while not signalled and not stop.wait(0.1):
            pass
        stop.set()
        spinner.join(timeout=JOIN_S)
        streams_ended = node.streams is None or node.streams.stop(JOIN_S)
        if spinner.is_alive() or not streams_ended:
            failed.append(f'a callback did not return within {JOIN_S:g} s of the stop (its '
                          'stack: SIGUSR1)')
    finally:
        for reason in failed:
            node.get_logger().error(reason)
        executor.shutdown(timeout_sec=2.0)
        node.close()
        node.destroy_node()
        rclpy.try_shutdown()
    return EXIT_ERROR if failed else 0
