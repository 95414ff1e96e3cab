"""Shared adapter pieces of the nodes: parameters from a config dataclass, diagnostics, pacing,
message conversion and the main() of every node. No science here."""
from __future__ import annotations

from dataclasses import fields
from dataclasses import replace
import faulthandler
import importlib
import signal
import sys
import math
import threading
import time
import traceback

from diagnostic_msgs.msg import DiagnosticArray
from diagnostic_msgs.msg import DiagnosticStatus
from diagnostic_msgs.msg import KeyValue
from rcl_interfaces.msg import FloatingPointRange
from rcl_interfaces.msg import IntegerRange
from rcl_interfaces.msg import ParameterDescriptor
from rcl_interfaces.msg import SetParametersResult
import rclpy
from rclpy.duration import Duration
from rclpy.node import Node
from rclpy.task import Future
from rclpy.event_handler import PublisherEventCallbacks
from rclpy.event_handler import SubscriptionEventCallbacks
from rclpy.exceptions import InvalidParameterValueException
from rclpy.executors import SingleThreadedExecutor
from rclpy.qos import DurabilityPolicy
from rclpy.qos import HistoryPolicy
from rclpy.qos import QoSProfile
from rclpy.qos import ReliabilityPolicy
from rclpy.signals import SignalHandlerOptions
from std_msgs.msg import Float64MultiArray
from std_msgs.msg import MultiArrayDimension

from grf_modal.errors import ConfigError
from grf_modal.io.wrench_cdr import pack
from grf_modal.params import bounds
from grf_modal.params import describe
from grf_modal.params import rule_text
from grf_modal.stamps import to_ns

EXIT_CONFIG = 2
EXIT_ERROR = 1                  # a callback raised: the node stopped
SPIN_WAIT_S = 0.1               # the spinner's longest wait: how soon it sees a stop
JOIN_S = 5.0                    # how long a stop waits for a callback in progress


def stream_qos(depth: int) -> QoSProfile:
    """Reliable, keep-last depth: losses come from history depth, so keep it >= 1000."""
    return QoSProfile(depth=depth, history=HistoryPolicy.KEEP_LAST,
                      reliability=ReliabilityPolicy.RELIABLE)


STANCE_DEPTH = 100


def stance_qos(depth: int = STANCE_DEPTH) -> QoSProfile:
    """Per-stance topics: reliable, transient_local, keep-last depth, so that a subscriber
    started late (a decomposer still compiling, a viewer) receives the recent stances.
    Volatile subscribers match it too."""
    return QoSProfile(depth=depth, history=HistoryPolicy.KEEP_LAST,
                      reliability=ReliabilityPolicy.RELIABLE,
                      durability=DurabilityPolicy.TRANSIENT_LOCAL)


class StanceSubscription:
    """A per-stance topic subscribed reliable and transient_local (the recent stances of a
    publisher started earlier), and volatile too from the moment a volatile publisher
    appears (a user's script: it cannot match transient_local). A transient_local publisher
    matches both subscriptions, so each of its messages arrives twice: the second arrival of
    a message, by its bytes, through the other subscription is dropped (counted as
    duplicates_dropped); a message repeated through one subscription is a real repeat and is
    passed on. The last 4 * depth distinct messages are remembered."""

    def __init__(self, node, msg_type, topic: str, callback, depth: int = STANCE_DEPTH,
                 raw: bool = False):
        self.node, self.msg_type, self.topic, self.callback = node, msg_type, topic, callback
        self.depth, self.raw = depth, raw
        self._arrivals: dict = {}          # message bytes -> [arrivals via sub 0, via sub 1]
        self.subs = [node.create_subscription(
            msg_type, topic, lambda m: self._deliver(m, 0), stance_qos(depth), raw=raw,
            event_callbacks=SubscriptionEventCallbacks(incompatible_qos=self._add_volatile))]

    def _add_volatile(self, _event):
        if len(self.subs) == 1:
            self.node.get_logger().info(f'{self.topic}: a volatile publisher; subscribing '
                                        'volatile too')
            self.subs.append(self.node.create_subscription(
                self.msg_type, self.topic, lambda m: self._deliver(m, 1),
                stream_qos(self.depth), raw=self.raw))

    def _deliver(self, msg, via: int):
        if len(self.subs) > 1:              # only then can a message arrive twice
            key = msg if self.raw else bytes(msg.data)
            seen = self._arrivals.pop(key, [0, 0])
            seen[via] += 1
            self._arrivals[key] = seen      # (re)inserted last: the oldest go first
            while len(self._arrivals) > 4 * self.depth:
                del self._arrivals[next(iter(self._arrivals))]
            if seen[via] <= seen[1 - via]:  # its twin came through the other subscription
                self.node.diagnostics.count('duplicates_dropped')
                return
        self.callback(msg)


