"""segmenter: online stance detection on force_plate/wrench; one stance/window per stance.

The wrench is taken in the node's stream thread (grf_modal.nodes.stream: outside the executor,
whose wait on every entity of the node would cost more than the samples), which only feeds the
core StanceSegmenter (a few microseconds per sample); a completed stance is encoded with
grf_modal.io.codec and published at once. Rejected samples (NaN, stamps
that do not increase, gaps) and contacts (short, long) are counted in /diagnostics.
"""
from __future__ import annotations

from dataclasses import dataclass
from dataclasses import fields
import secrets
import sys
import threading

from geometry_msgs.msg import WrenchStamped
from std_msgs.msg import Float64MultiArray

from grf_modal.errors import CodecError
from grf_modal.io.codec import encode
from grf_modal.io.codec import window_fields
from grf_modal.io.wrench_cdr import unpack_stamp_fz
from grf_modal.nodes.messages import array_msg
from grf_modal.nodes.parameters import declare_config
from grf_modal.nodes.node import GrfNode
from grf_modal.nodes.node import run
from grf_modal.nodes.qos import stance_qos
from grf_modal.nodes.qos import tentative_qos
from grf_modal.nodes.qos import stream_qos
from grf_modal.params import param
from grf_modal.segment import flag_names
from grf_modal.segment import SegmenterConfig
from grf_modal.segment import StanceSegmenter


@dataclass(frozen=True)
class SegmenterNodeConfig(SegmenterConfig):
    saturation_N: float = param(1e12, 'samples at or above this are flagged saturated (a '
                                'finite default: ROS parameters have no inf)', 'N', gt=0)
    rate_hz: float = param(0.0, 'nominal sample rate; 0 = estimated from the stamps', 'Hz',
                           min=0)
    qos_depth: int = param(5000, 'history depth of the wrench subscription (2.5 s at 2 kHz: '
                           'a stall that long loses no sample)', min=1)
    publish_partial: bool = param(True, 'publish stances cut by the start or end of the '
                                  'stream (flagged)')
    publish_tentative: bool = param(True, 'publish each stance on stance/tentative when its '
                                    'force reaches the edge, before its liftoff is confirmed '
                                    '(the decomposer fits it meanwhile)')

    def core(self) -> SegmenterConfig:
        names = {f.name for f in fields(SegmenterConfig)}
        return SegmenterConfig(**{n: getattr(self, n) for n in names})


class Segmenter(GrfNode):
    NAME = 'segmenter'

    def __init__(self):
        super().__init__('segmenter')
        self.config = declare_config(self, SegmenterNodeConfig)
        self.seg = StanceSegmenter(self.config.core(), rate_hz=self.config.rate_hz)
        self._tentatives(self.config)
        self.pub = self.matched_publisher(Float64MultiArray, 'stance/window', stance_qos())
        self.tentative_pub = self.create_publisher(Float64MultiArray, 'stance/tentative',
                                                   tentative_qos())
        self._lock = threading.Lock()     # the stream thread's feed; parameters, diagnostics
        self.sub = self.stream_subscription(WrenchStamped, 'force_plate/wrench', self._on_wrench,
                                            stream_qos(self.config.qos_depth))
        self._n_msgs, self._n_keys = 0, 0
        self.stream = secrets.randbits(48)         # this run's id in every window
        self.get_logger().info(f'segmenting force_plate/wrench: {self.config.core()}')

    def on_config(self, config):
        with self._lock:
            self.seg.reconfigure(config.core())
            self._tentatives(config)

    def _tentatives(self, config):
        """Let the segmenter make tentative stances only while they are published."""
        self.seg.on_tentative = self._tentative if config.publish_tentative else None

    def _on_wrench(self, batch: list[bytes]):
        with self._lock:
            for data in batch:
                self._sample(data)

    def _sample(self, data: bytes):
        try:
            stamp, fz = unpack_stamp_fz(data)
        except CodecError as exc:
            self.diagnostics.reject('malformed_wrench', str(exc))
            return
        stance = self.seg.push_ns(stamp, fz)
        self._n_msgs += 1
        if len(self.seg.counters) != self._n_keys or self._n_msgs % 64 == 0:
            self._n_keys = len(self.seg.counters)        # a new reason is logged at once
            self.diagnostics.watch(self.seg.counters)
        if stance is not None:
            self._publish(stance)

    def _tentative(self, stance):
        self.tentative_pub.publish(array_msg(encode(window_fields(stance, self.stream))))

    def _publish(self, stance):
        if not stance.complete and not self.config.publish_partial:
            return
        self.pub.publish(array_msg(encode(window_fields(stance, self.stream))))
        flags = ','.join(flag_names(stance.flags)) or 'none'
        self.get_logger().info(
            f'stance {stance.index}: {stance.touchdown_s:.4f}-{stance.liftoff_s:.4f} s, '
            f'foot {stance.foot}, {stance.t.size} samples, offset {stance.offset_N:.1f} N, '
            f'flight noise {stance.flight_noise_N:.1f} N, flags {flags}')

    def diagnostic_values(self):
        with self._lock:                 # reading the noise settles it: never inside a batch
            return {**self.seg.counters, 'baseline_N': self.seg.baseline_N,
                    'flight_noise_N': self.seg.flight_noise_N}

    def close(self):
        for stance in self.seg.flush():
            self._publish(stance)
        self.wait_acked([self.pub], 2.0)
        super().close()


def main(args=None):
    sys.exit(run(Segmenter, args))


if __name__ == '__main__':
    main()
