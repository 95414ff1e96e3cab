"""simulator: LPM GRFs for comparison (mode 'compare') or a synthetic runner (mode 'runner').

compare: for each stance/window, the chosen LPM (catalogue parameters, or fitted to the stance
when fit is true) aligned to the touchdown is published on lpm/wrench at the stance's stamps;
when the stance's stance/modes has arrived too, lpm/comparison carries the NRMSE of the LPM and
of the modal fit against the measured stance. model 'identified': the two-mass LPM identified
from the stance's own modes (grf_modal.model.identification), published once both have arrived; a
stance whose modes no positive body reproduces is counted (not_identifiable) and skipped.
runner: force_plate/wrench from the LPM's stance repeated at step_frequency_hz, with flights
between, at sample_rate_hz (seeded noise optional), so the graph runs with no dataset.
"""
from __future__ import annotations

from dataclasses import dataclass
import sys

from geometry_msgs.msg import WrenchStamped
import numpy as np
from std_msgs.msg import Float64MultiArray

from grf_modal.errors import CodecError
from grf_modal.errors import ConfigError
from grf_modal.model.identification import identify
from grf_modal.model.identification import NotIdentifiable
from grf_modal.io.schema import COMPARISON_FIELDS
from grf_modal.io.codec import decode_window
from grf_modal.io.codec import encode
from grf_modal.io.wrench_cdr import pack
from grf_modal.lpm import fittable
from grf_modal.lpm import get_model
from grf_modal.lpm import MODELS
from grf_modal.lpm.fitting import fit_lpm
from grf_modal.lpm.fitting import model_grf
from grf_modal.model.modal_model import ModalParams
from grf_modal.model.modal_model import nrmse_pct
from grf_modal.model.modal_model import PARAM_NAMES
from grf_modal.nodes.messages import array_dims
from grf_modal.nodes.messages import modes_of
from grf_modal.nodes.messages import array_msg
from grf_modal.nodes.parameters import declare_config
from grf_modal.nodes.node import GrfNode
from grf_modal.nodes.node import run
from grf_modal.nodes.players import SamplePlayer
from grf_modal.nodes.qos import stance_qos
from grf_modal.nodes.qos import StanceSubscription
from grf_modal.nodes.qos import stream_qos
from grf_modal.nodes.players import SubscriberGate
from grf_modal.nodes.players import GATE_S
from grf_modal.params import check
from grf_modal.params import param
from grf_modal.stamps import to_ns
from grf_modal.synthetic import runner_stream

IDENTIFIED = 'identified'      # the two-mass LPM identified from each stance's modes
PENDING_MAX = 200              # stances kept waiting for their other half (window or modes)


@dataclass(frozen=True)
class SimulatorConfig:
    mode: str = param('compare', "'compare': an LPM beside each measured stance; 'runner': a "
                      'synthetic stream', choices=('compare', 'runner'))
    model: str = param('lpm3_soft', "LPM of the catalogue (grf-modal models lists them), or "
                       "'identified': the two-mass LPM identified from each stance's modes",
                       choices=(*sorted(MODELS), IDENTIFIED))
    fit: bool = param(False, "compare mode: fit the model's free parameters to each stance")
    body_mass_kg: float = param(75.08, 'runner body mass for fitted models', 'kg', gt=0)
    step_frequency_hz: float = param(2.0, 'runner mode: steps per second (2 leaves a flight '
                                     'after the longest catalogue stance, 0.44 s)', 'Hz', gt=0)
    sample_rate_hz: float = param(1000.0, 'runner mode: force-plate sample rate', 'Hz', gt=0)
    n_steps: int = param(20, 'runner mode: number of stances to publish', min=1)
    noise_N: float = param(0.0, 'runner mode: white noise SD added to every sample', 'N',
                           min=0)
    seed: int = param(0, 'runner mode: noise seed')
    rate: float = param(1.0, 'runner mode: speed factor (1 = real time)', min=0)
    frame_id: str = param('force_plate', 'header.frame_id of published wrenches')
    wait_for_subscribers: int = param(0, 'runner mode: wait for this many subscriptions '
                                      'first', min=0)
    qos_depth: int = param(1000, 'history depth of the reliable wrench publishers', min=1)

    def validate(self) -> SimulatorConfig:
        check(self)
        if self.model == IDENTIFIED and (self.mode != 'compare' or self.fit):
            raise ConfigError(f"model {IDENTIFIED!r} is for compare mode without fit")
        return self


