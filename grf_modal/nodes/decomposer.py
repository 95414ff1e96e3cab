"""decomposer: fit the modal model to every stance/window and publish the modes.

It publishes stance/modes and the fitted curve on model/wrench (at the stance's stamps, offset
added back, to overlay the raw wrench), and after each stance its foot's runner model on
runner/modes (grf_modal.offline.running_runner: estimated in a worker process; a stance's
runner fields and mode2_pole are under its foot's estimate after the foot's previous stance,
from its 11th on after its stance runner_every before).

It subscribes before its fit kernels load (15 s on a first run, when numba compiles them):
windows queue in the subscription's history meanwhile. stance/window and stance/modes are
transient_local, so a decomposer started late fits the segmenter's recent stances; a ledger of
the (stream, index) keys it published keeps a restarted decomposer from publishing a stance
twice.
"""
from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path
import sys

from geometry_msgs.msg import WrenchStamped
import numpy as np
from std_msgs.msg import Float64MultiArray

from grf_modal.fit.consensus import Proposal
from grf_modal.fit.consensus import RunningConsensus
from grf_modal.errors import CodecError
from grf_modal.errors import ConfigError
from grf_modal.fit.fitting import METHODS
from grf_modal.fit.fitting import MODES
from grf_modal.fit.fitting import fit_stance
from grf_modal.fit.fitting import FitResult
from grf_modal.fit.status import PRIOR_BUDGET_PCT
from grf_modal.fit.profile import load_profile
from grf_modal.fit.fitting import warm_up
from grf_modal.io.codec import decode_window
from grf_modal.io.codec import encode
from grf_modal.io.codec import modes_fields
from grf_modal.io.codec import runner_modes_fields
from grf_modal.io.wrench_cdr import pack
from grf_modal.ledger import default_path
from grf_modal.ledger import Ledger
from grf_modal.model.modal_model import evaluate
from grf_modal.nodes.messages import array_dims
from grf_modal.nodes.messages import array_msg
from grf_modal.nodes.parameters import declare_config
from grf_modal.nodes.node import GrfNode
from grf_modal.nodes.node import run
from grf_modal.nodes.qos import stance_qos
from grf_modal.nodes.qos import tentative_qos
from grf_modal.nodes.qos import StanceSubscription
from grf_modal.nodes.qos import stream_qos
from grf_modal.params import check
from grf_modal.params import param
from grf_modal.offline.rows import fit_row
from grf_modal.offline.running_runner import RunnerFailed
from grf_modal.offline.running_runner import RunningRunner
from grf_modal.stamps import to_ns


EARLY_MAX = 8            # tentative fits kept waiting for their windows
RUNNER_POLL_S = 0.05     # how often the runner's finished estimates are published


@dataclass(frozen=True)
class DecomposerConfig:
    method: str = param('joint', "'joint': stagewise then joint refinement; 'stagewise': "
                        'the thesis method', choices=METHODS)
    publish_model: bool = param(True, 'publish the fitted curve on model/wrench')
    frame_id: str = param('force_plate', 'header.frame_id of model/wrench')
    max_nfev: int = param(500, 'evaluation budget of each least-squares run', min=10)
    queue_depth: int = param(1000, 'windows the subscription holds while the fit kernels '
                             'load', min=100)
    ledger: str = param('', "file of the stances published ('' = "
                        "$ROS_HOME/grf_modal/<node>.ledger, 'none' = memory only)")
    prior: str = param('running', "'running': a weak prior toward each foot's consensus; "
                       "'none': the free fit", choices=('running', 'none'))
    prior_window: int = param(20, 'stances of a foot in its running consensus', min=1)
    prior_min_stances: int = param(5, 'a foot is fitted free until it has this many stances '
                                   '(<= prior_window)', min=1)
    prior_budget_pct: float = param(PRIOR_BUDGET_PCT, "the most NRMSE (points) the prior may "
                                    "cost a stance against its free fit", gt=0)
    profile: str = param('', "a runner profile (grf-modal fit --save-profile): each foot "
                         "fitted with its saved consensus from the first stance, instead of "
                         "the running one ('' = none)")
    modes: str = param('auto', "'auto': with or without the overdamped mode, by BIC; '3': "
                       'always three', choices=MODES)
    runner: bool = param(True, "estimate each foot's runner model and publish it on "
                         'runner/modes (a worker process)')
    runner_window: int = param(60, "a foot's last stances its runner model is estimated "
                               'from', min=3)
    runner_every: int = param(5, 'past its 10th stance, re-estimate a foot\'s runner model '
                              'after every this many (and give a stance the estimate this '
                              'many stances back)', min=1)

    def validate(self) -> DecomposerConfig:
        check(self)
        if self.prior_min_stances > self.prior_window:
            raise ConfigError(f'prior_min_stances must be >= 1 and <= prior_window, got '
                              f'{self.prior_min_stances}')
        return self


