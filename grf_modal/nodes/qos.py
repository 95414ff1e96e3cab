"""QoS of the graph's topics and the per-stance subscription that takes both durabilities."""
from __future__ import annotations

from rclpy.event_handler import SubscriptionEventCallbacks
from rclpy.qos import DurabilityPolicy
from rclpy.qos import HistoryPolicy
from rclpy.qos import QoSProfile
from rclpy.qos import ReliabilityPolicy

from grf_modal.nodes.messages import message_key


def stream_qos(depth: int) -> QoSProfile:
    """Reliable, keep-last depth: losses come from history depth, so keep it >= 1000."""
    return QoSProfile(depth=depth, history=HistoryPolicy.KEEP_LAST,
                      reliability=ReliabilityPolicy.RELIABLE)


STANCE_DEPTH = 100


def stance_qos(depth: int = STANCE_DEPTH) -> QoSProfile:
    """Return the QoS of the per-stance topics: reliable, transient_local, keep-last depth.

    Per-stance topics: reliable, transient_local, keep-last depth, so that a subscriber started
    late (a decomposer still compiling, a viewer) receives the recent stances. Volatile
    subscribers match it too.
    """
    return QoSProfile(depth=depth, history=HistoryPolicy.KEEP_LAST,
                      reliability=ReliabilityPolicy.RELIABLE,
                      durability=DurabilityPolicy.TRANSIENT_LOCAL)


def tentative_qos() -> QoSProfile:
    """stance/tentative: reliable, volatile, keep-last 10 (worth something only live)."""
    return QoSProfile(depth=10, history=HistoryPolicy.KEEP_LAST,
                      reliability=ReliabilityPolicy.RELIABLE,
                      durability=DurabilityPolicy.VOLATILE)


class StanceSubscription:
    """A per-stance topic subscribed transient_local, and volatile too when needed.

    Reliable and transient_local: the recent stances of a publisher started earlier; volatile
    too from the moment a volatile publisher appears (a user's script: it cannot match
    transient_local). A transient_local publisher matches both subscriptions, so each of its
    messages arrives twice: the second arrival of a message, by its bytes, through the other
    subscription is dropped (counted as duplicates_dropped); a message repeated through one
    subscription is a real repeat and is passed on. The last 4 * depth distinct messages are
    remembered, by a digest of their bytes.
    """

    def __init__(self, node, msg_type, topic: str, callback, depth: int = STANCE_DEPTH,
                 raw: bool = False):
        self.node, self.msg_type, self.topic, self.callback = node, msg_type, topic, callback
        self.depth, self.raw = depth, raw
        self._arrivals: dict = {}          # message digest -> [arrivals via sub 0, via sub 1]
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
            key = message_key(msg if self.raw else bytes(msg.data))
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
    """Choose the subscription's durability as rosbag2 does.

    What rosbag2 does: subscribe transient_local where every publisher offers it (to get their
    history), else volatile (which matches any publisher).
    """
    qos = stream_qos(depth)
    infos = node.get_publishers_info_by_topic(topic)
    if infos and all(i.qos_profile.durability == DurabilityPolicy.TRANSIENT_LOCAL
                     for i in infos):
        qos.durability = DurabilityPolicy.TRANSIENT_LOCAL
    return qos


def queued(sub, limit: int = 256, with_info: bool = False):
    """Take the messages already waiting in subscription sub (up to limit) at once.

    rclpy's executors take one message per wait of their wait set, and that wait, not the
    callback, is most of the cost of a 2.5 kHz stream (~100 us a message). A callback that
    drains the queue pays it once per batch. This uses the take rclpy's own executor uses
    (Subscription.handle.take_message); where that is missing nothing is drained. with_info:
    each as (message, its rmw message info: source_timestamp and received_timestamp, ns).
    """
    take = getattr(sub.handle, 'take_message', None)
    if take is None:
        return
    for _ in range(limit):
        with sub.handle:
            info = take(sub.msg_type, sub.raw)
        if info is None:
            return
        yield info if with_info else info[0]
