"""recorder: write topics to a rosbag2 directory in MCAP storage (zstd chunks).

Subscriptions are raw (the CDR bytes go to the file untouched) and taken in the node's stream
thread (grf_modal.nodes.stream), which hands them to a writer thread (BagWriterThread): a disk
that stalls delays the file, not the taking, so the subscriptions' history does not overflow.
Each topic's type is taken from the graph when it appears; chunks are closed and the file
flushed every flush_period_s (a SIGKILL loses at most that and the writer's 20 ms);
SIGINT/SIGTERM close the bag cleanly (summary + metadata.yaml).

Per-stance topics (stance/window, stance/modes, lpm/comparison, runner/modes) are subscribed
twice: volatile (any publisher, a user's script too) and transient_local (so a publisher that
appears later -- a restarted decomposer -- has what it published before the match delivered
from its history);
a message arriving through both is written once (a digest of its bytes is remembered for the
last SEEN_MAX messages of the topic).
"""
from __future__ import annotations

from collections import OrderedDict
from dataclasses import dataclass
from datetime import datetime
import sys

from rclpy.qos import DurabilityPolicy

from grf_modal.errors import BagError
from grf_modal.errors import ConfigError
from grf_modal.io.bag_writer import BagWriter
from grf_modal.io.bag_writer import BagWriterThread
from grf_modal.nodes.parameters import declare_config
from grf_modal.nodes.node import GrfNode
from grf_modal.nodes.node import JOIN_S
from grf_modal.nodes.messages import message_class
from grf_modal.nodes.messages import message_key
from grf_modal.nodes.qos import offered_qos
from grf_modal.nodes.node import run
from grf_modal.nodes.qos import stance_qos
from grf_modal.params import check
from grf_modal.params import param

# the project's topics are subscribed at once (no wait for discovery); others when they appear
KNOWN_TYPES = {'force_plate/wrench': 'geometry_msgs/msg/WrenchStamped',
               'model/wrench': 'geometry_msgs/msg/WrenchStamped',
               'lpm/wrench': 'geometry_msgs/msg/WrenchStamped',
               'stance/window': 'std_msgs/msg/Float64MultiArray',
               'stance/modes': 'std_msgs/msg/Float64MultiArray',
               'lpm/comparison': 'std_msgs/msg/Float64MultiArray',
               'runner/modes': 'std_msgs/msg/Float64MultiArray',
               '/diagnostics': 'diagnostic_msgs/msg/DiagnosticArray'}
DEFAULT_TOPICS = list(KNOWN_TYPES)[:-1]
PER_STANCE = ('stance/window', 'stance/modes', 'lpm/comparison', 'runner/modes')
SEEN_MAX = 4096


@dataclass(frozen=True)
class RecorderConfig:
    output: str = param('', "bag directory to create; '' = grf_modal_<date>_<time> in the "
                        'working directory')
    topics: tuple = param(tuple(DEFAULT_TOPICS), 'topics to record (relative names resolve '
                          'in the node namespace)')
    flush_period_s: float = param(0.5, 'close the chunk and flush the file this often: the '
                                  'loss bound on kill', 's', gt=0, max=1)
    qos_depth: int = param(1000, 'history depth of each subscription (>= 1000 for 2.5 kHz)',
                           min=1)
    max_queued: int = param(100_000, 'messages waiting for the disk at most (20 s at 5 kHz); '
                            'more are dropped and counted', min=1)
    discovery_period_s: float = param(0.2, 'how often to look for the recorded topics in the '
                                      'graph', 's', gt=0)

    def validate(self) -> RecorderConfig:
        check(self)
        if not self.topics:
            raise ConfigError('topics must name at least one topic')
        return self


