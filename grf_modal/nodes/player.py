"""player: publish a force-plate recording as force_plate/wrench (WrenchStamped), in real time.

header.stamp = the data's own time + start_offset_s; force in N, z up, frame force_plate.
The file is read as it plays (bounded memory for any length). One player per plate of a
multi-plate recording (plate parameter), each in its own namespace
(-r __ns:=/plate1), feeds one pipeline per plate.
Samples are released by the clock from a pacing thread that sleeps until each is due
(grf_modal.nodes.players.SamplePlayer), which holds 2.5 kHz where one message per timer tick
cannot.
"""
from __future__ import annotations

from dataclasses import dataclass
import math
import sys

from geometry_msgs.msg import WrenchStamped
import numpy as np

from grf_modal.errors import ConfigError
from grf_modal.errors import GrfModalError
from grf_modal.io.formats import FORMATS
from grf_modal.io.recording import default_recording_path
from grf_modal.io.recording import open_recording
from grf_modal.io.recording import plate_options
from grf_modal.nodes.parameters import declare_config
from grf_modal.nodes.node import GrfNode
from grf_modal.nodes.node import run
from grf_modal.nodes.players import SamplePlayer
from grf_modal.nodes.qos import stream_qos
from grf_modal.nodes.players import SubscriberGate
from grf_modal.nodes.players import GATE_S
from grf_modal.params import check
from grf_modal.params import param


@dataclass(frozen=True)
class PlayerConfig:
    file: str = param('', "recording to play (.csv, .mot, .sto, .c3d, bag); '' = the bundled "
                      'treadmill data')
    plate: str = param('', 'one plate of a multi-plate recording: '
                       + '; '.join(f'{f.name}, {f.plate_help}' for f in FORMATS)
                       + "; '' = the file's vertical force (plates summed)")
    rate: float = param(1.0, 'playback speed factor (1 = real time at the file rate; 0 = as '
                        'fast as possible)', min=0)
    loop: bool = param(False, 'start again at the end (stamps keep increasing by the '
                       'recording length)')
    start_delay_s: float = param(0.0, 'seconds to wait before the first sample', 's', min=0)
    start_offset_s: float = param(0.0, 'added to the data time for header.stamp', 's', min=0)
    wait_for_subscribers: int = param(1, 'wait until this many subscriptions have matched '
                                      '(0 = no wait)', min=0)
    wait_timeout_s: float = param(15.0, 'give up waiting for subscribers after this long',
                                  's', gt=0)
    frame_id: str = param('force_plate', 'header.frame_id of every sample')
    qos_depth: int = param(5000, 'history depth of the reliable publisher (2.5 s at 2 kHz: a '
                           'subscriber stalled that long loses no sample)', min=1)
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
        try:                    # the first block now: a file that cannot be read fails here
            self.path = cfg.file or str(default_recording_path())
            stream = self._open()
            first = next(iter(stream))
        except (GrfModalError, StopIteration) as exc:
            raise ConfigError(f'file: {exc or "no samples"}') from None
        rate = 1.0 / float(np.median(np.diff(first.t))) if first.t.size > 1 else float('nan')
        self.pub = self.create_publisher(WrenchStamped, 'force_plate/wrench',
                                         stream_qos(cfg.qos_depth))
        self.get_logger().info(f'playing {self.path} (read as it plays): {rate:.1f} Hz, '
                               f'rate x{cfg.rate:g}, loop={cfg.loop}')
        self.gate = SubscriberGate(self, [self.pub], cfg.wait_for_subscribers,
                                   cfg.wait_timeout_s)
        self._lap, self._lap_s, self._span = 0, 0.0, [math.inf, -math.inf, 0]
        self.samples: SamplePlayer | None = None       # from the moment the gate opens
        self.timer = self.create_timer(GATE_S, self._tick)

    def _open(self):
        return open_recording(self.path, **plate_options(self.path, self.config.plate))

    def _samples(self):
        """Yield (t, fz) of one pass over the recording, block by block.

        (t, fz) of one pass over the recording, block by block; its warnings logged and
        counted at the end of the pass, its span kept for the next lap's stamps.
        """
        stream = self._open()
        first, last, n = math.inf, -math.inf, 0
        try:
            for block in stream:
                first, last, n = min(first, block.t[0]), block.t[-1], n + block.t.size
                yield from zip(block.t.tolist(), block.fz.tolist())
        except GrfModalError as exc:            # a file that changed or broke while playing
            self.diagnostics.reject('read_error', str(exc))
        if self._lap == 0:
            for warning in stream.warnings:
                self.diagnostics.count('reader_warnings')
                self.get_logger().warning(warning)
        self._span = [first, last, n]

    def _tick(self):
        cfg = self.config
        if self.samples is None:
            if not self.gate.ready():
                return
            self.samples = SamplePlayer(self, self.pub, self._samples, cfg.rate, cfg.frame_id,
                                        cfg.start_delay_s, cfg.start_offset_s)
        if self.samples.done:
            if cfg.loop:
                first, last, n = self._span
                period = (last - first) / max(n - 1, 1)
                self._lap += 1
                self._lap_s += last - first + period      # stamps go on increasing
                self.samples.restart(cfg.start_offset_s + self._lap_s)
                self.get_logger().info(f'lap {self._lap + 1}: stamps from '
                                       f'{first + self._lap_s:.6f} s')
            elif cfg.exit_at_end:
                self.samples.finish('finished')

    def close(self):
        if self.samples is not None:
            self.samples.stop()
        super().close()


def main(args=None):
    sys.exit(run(Player, args))


if __name__ == '__main__':
    main()
