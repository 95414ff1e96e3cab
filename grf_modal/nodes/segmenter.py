"""segmenter: online stance detection on force_plate/wrench; one stance/window per stance.

The callback only feeds the core StanceSegmenter (a few microseconds per sample); a completed
stance is encoded with grf_modal.io.codec and published at once. Rejected samples (NaN, stamps
that do not increase, gaps) and contacts (short, long) are counted in /diagnostics.
"""
from __future__ import annotations

from dataclasses import dataclass
from dataclasses import fields
import secrets
import sys

from geometry_msgs.msg import WrenchStamped
from std_msgs.msg import Float64MultiArray

from grf_modal.errors import CodecError
from grf_modal.errors import ConfigError
from grf_modal.io.codec import encode
from grf_modal.io.codec import window_fields
from grf_modal.io.wrench_cdr import unpack_stamp_fz
from grf_modal.nodes.common import array_msg
from grf_modal.nodes.common import declare_config
from grf_modal.nodes.common import GrfNode
from grf_modal.nodes.common import queued
from grf_modal.nodes.common import run
from grf_modal.nodes.common import stance_qos
from grf_modal.nodes.common import stream_qos
from grf_modal.stance import flag_names
from grf_modal.stance import SegmenterConfig
from grf_modal.stance import StanceSegmenter


@dataclass(frozen=True)
class SegmenterNodeConfig(SegmenterConfig):
    saturation_N: float = 1e12          # a finite default: ROS parameters have no inf
    rate_hz: float = 0.0
    qos_depth: int = 1000
    publish_partial: bool = True

    def validate(self) -> SegmenterNodeConfig:
        super().validate()
        if self.rate_hz < 0:
            raise ConfigError(f'rate_hz must be >= 0 (0 = estimate), got {self.rate_hz}')
        if self.qos_depth < 1:
            raise ConfigError(f'qos_depth must be >= 1, got {self.qos_depth}')
        return self

    def core(self) -> SegmenterConfig:
        names = {f.name for f in fields(SegmenterConfig)}
        return SegmenterConfig(**{n: getattr(self, n) for n in names})


DESCRIPTIONS = {
    'touchdown': 'rise above the baseline that opens a contact (N, or BW)',
    'liftoff': 'fall below this above the baseline ends a contact (N, or BW; < touchdown)',
    'edge': 'touchdown and liftoff are the crossings of this level above the baseline (N, or BW)',
    'adapt_to_noise': 'levels become max(level, k * flight noise SD)',
    'noise_k_touchdown': 'k of the touchdown level (flight noise SDs)',
    'noise_k_liftoff': 'k of the liftoff level (flight noise SDs; < noise_k_touchdown)',
    'noise_window': 'flight samples in the robust noise estimate (samples)',
    'max_smooth_s': 'longest span of the moving average edges use on white noise (s)',
    'warmup_s': 'stream start measured (baseline, noise) before a contact can open (s)',
    'threshold_unit': "'N' or 'BW' (thresholds in multiples of body_weight_N)",
    'body_weight_N': 'body weight for BW thresholds (N)',
    'min_contact_s': 'shorter contacts are rejected as taps (s)',
    'max_contact_s': 'longer contacts are rejected (standing, walking) (s)',
    'min_flight_s': 'a touchdown needs this much flight since the last liftoff (s)',
    'liftoff_confirm_s': 'the force must stay below liftoff this long after the edge (s)',
    'guard_s': 'flight samples this close to an edge do not update the baseline (s)',
    'baseline_tau_s': 'time constant of the flight baseline average (s)',
    'pretrigger_s': 'history kept to refine a touchdown back to the baseline (s)',
    'max_gap_samples': 'longest gap inside a contact that is interpolated (samples)',
    'restart_jump_s': 'a stamp this far back restarts the stream, e.g. a looped bag (s)',
    'saturation_N': 'samples at or above this are flagged saturated (N)',
    'max_abs_N': 'samples beyond +-this are dropped as impossible (N)',
    'drift_warn_N': 'baseline change between stances that flags drift (N)',
    'initial_baseline_N': 'offset assumed to judge whether the stream starts loaded (N)',
    'foot': '0: feet by alternation; 1 or 2: every stance is this foot (a plate or belt '
            'under one foot)',
    'rate_hz': 'nominal sample rate (Hz); 0 = estimated from the stamps',
    'qos_depth': 'history depth of the wrench subscription (>= 1000 for 2.5 kHz)',
    'publish_partial': 'publish stances cut by the start or end of the stream (flagged)',
}


class Segmenter(GrfNode):
    NAME = 'segmenter'

    def __init__(self):
        super().__init__('segmenter')
        self.config = declare_config(self, SegmenterNodeConfig, DESCRIPTIONS)
        self.seg = StanceSegmenter(self.config.core(), rate_hz=self.config.rate_hz)
        self.pub = self.matched_publisher(Float64MultiArray, 'stance/window', stance_qos())
        self.sub = self.create_subscription(WrenchStamped, 'force_plate/wrench', self._on_wrench,
                                            stream_qos(self.config.qos_depth), raw=True)
        self._n_msgs, self._n_keys = 0, 0
        self.stream = secrets.randbits(48)         # this run's id in every window
        self.get_logger().info(f'segmenting force_plate/wrench: {self.config.core()}')

    def on_config(self, config):
        self.seg.reconfigure(config.core())

    def _on_wrench(self, data: bytes):
        self._sample(data)
        for more in queued(self.sub):
            self._sample(more)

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
