"""decomposer: fit the modal model to every stance/window; publish stance/modes and the fitted
curve on model/wrench (at the stance's stamps, offset added back, to overlay the raw wrench)."""
from __future__ import annotations

from dataclasses import dataclass
import sys

from geometry_msgs.msg import WrenchStamped
from std_msgs.msg import Float64MultiArray

from grf_modal.errors import CodecError
from grf_modal.errors import ConfigError
from grf_modal.fitting import fit_stance
from grf_modal.fitting import METHODS
from grf_modal.fitting import warm_up
from grf_modal.io.codec import decode_window
from grf_modal.io.codec import encode
from grf_modal.io.codec import modes_fields
from grf_modal.modal_model import evaluate
from grf_modal.modal_model import features
from grf_modal.nodes.common import array_dims
from grf_modal.nodes.common import array_msg
from grf_modal.nodes.common import declare_config
from grf_modal.nodes.common import GrfNode
from grf_modal.nodes.common import run
from grf_modal.nodes.common import stream_qos
from grf_modal.nodes.common import wrench
from grf_modal.stamps import to_ns
from grf_modal.stance import PARTIAL


@dataclass(frozen=True)
class DecomposerConfig:
    method: str = 'joint'
    publish_model: bool = True
    frame_id: str = 'force_plate'
    max_nfev: int = 500

    def validate(self) -> DecomposerConfig:
        if self.method not in METHODS:
            raise ConfigError(f"method must be one of {', '.join(METHODS)}, got {self.method!r}")
        if self.max_nfev < 10:
            raise ConfigError(f'max_nfev must be >= 10, got {self.max_nfev}')
        return self


DESCRIPTIONS = {
    'method': "'joint' (default: stagewise then joint refinement) or 'stagewise' (thesis)",
    'publish_model': 'publish the fitted curve on model/wrench',
    'frame_id': 'header.frame_id of model/wrench',
    'max_nfev': 'evaluation budget of each least-squares run',
}


class Decomposer(GrfNode):
    NAME = 'decomposer'

    def __init__(self):
        super().__init__('decomposer')
        self.config = declare_config(self, DecomposerConfig, DESCRIPTIONS)
        self.modes_pub = self.matched_publisher(Float64MultiArray, 'stance/modes', 100)
        self.model_pub = self.matched_publisher(WrenchStamped, 'model/wrench', stream_qos(1000))
        # Subscribe only once the compiled solver is loaded, so the first stance is not delayed.
        self.get_logger().info(f'fit kernels ready in {warm_up():.2f} s')
        self.sub = self.create_subscription(Float64MultiArray, 'stance/window', self._on_window,
                                            100)
        self.get_logger().info(f'fitting stance/window with the {self.config.method} method')

    def _on_window(self, msg):
        self.diagnostics.count('windows_in')
        try:
            w = decode_window(array_dims(msg), msg.data)
        except CodecError as exc:
            self.diagnostics.reject('malformed_window', str(exc))
            return
        index, flags = int(w['index']), int(w['flags'])
        if flags & PARTIAL:
            self.diagnostics.count('skipped_partial')
            return
        fit = fit_stance(w['t_s'], w['fz_N'], method=self.config.method,
                         max_nfev=self.config.max_nfev)
        feats = features(fit.params, w['liftoff_s'] - w['touchdown_s']) if fit.ok else None
        self.modes_pub.publish(array_msg(encode(modes_fields(
            index, w['touchdown_s'], w['liftoff_s'], flags, fit, feats, int(w['foot'])))))
        self.diagnostics.count('stances_fitted' if fit.ok else 'fit_failures')
        self.diagnostics.count('fit_ms_total', 1e3 * fit.wall_time_s)
        if not fit.ok:
            self.get_logger().warning(f'stance {index}: fit failed ({fit.status}: '
                                      f'{fit.message})')
            return
        self.get_logger().info(f'stance {index}: NRMSE {fit.nrmse_pct:.2f} %, '
                               f'{1e3 * fit.wall_time_s:.1f} ms, {fit.status}')
        if self.config.publish_model:
            t = w['t_s']
            curve = evaluate(fit.params, t - t[0]) + w['offset_N']
            for ti, fi in zip(t, curve):
                self.model_pub.publish(wrench(to_ns(ti), float(fi), self.config.frame_id))


def main(args=None):
    sys.exit(run(Decomposer, args))


if __name__ == '__main__':
    main()
