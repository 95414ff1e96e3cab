"""bag_player: replay an MCAP bag into the graph with its original timing.

Ours, or rosbag2's, split files included; with a rate factor, loop, topic selection, a start offset
and optional /clock.

Messages are published as the serialized bytes stored in the bag (no decode/encode), on
publishers of the recorded types; topics whose type is not installed are skipped and counted.
The bag is read as it is replayed, one message ahead: memory does not grow with its length.
"""
from __future__ import annotations

from dataclasses import dataclass
import os
from pathlib import Path
import sys
import time

from rosgraph_msgs.msg import Clock

from grf_modal.errors import BagError
from grf_modal.errors import ConfigError
from grf_modal.io.bag_reader import RawBag
from grf_modal.nodes.parameters import declare_config
from grf_modal.nodes.node import GrfNode
from grf_modal.nodes.messages import message_class
from grf_modal.nodes.node import run
from grf_modal.nodes.qos import stream_qos
from grf_modal.pacing import StreamPacer
from grf_modal.nodes.players import SubscriberGate
from grf_modal.nodes.players import TICK_S
from grf_modal.params import check
from grf_modal.params import param
from grf_modal.stamps import split_ns


@dataclass(frozen=True)
class BagPlayerConfig:
    bag: str = param('', 'bag directory (rosbag2, metadata.yaml + .mcap files) or a single '
                     '.mcap file')
    rate: float = param(1.0, 'replay speed factor (1 = original timing; 0 = as fast as '
                        'possible)', min=0)
    loop: bool = param(False, 'replay again at the end')
    topics: tuple = param(('',), "topics to replay; [''] = all")
    start_offset_s: float = param(0.0, 'skip this much of the bag from its start', 's', min=0)
    clock: bool = param(False, 'publish /clock from the bag time (for use_sim_time nodes)')
    wait_for_subscribers: int = param(1, 'wait until every replayed topic has this many '
                                      'subscriptions', min=0)
    wait_timeout_s: float = param(15.0, 'give up waiting for subscribers after this long',
                                  's', gt=0)
    qos_depth: int = param(1000, 'history depth of each reliable publisher', min=2)
    ack_timeout_s: float = param(5.0, 'longest wait for subscribers to acknowledge a burst',
                                 's', gt=0)
    exit_at_end: bool = param(True, 'exit when the bag has been replayed (ignored with loop)')

    def validate(self) -> BagPlayerConfig:
        if not self.bag:
            raise ConfigError('bag must name a bag directory or .mcap file')
        check(self)
        return self


class BagPlayer(GrfNode):
    NAME = 'bag_player'

    def __init__(self):
        super().__init__('bag_player')
        self.config = cfg = declare_config(self, BagPlayerConfig)
        wanted = {t for t in cfg.topics if t} or None
        self.bag = RawBag(cfg.bag, wanted)
        try:
            connections = self.bag.connections()
        except BagError as exc:
            raise ConfigError(f'bag: {exc}') from None
        self.pubs = {}
        for topic, msgtype in connections:
            if topic in self.pubs:
                continue
            try:
                self.pubs[topic] = self.create_publisher(message_class(msgtype), topic,
                                                         stream_qos(cfg.qos_depth))
            except ValueError as exc:
                self.pubs[topic] = None
                self.diagnostics.reject('unknown_type', f'{topic}: {exc}')
        if not connections:
            self.get_logger().warning(f'{cfg.bag}: no messages to replay')
        self.clock_pub = self.create_publisher(Clock, '/clock', 10) if cfg.clock else None
        self.get_logger().info(f'replaying {cfg.bag} on '
                               f'{sorted(t for t, p in self.pubs.items() if p)}')
        self.gate = SubscriberGate(self, self.pubs.values(), cfg.wait_for_subscribers,
                                   cfg.wait_timeout_s)
        self.pacer: StreamPacer | None = None          # from the moment the gate opens
        self.timer = self.create_timer(TICK_S, self._tick)

    def _records(self):
        """Yield (log time s, record) of the replayed records as they are due.

        (log time s, record) of the replayed records, read from the bag as they are due;
        the bag's warnings are logged and counted once it has been read through.
        """
        first = None
        for record in self.bag:
            stamp = record[2]
            first = stamp if first is None else first
            if stamp - first >= self.config.start_offset_s * 1e9 and \
                    self.pubs.get(record[0]) is not None:
                yield stamp * 1e-9, record
        for text in self.bag.warnings:
            self.diagnostics.count('bag_warnings')
            self.get_logger().warning(text)

    def _tick(self):
        if self.pacer is None:
            if not self.gate.ready():
                return
            self.pacer = StreamPacer(self._records, self.config.rate)
            self._started = time.monotonic()
        unacked: dict[str, int] = {}
        for topic, _, stamp, data in self.pacer.due():
            pub = self.pubs[topic]
            # A burst (many messages at one log time) must not outrun the history: past half
            # of it, wait until every subscriber acknowledged (rosbag2's --wait-for-all-acked).
            # The replay's clock stands still meanwhile (up to a heartbeat period: 50 ms with
            # the shipped profile, Fast DDS's default 3 s): were the messages after the burst
            # due at once to catch up, each tick would be a burst again and the replay would
            # crawl at half a history per heartbeat.
            unacked[topic] = unacked.get(topic, 0) + 1
            if unacked[topic] > self.config.qos_depth // 2:
                held = time.monotonic()
                self.diagnostics.count('burst_ack_waits')
                self.wait_acked([pub], self.config.ack_timeout_s)
                self.pacer.hold(time.monotonic() - held)
                unacked[topic] = 1
            pub.publish(data)
            self.diagnostics.count(f'messages_out[{topic}]')
            if self.clock_pub is not None:
                msg = Clock()
                msg.clock.sec, msg.clock.nanosec = split_ns(stamp)
                self.clock_pub.publish(msg)
        if self.pacer.done:
            if self.config.loop:
                self.pacer.restart()
            elif self.config.exit_at_end and not self.finished.done():
                self.wait_acked(list(self.pubs.values()), self.config.ack_timeout_s)
                self.finish(f'finished: {self.pacer.released} messages in '
                            f'{time.monotonic() - self._started:.2f} s')


HEARTBEAT_PROFILE = Path(__file__).resolve().parents[1] / 'resources' / 'fastdds_bag_player.xml'


PROFILE_VARS = ('FASTRTPS_DEFAULT_PROFILES_FILE', 'FASTDDS_DEFAULT_PROFILES_FILE')


def main(args=None):
    # Fast DDS reads its profiles when rclpy creates the participant: a 50 ms heartbeat, so
    # that a burst's wait for acknowledgements is not Fast DDS's default 3 s (a user's own
    # profile file wins)
    if not any(os.environ.get(k) for k in PROFILE_VARS):
        os.environ['FASTRTPS_DEFAULT_PROFILES_FILE'] = str(HEARTBEAT_PROFILE)
    sys.exit(run(BagPlayer, args))


if __name__ == '__main__':
    main()
