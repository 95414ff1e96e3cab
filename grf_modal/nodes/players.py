"""Publish samples at their own timing: the subscriber gate and the sample player."""
from __future__ import annotations

import threading
import time

from grf_modal.errors import stopped_by
from grf_modal.io.wrench_cdr import pack
from grf_modal.stamps import to_ns
from grf_modal.pacing import StreamPacer


TICK_S = 0.002          # pacing timers' period (s): every sample due is published per tick
GATE_S = 0.02           # the players' timer (s): the subscriber gate, a lap's end, the finish
PACE_MAX_S = 0.05       # the pacing thread's longest sleep (s): how soon a stop is seen


class SubscriberGate:
    """A gate that opens once every publisher has matched n subscriptions, or at a timeout.

    Opens once every publisher has matched n subscriptions, or timeout_s after it was made (a
    warning): the first samples of a stream are not lost to discovery (0.1-3 s). Polled from
    the node's timer, never blocking, so the node spins while it waits and a Ctrl-C is taken at
    once; what it waits for, and when it opens, is logged.
    """

    def __init__(self, node, publishers, n: int, timeout_s: float):
        self.node, self.n, self.timeout_s = node, n, timeout_s
        self.pubs = [p for p in publishers if p is not None]
        self.deadline = time.monotonic() + timeout_s
        self.is_open = n <= 0 or not self.pubs
        if not self.is_open:
            node.get_logger().info(f'waiting for {n} subscriber(s) on '
                                   f'{", ".join(p.topic_name for p in self.pubs)} (up to '
                                   f'{timeout_s:g} s)')

    def ready(self) -> bool:
        """Tell whether the subscribers have matched or the time is up (stays True)."""
        if not self.is_open:
            got = min(p.get_subscription_count() for p in self.pubs)
            if got >= self.n:
                self.is_open = True
                self.node.get_logger().info(f'{got} subscriber(s) matched: publishing')
            elif time.monotonic() >= self.deadline:
                self.is_open = True
                self.node.diagnostics.count('subscriber_wait_timeouts')
                self.node.get_logger().warning(f'only {got} of {self.n} subscribers after '
                                               f'{self.timeout_s:g} s; publishing anyway')
        return self.is_open


class SamplePlayer:
    """Force-plate samples published as WrenchStamped CDR bytes at their own timing.

    Force-plate samples published on pub as WrenchStamped CDR bytes at their own timing (a
    StreamPacer), stamped t + offset_s, read one ahead from make() -- an iterable of (t s,
    fz N) -- so a recording of any length plays in bounded memory; for the player and the
    simulator's runner mode. They are published from a thread of its own that sleeps until
    the next sample is due: an rclpy timer wakes through the executor's wait set, every 2 ms
    at best, and its samples went out in bursts up to ~4 ms late (`bench/latency.py`'s
    `late`). The node's timer only watches for the end (done) and restarts a lap (restart).
    """

    def __init__(self, node, pub, make, rate: float, frame_id: str,
                 start_delay_s: float = 0.0, offset_s: float = 0.0):
        self.node, self.pub, self.frame_id = node, pub, frame_id
        self.pacer = StreamPacer(lambda: ((t, (t, f)) for t, f in make()), rate,
                                 start_delay_s=start_delay_s)
        self.offset_s = offset_s
        self.started = time.monotonic()
        self.published = 0
        node.diagnostics.counters.setdefault('samples_out', 0)   # before the thread counts
        self._lock = threading.Lock()        # the pacer and offset: the thread and restart()
        self._wake = threading.Event()
        self._stopping = False
        self._thread = threading.Thread(target=self._run, daemon=True, name='pacer')
        self._thread.start()

    def _run(self) -> None:
        try:
            while not self._stopping:
                self._wake.clear()
                with self._lock:
                    for t, f in self.pacer.due():
                        self.pub.publish(pack(to_ns(t + self.offset_s), float(f),
                                              self.frame_id))
                        self.published += 1
                        self.node.diagnostics.count('samples_out')
                    wait = self.pacer.wait_s()
                if wait > 0:
                    self._wake.wait(min(wait, PACE_MAX_S))
        except Exception as exc:       # a reader's bug, or the node going down under it
            if not self._stopping:
                self.node.thread_failed(stopped_by('in its pacing thread', exc))

    def restart(self, offset_s: float) -> None:
        """Play the stream again from its start (a new lap), stamped t + offset_s."""
        with self._lock:
            self.pacer.restart()
            self.offset_s = offset_s
        self._wake.set()

    def stop(self, timeout_s: float = 1.0) -> None:
        """Stop publishing (the thread ends; nothing is published after)."""
        self._stopping = True
        self._wake.set()
        self._thread.join(timeout_s)

    @property
    def done(self) -> bool:
        return self.pacer.done

    def finish(self, what: str) -> None:
        """End the stream: report the rate, await the acknowledgements, finish the node.

        At the end: the achieved rate in /diagnostics, the subscribers' acknowledgements
        awaited, the node finished with what and the time it took.
        """
        if self.node.finished.done():
            return
        self.stop()
        elapsed = time.monotonic() - self.started
        self.node.diagnostics.counters['achieved_rate_hz'] = self.published / max(elapsed,
                                                                                  1e-9)
        self.node.wait_acked([self.pub], 5.0)
        self.node.finish(f'{what}, {self.published} samples in {elapsed:.2f} s')