def offered_qos(node, topic: str, depth: int) -> QoSProfile:
    """What rosbag2 does: subscribe transient_local where every publisher offers it (to get
    their history), else volatile (which matches any publisher)."""
    qos = stream_qos(depth)
    infos = node.get_publishers_info_by_topic(topic)
    if infos and all(i.qos_profile.durability == DurabilityPolicy.TRANSIENT_LOCAL
                     for i in infos):
        qos.durability = DurabilityPolicy.TRANSIENT_LOCAL
    return qos


def declare_config(node, cls):
    """Declare every field of config dataclass cls as a parameter, its descriptor from the
    field's schema (grf_modal.params: description, unit, rule; a FloatingPointRange or
    IntegerRange where it has bounds, so that `ros2 param describe` lists them), build and
    validate the config; run-time sets are validated the same way and refused (old value
    kept) with the rule in the reason."""
    defaults = cls()
    for f in fields(cls):
        # dynamic typing so that `-p rate:=2` (an integer) is accepted for a double;
        # types are checked by _check_types with a message naming the parameter
        try:
            node.declare_parameter(f.name, getattr(defaults, f.name),
                                   descriptor(f, getattr(defaults, f.name)))
        except InvalidParameterValueException as exc:
            # rclpy's own exception names neither the parameter's rule nor its value
            raise ConfigError(f'{f.name} must be {rule_text(f)} ({exc})') from None

    def current():
        return cls(**{f.name: _coerce(cls, f.name, node.get_parameter(f.name).value)
                      for f in fields(cls)})

    cfg = _validated(cls, current)

    def on_set(params):
        try:
            names = {f.name for f in fields(cls)}
            changes = {p.name: _coerce(cls, p.name, p.value) for p in params if p.name in names}
            new = replace(node.config, **changes)
            _check_types(cls, new)
            new.validate()
        except (ConfigError, TypeError) as exc:
            return SetParametersResult(successful=False, reason=str(exc))
        node.config = new
        node.on_config(new)
        return SetParametersResult(successful=True)

    node.add_on_set_parameters_callback(on_set)
    return cfg


INT64 = (-2 ** 63, 2 ** 63 - 1)       # an integer range's open ends


def descriptor(f, default) -> ParameterDescriptor:
    """The ROS descriptor of a config field: description with unit and rule, the range."""
    d = ParameterDescriptor(description=describe(f), dynamic_typing=True,
                            additional_constraints=rule_text(f))
    limits = bounds(f)
    if limits is not None and isinstance(default, float):
        d.floating_point_range = [FloatingPointRange(from_value=float(limits[0]),
                                                     to_value=float(limits[1]), step=0.0)]
    elif limits is not None and isinstance(default, int) and not isinstance(default, bool):
        low, high = (int(v) if math.isfinite(v) else INT64[v > 0] for v in limits)
        d.integer_range = [IntegerRange(from_value=low, to_value=high, step=1)]
    return d


def _coerce(cls, name, value):
    """An integer given for a double parameter becomes a float."""
    default = getattr(cls(), name)
    if isinstance(default, float) and isinstance(value, int) and not isinstance(value, bool):
        return float(value)
    return value


def _check_types(cls, cfg):
    defaults = cls()
    for f in fields(cls):
        want, got = type(getattr(defaults, f.name)), getattr(cfg, f.name)
        if want in (list, tuple) and isinstance(got, (list, tuple)):
            continue
        if not isinstance(got, want):
            raise ConfigError(f'{f.name} must be a {want.__name__}, got {got!r}')


def _validated(cls, current):
    cfg = current()
    _check_types(cls, cfg)
    return cfg.validate()


class GrfNode(Node):
    """Base of every grf_modal node: a config, diagnostics, and a Future that completes when
    the node's job is done (players at the end of their data)."""

    NAME = 'grf_modal'

    def __init__(self, name: str):
        super().__init__(name)
        self.finished = Future()
        self.diagnostics = Diagnostics(self)

    def on_config(self, config) -> None:
        """Called after a run-time parameter change was accepted."""

    def diagnostic_values(self) -> dict:
        """Counters of the node's core objects, merged into each /diagnostics message."""
        return {}

    def matched_publisher(self, msg_type, topic: str, qos):
        """A publisher that logs each change of its matched subscriptions ("<topic>: N
        subscriber(s) matched"): discovery is visible in the log, and tests wait on it."""
        def on_matched(info):
            self.get_logger().info(f'{topic}: {info.current_count} subscriber(s) matched')
        return self.create_publisher(msg_type, topic, qos,
                                     event_callbacks=PublisherEventCallbacks(matched=on_matched))

    def wait_acked(self, publishers, timeout_s: float) -> None:
        """Block until every subscriber acknowledged every message of these reliable
        publishers (a writer that exits at once loses what is still in flight); a timeout is
        counted and logged."""
        for pub in publishers:
            if pub is not None and not pub.wait_for_all_acked(Duration(seconds=timeout_s)):
                self.diagnostics.count('ack_timeouts')
                self.get_logger().warning(f'{pub.topic_name}: not acknowledged by every '
                                          f'subscriber in {timeout_s} s')

    def finish(self, message: str) -> None:
        """The node's job is done: log, publish the diagnostics, let main() return."""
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