class Decomposer(GrfNode):
    NAME = 'decomposer'

    def __init__(self):
        super().__init__('decomposer')
        self.config = cfg = declare_config(self, DecomposerConfig)
        path = (None if cfg.ledger == 'none' else
                Path(cfg.ledger) if cfg.ledger else default_path(self.get_fully_qualified_name()))
        try:
            self.ledger = Ledger(path)
        except OSError as exc:
            raise ConfigError(f'ledger: {exc}') from None
        self.consensus = RunningConsensus(cfg.prior_window, cfg.prior_min_stances,
                                          cfg.prior_budget_pct)
        self.profile = load_profile(cfg.profile, cfg.prior_budget_pct) if cfg.profile else None
        self.modes_pub = self.matched_publisher(Float64MultiArray, 'stance/modes', stance_qos())
        self.runner = RunningRunner(window=cfg.runner_window, every=cfg.runner_every) \
            if cfg.runner else None
        if self.runner is not None:
            self.runner.start()
        self.runner_pub = self.matched_publisher(Float64MultiArray, 'runner/modes',
                                                 stance_qos()) if cfg.runner else None
        self.model_pub = self.matched_publisher(WrenchStamped, 'model/wrench', stream_qos(1000))
        self._early: dict = {}           # (stream, index) -> (tentative window, its fit)
        # first: where both are ready, the executor takes the subscription made first
        self.tentatives = self.create_subscription(Float64MultiArray, 'stance/tentative',
                                                   self._on_tentative, tentative_qos())
        self.windows = StanceSubscription(self, Float64MultiArray, 'stance/window',
                                          self._on_window, cfg.queue_depth)
        if self.runner is not None:
            self.create_timer(RUNNER_POLL_S, self._publish_runner)
        self.get_logger().info(f'fit kernels ready in {warm_up():.2f} s')
        self.get_logger().info(f'fitting stance/window with the {cfg.method} method '
                               f'({len(self.ledger)} stances already published, ledger '
                               f'{path or "in memory"})')

    def on_config(self, config):
        self.consensus.reconfigure(config.prior_window, config.prior_min_stances,
                                   config.prior_budget_pct)

    def _on_window(self, msg):
        self.diagnostics.count('windows_in')
        w = self._window(msg)
        if w is None:
            return
        key = (w.stream, w.index)
        early = self._early_fit(w)
        self.diagnostics.count('fitted_when_confirmed' if early is None
                               else 'fitted_before_confirmed')
        fit = self._fit_now(w) if early is None else early
        revised = []
        if isinstance(fit, Proposal):
            fit, revised = self.consensus.commit(fit, key=w)
        self.ledger.add(key)             # first: a kill between the two loses, never repeats
        self._publish(w, fit)
        for stance, refit in revised:
            self._publish(stance, refit)

    def _on_tentative(self, msg):
        """Fit a stance whose liftoff is not confirmed yet, and keep the fit for its window.

        A stance whose liftoff is not confirmed yet: fitted now, the fit kept until its
        window comes (used if the window is the same and nothing was fitted since).
        """
        w = self._window(msg, tentative=True)
        if w is None:
            return
        self._early[(w.stream, w.index)] = (w, self._fit_now(w))
        while len(self._early) > EARLY_MAX:               # windows that never came
            self._early.pop(next(iter(self._early)))

    @property
    def _profiled(self) -> bool:
        return self.profile is not None and self.config.prior == 'running'

    def _fit_now(self, w):
        """Fit window w as things stand.

        The fit of window w as things stand: with a profile, the FitResult; else the
        running consensus' Proposal, to commit when w is published.
        """
        if self._profiled:
            return fit_stance(w.t, w.fz, prior=self.profile.get(w.foot), **self._options())
        return self.consensus.propose(w.t, w.fz, w.foot,
                                      use_prior=self.config.prior == 'running',
                                      **self._options())

    def _early_fit(self, w):
        """Return the fit made of w's tentative window if it still holds, else None.

        The fit made of w's tentative window, if it is what fitting w now would make (the
        same samples and foot, the same settings, nothing fitted since), else None.
        """
        tentative, early = self._early.pop((w.stream, w.index), (None, None))
        self._early = {k: v for k, v in self._early.items() if k[1] > w.index}  # stale ones
        if early is None or not self._same(tentative, w):
            return None
        if self._profiled:
            return early if isinstance(early, FitResult) else None
        if not isinstance(early, Proposal) or not self.consensus.current(early):
            return None
        same = early.options == self._options() and \
            early.use_prior == (self.config.prior == 'running')
        return early if same else None

    def _window(self, msg, tentative: bool = False):
        """Decode the window of msg, or return None (counted) when it is not to be fitted."""
        try:
            w = decode_window(array_dims(msg), msg.data)
        except CodecError as exc:
            self.diagnostics.reject('malformed_tentative' if tentative else 'malformed_window',
                                    str(exc))
            return None
        skip = 'skipped_partial' if not w.complete else 'skipped_already_published' \
            if (w.stream, w.index) in self.ledger else None
        if skip and not tentative:
            self.diagnostics.count(skip)
        return None if skip else w

    def _options(self) -> dict:
        return {'method': self.config.method, 'max_nfev': self.config.max_nfev,
                'modes': self.config.modes}

    @staticmethod
    def _same(a, b) -> bool:
        """Whether two windows of one stance would be fitted alike (samples and foot)."""
        return a.foot == b.foot and np.array_equal(a.t, b.t) and np.array_equal(a.fz, b.fz)

    def _publish(self, w, fit):
        """Publish stance/modes of window w and its fit, and the fitted curve.

        stance/modes of the window w and its fit (a revision: again, revised 1), and the
        fitted curve on model/wrench (first fits only: its stamps must not run back).
        """
        row = fit_row(w, fit, identify=False)          # the message has no id_* fields
        if self.runner is not None:
            row.update(self.runner.fields(w, fit))
            self.diagnostics.count('runner_wait_ms_total', 1e3 * self.runner.waited_s)
        self.modes_pub.publish(array_msg(encode(modes_fields(row))))
        if self.runner is not None and not fit.revised:
            self.runner.add(w, fit)
        if fit.revised:
            self.diagnostics.count('stances_revised')
            self.get_logger().info(f'stance {w.index} revised toward foot {w.foot}\'s '
                                   f'consensus: f_n2 {row["fn2_hz"]:.1f} Hz, NRMSE '
                                   f'{fit.nrmse_pct:.2f} %')
            return
        self.diagnostics.count('stances_fitted' if fit.ok else 'fit_failures')
        self.diagnostics.count('fit_ms_total', 1e3 * fit.wall_time_s)
        if not fit.ok:
            self.get_logger().warning(f'stance {w.index}: fit failed ({fit.status}: '
                                      f'{fit.message})')
            return
        self.get_logger().info(f'stance {w.index}: NRMSE {fit.nrmse_pct:.2f} %, '
                               f'{1e3 * fit.wall_time_s:.1f} ms, {fit.status}')
        if self.config.publish_model:
            t = w.t
            curve = evaluate(fit.params, t - t[0]) + w.offset_N
            for ti, fi in zip(t, curve):
                self.model_pub.publish(pack(to_ns(ti), float(fi), self.config.frame_id))

    def _publish_runner(self, wait: bool = False):
        """Publish runner/modes of each runner estimate done (wait: of all), in stance order."""
        for e in self.runner.ready(wait):
            if isinstance(e.model, RunnerFailed):
                self.diagnostics.reject('runner_failures', f'stance {e.index}: runner '
                                        f'estimate failed ({e.model.reason})')
                continue
            self.runner_pub.publish(array_msg(encode(runner_modes_fields(e.foot, e.index,
                                                                         e.model))))
            self.diagnostics.count('runner_estimates')

    def close(self):
        if self.runner is not None:
            self._publish_runner(wait=True)
            self.runner.close()
        self.wait_acked([p for p in (self.modes_pub, self.runner_pub) if p is not None], 2.0)
        super().close()


def main(args=None):
    sys.exit(run(Decomposer, args))


if __name__ == '__main__':
    main()