class Simulator(GrfNode):
    NAME = 'simulator'

    def __init__(self):
        super().__init__('simulator')
        self.config = cfg = declare_config(self, SimulatorConfig)
        self.model = get_model(cfg.model) if cfg.model != IDENTIFIED else None
        self.samples: SamplePlayer | None = None     # the runner mode's, once its gate opens
        if cfg.mode == 'runner':
            self._start_runner()
        else:
            self.lpm_pub = self.create_publisher(WrenchStamped, 'lpm/wrench',
                                                 stream_qos(cfg.qos_depth))
            self.cmp_pub = self.create_publisher(Float64MultiArray, 'lpm/comparison',
                                                 stance_qos())
            # per stance index: the LPM's (touchdown, NRMSE) and the modal fit's NRMSE, paired
            # by _compare; with model identified, windows and fits wait for each other
            self.lpm_nrmse, self.modal = {}, {}
            self.windows, self.modal_params = {}, {}
            self.subs = [StanceSubscription(self, Float64MultiArray, topic, callback)
                         for topic, callback in (('stance/window', self._on_window),
                                                 ('stance/modes', self._on_modes))]
        self.get_logger().info(f'{cfg.mode} mode with {cfg.model}')

    def _start_runner(self):
        cfg = self.config
        try:
            self.t, self.f, self.n_stances = runner_stream(
                self.model, cfg.step_frequency_hz, cfg.sample_rate_hz, cfg.n_steps,
                noise_N=cfg.noise_N, seed=cfg.seed)
        except ValueError as exc:
            raise ConfigError(f'step_frequency_hz: {exc}') from None
        self.pub = self.create_publisher(WrenchStamped, 'force_plate/wrench',
                                         stream_qos(cfg.qos_depth))
        self.gate = SubscriberGate(self, [self.pub], cfg.wait_for_subscribers, 15.0)
        self.diagnostics.counters['stances_simulated'] = self.n_stances
        self.create_timer(GATE_S, self._tick)

    def _tick(self):
        if self.samples is None:
            if not self.gate.ready():
                return
            self.samples = SamplePlayer(self, self.pub,
                                        lambda: zip(self.t.tolist(), self.f.tolist()),
                                        self.config.rate, self.config.frame_id)
        if self.samples.done:
            self.samples.finish(f'runner finished: {self.n_stances} stances')

    def _on_window(self, msg):
        try:
            w = decode_window(array_dims(msg), msg.data)
        except CodecError as exc:
            self.diagnostics.reject('malformed_window', str(exc))
            return
        if not w.complete:
            return
        self._trim()
        index = w.index
        if self.model is None:
            self.windows[index] = w
            self._identified(index)
            return
        t = w.t - w.t[0]
        if self.config.fit:
            build, start = fittable(self.config.model, self.config.body_mass_kg)
            res = fit_lpm(build, start, t, w.fz)
            lpm = model_grf(build, list(res.params.values()), list(res.params), t)
        else:
            tl, fl = self.model.stance(w.rate_hz)
            lpm = np.interp(t, tl, fl, right=0.0)
        self._publish(w, lpm)

    def _publish(self, w, lpm):
        """Publish the LPM's GRF of stance w and its half of the comparison.

        The LPM's GRF of stance w on lpm/wrench at its stamps, and its half of the
        comparison.
        """
        for ti, fi in zip(w.t, lpm + w.offset_N):
            self.lpm_pub.publish(pack(to_ns(ti), float(fi), self.config.frame_id))
        self.lpm_nrmse[w.index] = (w.touchdown_s, nrmse_pct(w.fz, lpm))
        self._compare(w.index)

    def _identified(self, index):
        """Identify the LPM of a stance whose window and modes have both arrived."""
        if index not in self.windows or index not in self.modal_params:
            return
        w, (params, modes_used) = self.windows.pop(index), self.modal_params.pop(index)
        t = w.t - w.t[0]
        try:
            lpm = identify(params, modes_used).grf(t)
        except NotIdentifiable as exc:
            self.modal.pop(index, None)
            self.diagnostics.reject('not_identifiable', f'stance {index}: {exc}')
            return
        self._publish(w, lpm)

    def _on_modes(self, msg):
        m = modes_of(self, msg)
        if m is None:
            return
        if m['revised'] == 1.0:          # compared (identified) once, with the stance's first fit
            self.diagnostics.count('revisions_not_compared')
            return
        self._trim()
        index = int(m['index'])
        self.modal[index] = m['nrmse_pct']
        if self.model is None:
            if not np.isfinite(m['G1']):                 # a failed fit: nothing to identify
                self.modal.pop(index)
                self.windows.pop(index, None)
                return
            self.modal_params[index] = (ModalParams.from_array([m[k] for k in PARAM_NAMES]),
                                        int(m['modes_used']))
            self._identified(index)
            return
        self._compare(index)

    def _trim(self):
        """Forget the oldest stances whose other half never came (bounded memory)."""
        for pending in (self.lpm_nrmse, self.modal, self.windows, self.modal_params):
            while len(pending) > PENDING_MAX:
                pending.pop(min(pending))

    def _compare(self, index):
        if index not in self.lpm_nrmse or index not in self.modal:
            return
        touchdown, lpm_nrmse = self.lpm_nrmse.pop(index)
        fields = dict(zip(COMPARISON_FIELDS,
                          (index, touchdown, lpm_nrmse, self.modal.pop(index))))
        self.cmp_pub.publish(array_msg(encode(fields)))
        self.diagnostics.count('comparisons')

    def close(self):
        if self.samples is not None:
            self.samples.stop()
        super().close()


def main(args=None):
    sys.exit(run(Simulator, args))


if __name__ == '__main__':
    main()