TICK_S = 0.002          # pacing timers' period (s): every sample due is published per tick
LOG_EVERY = 1000        # a rejection reason is logged at its first and every 1000th count


class Diagnostics:
    """Counters published on /diagnostics (DiagnosticArray) every period_s."""

    def __init__(self, node, period_s: float = 1.0):
        self.node = node
        self.counters: dict[str, float] = {}
        self._pub = node.create_publisher(DiagnosticArray, '/diagnostics', 10)
        self._timer = node.create_timer(period_s, self.publish)
        self._logged: dict[str, float] = {}

    def count(self, key: str, n: float = 1) -> None:
        self.counters[key] = self.counters.get(key, 0) + n

    def reject(self, reason: str, detail: str = '') -> None:
        """Count a rejection and log it by the policy of _log."""
        key = f'rejected_{reason}'
        self.count(key)
        self._log(key, self.counters[key], detail)

    def watch(self, counters) -> None:
        """Log the rejections a science-core object counted in its own counters (keys
        rejected_*, and stream_restarts) by the policy of _log; call it after feeding it."""
        for key, n in counters.items():
            if key.startswith('rejected') or key == 'stream_restarts':
                self._log(key, n, 'counted in /diagnostics')

    def _log(self, key: str, n: float, detail: str) -> None:
        """The logging policy of every rejection: the first of each reason, then once per
        LOG_EVERY more (a line per bad sample would flood the log at 2.5 kHz)."""
        last = self._logged.get(key, 0)
        if n > last and (last == 0 or n // LOG_EVERY > last // LOG_EVERY):
            self.node.get_logger().warning(f'{key} x{int(n)}: {detail}')
        self._logged[key] = n

    def publish(self) -> None:
        values = dict(self.counters)
        values.update(self.node.diagnostic_values())
        status = DiagnosticStatus(
            level=DiagnosticStatus.WARN if any(k.startswith('rejected') and v
                                               for k, v in values.items())
            else DiagnosticStatus.OK,
            name=f'grf_modal: {self.node.get_fully_qualified_name()}',
            message='running', hardware_id='force_plate',
            values=[KeyValue(key=k, value=f'{v:g}' if isinstance(v, (int, float)) else str(v))
                    for k, v in sorted(values.items())])
        msg = DiagnosticArray(status=[status])
        msg.header.stamp = self.node.get_clock().now().to_msg()
        self._pub.publish(msg)


class SubscriberGate:
    """Opens once every publisher has matched n subscriptions, or timeout_s after it was
    made (a warning): the first samples of a stream are not lost to discovery (0.1-3 s).
    Polled from the node's timer, never blocking, so the node spins while it waits and a
    Ctrl-C is taken at once; what it waits for, and when it opens, is logged."""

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
        """True from the moment the subscribers have matched or the time is up."""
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
    """Force-plate samples published on pub as WrenchStamped CDR bytes at their own timing (a
    StreamPacer polled by a TICK_S timer: every sample due per tick), read one ahead from
    make() -- an iterable of (t s, fz N) -- so a recording of any length plays in bounded
    memory; for the player and the simulator's runner mode."""

    def __init__(self, node, pub, make, rate: float, frame_id: str,
                 start_delay_s: float = 0.0):
        self.node, self.pub, self.frame_id = node, pub, frame_id
        self.pacer = StreamPacer(lambda: ((t, (t, f)) for t, f in make()), rate,
                                 start_delay_s=start_delay_s)
        self.started = time.monotonic()
        self.published = 0

    def publish_due(self, offset_s: float = 0.0) -> None:
        """Publish the samples due now, stamped t + offset_s."""
        for t, f in self.pacer.due():
            self.pub.publish(pack(to_ns(t + offset_s), float(f), self.frame_id))
            self.published += 1
            self.node.diagnostics.count('samples_out')

    @property
    def done(self) -> bool:
        return self.pacer.done

    def finish(self, what: str) -> None:
        """At the end: the achieved rate in /diagnostics, the subscribers' acknowledgements
        awaited, the node finished with what and the time it took."""
        if self.node.finished.done():
            return
        elapsed = time.monotonic() - self.started
        self.node.diagnostics.counters['achieved_rate_hz'] = self.published / max(elapsed,
                                                                                  1e-9)
        self.node.wait_acked([self.pub], 5.0)
        self.node.finish(f'{what}, {self.published} samples in {elapsed:.2f} s')


class StreamPacer:
    """Release the items of (time_s, item) pairs at their times (s from the first) scaled by
    1/rate on the monotonic clock, reading one pair ahead: memory does not grow with the
    stream. make() gives a fresh iterable (again on restart). rate 0 releases as fast as the
    caller takes them, at most burst per call."""

    def __init__(self, make, rate: float, burst: int = 5000, start_delay_s: float = 0.0):
        self.make, self.rate, self.burst = make, rate, burst
        self.restart(start_delay_s)

    def restart(self, start_delay_s: float = 0.0) -> None:
        self._items = iter(self.make())
        self._head = next(self._items, None)
        self._first = self._head[0] if self._head is not None else 0.0
        self._t0 = time.monotonic() + start_delay_s
        self.released = 0

    def due(self):
        """The items due now, in order (advances as they are taken)."""
        now = time.monotonic() - self._t0
        if now < 0:
            return
        limit = now * self.rate + self._first if self.rate > 0 else math.inf
        n = 0
        while self._head is not None and self._head[0] <= limit and (
                self.rate > 0 or n < self.burst):
            item = self._head[1]
            self._head = next(self._items, None)
            self.released += 1
            n += 1
            yield item

    @property
    def done(self) -> bool:
        return self._head is None


def queued(sub, limit: int = 256):
    """The messages already waiting in subscription sub (up to limit), taken at once.

    rclpy's executors take one message per wait of their wait set, and that wait, not the
    callback, is most of the cost of a 2.5 kHz stream (~100 us a message). A callback that
    drains the queue pays it once per batch. This uses the take rclpy's own executor uses
    (Subscription.handle.take_message); where that is missing nothing is drained.
    """
    take = getattr(sub.handle, 'take_message', None)
    if take is None:
        return
    for _ in range(limit):
        with sub.handle:
            info = take(sub.msg_type, sub.raw)
        if info is None:
            return
        yield info[0]


def array_msg(dims_data) -> Float64MultiArray:
    dims, data = dims_data
    msg = Float64MultiArray()
    msg.layout.dim = [MultiArrayDimension(label=label, size=size, stride=offset)
                      for label, size, offset in dims]
    msg.data = data
    return msg


def array_dims(msg):
    return [(d.label, d.size, d.stride) for d in msg.layout.dim]


def message_class(msgtype: str):
    """The Python class of 'pkg/msg/Type'; ValueError if it is not installed."""
    try:
        pkg, kind, name = msgtype.split('/')
        return getattr(importlib.import_module(f'{pkg}.{kind}'), name)
    except (ValueError, ImportError, AttributeError):
        raise ValueError(f'message type {msgtype!r} is not installed') from None


def run(node_cls, args=None) -> int:
    """main() of every node: build it, spin it in a background thread, and wait in the main
    thread (where Python signal handlers run) for SIGINT/SIGTERM, node.finished or the end of
    the spinner. The spinner takes one wait at a time (at most SPIN_WAIT_S each) and ends once
    asked to, so it is joined before executor.shutdown() (which destroys what a running wait
    uses). close() then runs while the context is still valid (final stances, diagnostics,
    the bag summary), and only then is rclpy shut down. A ConfigError at start-up ends with
    exit code 2; an exception in a callback (or in the executor itself) is logged with its
    traceback and ends the node at once, still closed in order, with exit code 1 (it never
    sits idle until stopped). SIGUSR1 writes every thread's stack to stderr (Graph.stop asks
    for it before it kills a node)."""
    rclpy.init(args=args, signal_handler_options=SignalHandlerOptions.NO)
    faulthandler.register(signal.SIGUSR1, all_threads=True)   # every thread's stack, to stderr
    stop = threading.Event()
    for sig in (signal.SIGINT, signal.SIGTERM):
        signal.signal(sig, lambda *_: stop.set())
    node = None
    try:
        node = node_cls()
    except ConfigError as exc:
        print(f'{node_cls.NAME}: invalid parameter: {exc}', file=sys.stderr)
        rclpy.try_shutdown()
        return EXIT_CONFIG
    executor = SingleThreadedExecutor()
    executor.add_node(node)
    failed: list[str] = []

    def spin():
        try:
            while not stop.is_set():
                executor.spin_once(timeout_sec=SPIN_WAIT_S)
        except BaseException as exc:     # a callback raised: the node can no longer do its job
            failed.append(f'stopped by an error in a callback: {type(exc).__name__}: {exc}\n'
                          f'{"".join(traceback.format_tb(exc.__traceback__))}')
        finally:
            stop.set()

    spinner = threading.Thread(target=spin, daemon=True)
    spinner.start()
    node.finished.add_done_callback(lambda _: stop.set())
    try:
        while not stop.wait(0.1):
            pass
        spinner.join(timeout=JOIN_S)
        if spinner.is_alive():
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
