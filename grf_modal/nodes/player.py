"""player: publish a force-plate recording as force_plate/wrench (WrenchStamped), in real time.

header.stamp = the data's own time + start_offset_s; force in N, z up, frame force_plate.
One player per plate of a multi-plate recording (plate parameter), each in its own namespace
(-r __ns:=/plate1), feeds one pipeline per plate.
Samples are released by the clock from a 500 Hz timer (every sample due is published in the
tick), which holds 2.5 kHz where one message per timer tick cannot.
"""
from __future__ import annotations

from dataclasses import dataclass
import sys

from geometry_msgs.msg import WrenchStamped

from grf_modal.errors import ConfigError
from grf_modal.errors import GrfModalError
from grf_modal.io.recording import default_recording_path
from grf_modal.io.recording import plate_options
from grf_modal.io.recording import read_recording
from grf_modal.nodes.common import declare_config
from grf_modal.params import check
from grf_modal.params import param
from grf_modal.nodes.common import GrfNode
from grf_modal.nodes.common import run
from grf_modal.nodes.common import SamplePlayer
from grf_modal.nodes.common import stream_qos
from grf_modal.nodes.common import TICK_S


@dataclass(frozen=True)
class PlayerConfig:
    file: str = param('', "recording to play (.csv, .mot, .sto, .c3d, bag); '' = the bundled "
                      'treadmill data')
    plate: str = param('', 'one plate of a multi-plate recording: a CSV/.mot column '
                       "(fz_belt1), a C3D plate index (0, 1, ...) or a bag topic; '' = the "
                       "file's vertical force (plates summed)")
    rate: float = param(1.0, 'playback speed factor (1 = real time at the file rate; 0 = as '
                        'fast as possible)', min=0)
    loop: bool = param(False, 'start again at the end (stamps keep increasing by the '
                       'recording length)')
    start_delay_s: float = param(0.0, 'seconds to wait before the first sample', 's', min=0)
    start_offset_s: float = param(0.0, 'added to the data time for header.stamp', 's', min=0)
    wait_for_subscribers: int = param(0, 'wait until this many subscriptions have matched '
                                      '(0 = no wait)', min=0)
    wait_timeout_s: float = param(15.0, 'give up waiting for subscribers after this long',
                                  's', gt=0)
    frame_id: str = param('force_plate', 'header.frame_id of every sample')
    qos_depth: int = param(1000, 'history depth of the reliable publisher', min=1)
    exit_at_end: bool = param(True, 'exit when the recording has been played (ignored with '
                              'loop)')

    def validate(self) -> PlayerConfig:
        check(self)
        return self


class Player(GrfNode):
    NAME = 'player'

    def __init__(self):
        super().__init__('player')
        self.config = cfg = declare_config(self, PlayerConfig)
        try:
            path = cfg.file or str(default_recording_path())
            self.rec = read_recording(path, **plate_options(path, cfg.plate))
        except GrfModalError as exc:
            raise ConfigError(f'file: {exc}') from None
        for warning in self.rec.warnings:
            self.diagnostics.count('reader_warnings')
            self.get_logger().warning(warning)
        self.pub = self.create_publisher(WrenchStamped, 'force_plate/wrench',
                                         stream_qos(cfg.qos_depth))
        self.get_logger().info(
            f'playing {path}: {self.rec.t.size} samples at {self.rec.rate_hz:.1f} Hz, '
            f'rate x{cfg.rate:g}, loop={cfg.loop}')
        self.wait_for_subscriptions([self.pub], cfg.wait_for_subscribers, cfg.wait_timeout_s)
        self.samples = SamplePlayer(self, self.pub, self.rec.t, self.rec.fz, cfg.rate,
                                    cfg.frame_id, cfg.start_delay_s)
        self._lap = 0
        self._lap_s = self.rec.duration_s + 1.0 / self.rec.rate_hz
        self.timer = self.create_timer(TICK_S, self._tick)

    def _tick(self):
        cfg = self.config
        self.samples.publish_due(cfg.start_offset_s + self._lap * self._lap_s)
        if self.samples.done:
            if cfg.loop:
                self._lap += 1
                self.samples.pacer.restart()
            elif cfg.exit_at_end:
                self.samples.finish('finished')


def main(args=None):
    sys.exit(run(Player, args))


if __name__ == '__main__':
    main()
