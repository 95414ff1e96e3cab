"""The segmenter's settings.

One dataclass, from which the node's parameters and the YAML follow (see grf_modal.params).
"""
from __future__ import annotations

from dataclasses import dataclass
import math

from grf_modal.errors import ConfigError
from grf_modal.params import check
from grf_modal.params import param


@dataclass(frozen=True)
class SegmenterConfig:
    """Segmenter settings; forces in N (or body weights, see threshold_unit), times in s."""

    touchdown: float = param(60.0, 'rise above the baseline that opens a contact', 'N, or BW',
                             gt=0)
    liftoff: float = param(30.0, 'fall below this above the baseline ends a contact; '
                           '< touchdown', 'N, or BW', gt=0)
    edge: float = param(20.0, 'touchdown and liftoff are the crossings of this level above '
                        'the baseline; < liftoff', 'N, or BW', gt=0)
    threshold_unit: str = param('N', 'thresholds in N, or in multiples of body_weight_N',
                                choices=('N', 'BW'))
    body_weight_N: float = param(0.0, "body weight for BW thresholds (> 0 with 'BW')", 'N',
                                 min=0)
    adapt_to_noise: bool = param(True, 'levels become max(level, k * flight noise SD)')
    noise_k_touchdown: float = param(6.0, 'k of the touchdown level; > noise_k_liftoff',
                                     'flight noise SDs', gt=0)
    noise_k_liftoff: float = param(4.0, 'k of the liftoff level', 'flight noise SDs', gt=0)
    noise_window: int = param(256, 'flight samples in the robust noise estimate', 'samples',
                              min=16)
    max_smooth_s: float = param(0.005, 'longest span of the moving average edges use on '
                                'white noise', 's', min=0)
    warmup_s: float = param(0.02, 'stream start measured (baseline, noise) before a contact '
                            'can open', 's', min=0)
    min_contact_s: float = param(0.08, 'shorter contacts are rejected as taps', 's', gt=0)
    max_contact_s: float = param(1.0, 'longer contacts are rejected (standing, walking); '
                                 '> min_contact_s', 's', gt=0)
    min_flight_s: float = param(0.03, 'a touchdown needs this much flight since the last '
                                'liftoff', 's', min=0)
    liftoff_confirm_s: float = param(0.005, 'the force must stay below liftoff this long '
                                     'after the edge; < min_flight_s', 's', min=0)
    guard_s: float = param(0.015, 'flight samples this close to an edge do not update the '
                           'baseline; >= liftoff_confirm_s', 's', min=0)
    baseline_tau_s: float = param(0.04, 'time constant of the flight baseline average', 's',
                                  gt=0)
    pretrigger_s: float = param(0.1, 'history kept to refine a touchdown back to the '
                                'baseline', 's', gt=0)
    max_gap_samples: int = param(5, 'longest gap inside a contact that is interpolated',
                                 'samples', min=0)
    restart_jump_s: float = param(1.0, 'a stamp this far back restarts the stream, e.g. a '
                                  'looped bag', 's', gt=0)
    saturation_N: float = param(math.inf, 'samples at or above this are flagged saturated',
                                'N', gt=0)
    max_abs_N: float = param(50_000.0, 'samples beyond +-this are dropped as impossible (a '
                             "glitch, a wrong unit: beyond any plate's range)", 'N', gt=0)
    drift_warn_N: float = param(50.0, 'baseline change between stances that flags drift',
                                'N', gt=0)
    initial_baseline_N: float = param(0.0, 'offset assumed to judge whether the stream '
                                      'starts loaded', 'N')
    foot: int = param(0, '0: feet by alternation; 1 or 2: every stance is this foot (a '
                      'plate or belt under one foot)', choices=(0, 1, 2))

    def validate(self) -> SegmenterConfig:
        """Raise ConfigError naming the first parameter that breaks its rule."""
        check(self)
        rules = [
            ('liftoff', self.liftoff < self.touchdown, 'must be > 0 and < touchdown'),
            ('edge', self.edge < self.liftoff, 'must be > 0 and < liftoff'),
            ('body_weight_N', self.threshold_unit != 'BW' or self.body_weight_N > 0,
             "must be > 0 when threshold_unit is 'BW'"),
            ('noise_k_touchdown', self.noise_k_touchdown > self.noise_k_liftoff,
             'must be > noise_k_liftoff'),
            ('max_contact_s', self.max_contact_s > self.min_contact_s, 'must be > min_contact_s'),
            ('liftoff_confirm_s', self.liftoff_confirm_s < self.min_flight_s,
             'must be >= 0 and < min_flight_s'),
            ('guard_s', self.guard_s >= self.liftoff_confirm_s, 'must be >= liftoff_confirm_s'),
            ('initial_baseline_N', math.isfinite(self.initial_baseline_N), 'must be finite'),
        ]
        for name, ok, rule in rules:
            if not ok:
                raise ConfigError(f'{name} {rule}, got {getattr(self, name)!r}')
        return self

    def levels_N(self) -> tuple[float, float, float]:
        """(touchdown, liftoff, edge) in N."""
        scale = self.body_weight_N if self.threshold_unit == 'BW' else 1.0
        return self.touchdown * scale, self.liftoff * scale, self.edge * scale
