"""Consensus priors that make the modal decomposition repeatable from stance to stance.

The free 12-parameter fit is ill-conditioned: nearly equivalent decompositions lie within a
few hundredths of a point of NRMSE, and the optimum jumps between them from one stance to the
next. Each foot of one runner at one speed has its own modes, so the fits of a foot's earlier
stances say where its modes are; a weak prior toward their consensus (grf_modal.fit.fitting.Prior)
picks the decomposition that agrees with them where the data cannot tell.

* ``trial_priors`` (offline, two passes): the per-foot consensus of a whole trial's free fits.
* ``RunningConsensus`` (online): the per-foot consensus of the last ``window`` free fits (every
  prior fit carries its free one: a consensus of prior fits would reinforce itself); a foot's
  first ``min_stances`` stances are fitted free.
"""
from __future__ import annotations

from collections import deque

import numpy as np

from grf_modal.fit.fitting import fit_stance
from grf_modal.fit.fitting import FitResult
from grf_modal.fit.fitting import Prior
from grf_modal.fit.status import PRIOR_BUDGET_PCT
from grf_modal.fit.fitting import THETA_NAMES

PRIOR_MODES = ('trial', 'running', 'none')


class TrialConsensus:
    """Per-foot consensus of a whole trial's free fits, gathered one fit at a time (only the
    nonlinear parameters of each are kept: a day of stances fits in a few MB)."""

    def __init__(self):
        self._theta: dict[int, list] = {}

    def add(self, foot: int, fit: FitResult | None) -> None:
        if fit is not None and fit.ok:
            self._theta.setdefault(foot, []).append(
                [getattr(fit.free, n) for n in THETA_NAMES])

    def priors(self, budget_pct: float = PRIOR_BUDGET_PCT) -> dict[int, Prior]:
        """foot -> Prior from the fitted stances of that foot (feet without a fit get none)."""
        return {foot: Prior.from_theta(np.array(rows), budget_pct)
                for foot, rows in sorted(self._theta.items())}


def trial_priors(feet: list[int], fits: list[FitResult | None], *,
                 budget_pct: float = PRIOR_BUDGET_PCT) -> dict[int, Prior]:
    """foot -> Prior from the fitted stances of that foot (feet without a fit get none)."""
    trial = TrialConsensus()
    for foot, fit in zip(feet, fits):
        trial.add(foot, fit)
    return trial.priors(budget_pct)


class RunningConsensus:
    """Per-foot consensus of the last `window` fits (foot 0, unknown, has none)."""

    def __init__(self, window: int = 20, min_stances: int = 5,
                 budget_pct: float = PRIOR_BUDGET_PCT):
        self.window, self.min_stances, self.budget_pct = window, min_stances, budget_pct
        self._fits: dict[int, deque] = {}

    def reconfigure(self, window: int, min_stances: int, budget_pct: float) -> None:
        """New settings; the most recent fits are kept."""
        self.window, self.min_stances, self.budget_pct = window, min_stances, budget_pct
        self._fits = {f: deque(q, maxlen=window) for f, q in self._fits.items()}

    def prior(self, foot: int) -> Prior | None:
        """The prior for the next stance of foot, None while it has too few fits."""
        fits = self._fits.get(foot, ())
        if foot == 0 or len(fits) < self.min_stances:
            return None
        return Prior.from_params(list(fits), self.budget_pct)

    def add(self, foot: int, fit: FitResult) -> None:
        if foot and fit.ok:
            self._fits.setdefault(foot, deque(maxlen=self.window)).append(fit.free)

    def fit(self, t, f, foot: int, *, use_prior: bool = True, **options) -> FitResult:
        """fit_stance with this foot's prior (none when use_prior is False), then the fit
        joins the consensus: the one path of the live decomposer and of
        `analyse(prior='running')`."""
        result = fit_stance(t, f, prior=self.prior(foot) if use_prior else None, **options)
        self.add(foot, result)
        return result