class Recorder(GrfNode):
    NAME = 'recorder'

    def __init__(self):
        super().__init__('recorder')
        self.config = cfg = declare_config(self, RecorderConfig)
        out = cfg.output or datetime.now().strftime('grf_modal_%Y%m%d_%H%M%S')
        try:
            self.bag = BagWriterThread(BagWriter(out, flush_period_s=cfg.flush_period_s),
                                       max_queued=cfg.max_queued)
        except (BagError, OSError) as exc:
            raise ConfigError(f'output: {exc}') from None
        self.wanted = {self.resolve_topic_name(t): t for t in cfg.topics}
        self.subs = {}
        self.seen: dict[str, OrderedDict] = {}     # per-stance topic -> digests written lately
        self.timer = self.create_timer(cfg.discovery_period_s, self._discover)
        self.get_logger().info(f'recording {sorted(self.wanted)} to {out}')
        for name, given in self.wanted.items():
            if given in KNOWN_TYPES:
                self._subscribe(name, KNOWN_TYPES[given])
        self._discover()

    def _discover(self):
        for name, types in self.get_topic_names_and_types():
            if name in self.wanted and name not in self.subs:
                self._subscribe(name, types[0])

    def _subscribe(self, name, msgtype):
        try:
            cls = message_class(msgtype)
            self.bag.add_topic(name, msgtype)
        except (ValueError, BagError) as exc:
            self.diagnostics.reject('unknown_type', f'{name}: {exc}')
            self.subs[name] = None
            return
        if name.endswith(PER_STANCE):
            volatile = stance_qos(self.config.qos_depth)
            volatile.durability = DurabilityPolicy.VOLATILE
            profiles = [volatile, stance_qos()]
            self.seen[name] = OrderedDict()
        else:
            profiles = [offered_qos(self, name, self.config.qos_depth)]
        self.subs[name] = [self._subscription(cls, name, qos) for qos in profiles]
        self.get_logger().info(f'recording {name} ({msgtype})')

    def _subscription(self, cls, name, qos):
        return self.stream_subscription(cls, name, lambda batch: self._on_batch(name, batch),
                                        qos, with_info=True)

    def _on_batch(self, topic, batch: list[tuple[bytes, dict]]):
        """Queue a batch of (CDR bytes, message info) for the bag, each message once.

        Its log time is when the middleware received it and its publish time when it was sent
        (rmw's received and source timestamps, as rosbag2 records them; the node's clock where
        the middleware gives none).
        """
        now = self.get_clock().now().nanoseconds
        seen = self.seen.get(topic)
        if seen is not None:
            batch = [(data, info) for data, info in batch if self._first_time(seen, data)]
        stamped = []
        for data, info in batch:
            received = info.get('received_timestamp') or now
            stamped.append((data, received, info.get('source_timestamp') or received))
        if not self.bag.put(topic, stamped):
            self.get_logger().error(
                f'{topic}: {len(batch)} message(s) dropped: {self.config.max_queued} wait for '
                'the disk (counted in /diagnostics)', throttle_duration_sec=1.0)

    @staticmethod
    def _first_time(seen: OrderedDict, data: bytes) -> bool:
        key = message_key(data)
        if key in seen:                     # the same message through the other subscription
            return False
        seen[key] = None
        if len(seen) > SEEN_MAX:
            seen.popitem(last=False)
        return True

    def start_streams(self, on_error) -> None:
        self.bag.start(on_error)
        super().start_streams(on_error)

    def diagnostic_values(self):
        return {**{f'messages[{k}]': v for k, v in self.bag.counts().items()},
                'rejected_writer_queue_full': self.bag.dropped}

    def close(self):
        if self.bag.close(JOIN_S):
            counts = ', '.join(f'{k}: {v}' for k, v in self.bag.counts().items())
            self.get_logger().info(f'closed {self.bag.path} ({counts})')
            super().close()
        else:                              # its thread still holds the bag: no counts to read
            self.get_logger().error(f'the bag writer did not end within {JOIN_S:g} s: '
                                    f'{self.bag.path} needs grf-modal bag-repair')


def main(args=None):
    sys.exit(run(Recorder, args))


if __name__ == '__main__':
    main()
