"""Consensus priors that make the modal decomposition repeatable from stance to stance.

The free 12-parameter fit is ill-conditioned: nearly equivalent decompositions lie within a
few hundredths of a point of NRMSE, and the optimum jumps between them from one stance to the
next. Each foot of one runner at one speed has its own modes, so the fits of a foot's earlier
stances say where its modes are; a weak prior toward their consensus (grf_modal.fit.fitting.Prior)
picks the decomposition that agrees with them where the data cannot tell.

* ``trial_priors`` (offline, two passes): the per-foot consensus of a whole trial's free fits.
* ``RunningConsensus`` (online): the per-foot consensus of the last ``window`` free fits (every
  prior fit carries its free one: a consensus of prior fits would reinforce itself); a foot's
  first ``min_stances`` stances are fitted free. Once a consensus exists, and whenever it moves
  to another family, the foot's last ``window`` stances whose fits lie outside its family are
  fitted again toward it, and those that then join it are *revised* (the live decomposer
  publishes them again, the same index, ``revised`` 1): the first stances of a foot, and those
  fitted before its consensus settled, end in the family the offline trial prior gives.
"""
from __future__ import annotations

from collections import deque
from collections.abc import Iterator
from dataclasses import dataclass
from dataclasses import replace

import numpy as np
from numpy.typing import NDArray

from grf_modal.fit.fitting import _in_family
from grf_modal.fit.fitting import fit_stance
from grf_modal.fit.fitting import FitResult
from grf_modal.fit.fitting import FreeFit
from grf_modal.fit.fitting import mode2_rad_s
from grf_modal.fit.fitting import Prior
from grf_modal.fit.status import PRIOR_BUDGET_PCT
from grf_modal.fit.fitting import THETA_NAMES

PRIOR_MODES = ('trial', 'running', 'none')
RETRY_REL = 0.1      # a stance kept out of the family is tried again once the centre moves this


class TrialConsensus:
    """Per-foot consensus of a whole trial's free fits, gathered one fit at a time.

    Only the nonlinear parameters of each are kept: a day of stances fits in a few MB.
    """

    def __init__(self):
        self._theta: dict[int, list] = {}

    def add(self, foot: int, fit: FitResult | None) -> None:
        if fit is not None and fit.ok:
            self._theta.setdefault(foot, []).append(
                [getattr(fit.free, n) for n in THETA_NAMES])

    def priors(self, budget_pct: float = PRIOR_BUDGET_PCT) -> dict[int, Prior]:
        """Give foot -> Prior from the fitted stances of that foot (none without a fit)."""
        return {foot: Prior.from_theta(np.array(rows), budget_pct)
                for foot, rows in sorted(self._theta.items())}


def trial_priors(feet: list[int], fits: list[FitResult | None], *,
                 budget_pct: float = PRIOR_BUDGET_PCT) -> dict[int, Prior]:
    """Give foot -> Prior from the fitted stances of that foot (none without a fit)."""
    trial = TrialConsensus()
    for foot, fit in zip(feet, fits):
        trial.add(foot, fit)
    return trial.priors(budget_pct)


@dataclass
class _Kept:
    """A stance of a foot's last `window`, kept to be fitted again toward a later consensus."""

    key: object                  # the caller's (the decomposer's and analysis': the Stance)
    t: NDArray[np.float64]
    f: NDArray[np.float64]
    free: FreeFit
    options: dict
    fit: FitResult               # as last published
    tried: float | None          # mode-2 |lambda| (rad/s) of the consensus last fitted toward


@dataclass(frozen=True)
class Proposal:
    """A fit RunningConsensus.propose made, waiting to be committed."""

    t: NDArray[np.float64]
    f: NDArray[np.float64]
    foot: int
    use_prior: bool
    options: dict
    commits: int                 # the consensus' commits when it was made
    free: FreeFit | None         # the free fit it started from (None: no prior to revise with)
    centre: float | None         # mode-2 |lambda| (rad/s) of the prior it used
    result: FitResult


class RunningConsensus:
    """Per-foot consensus of the last `window` fits, and the revisions it makes of them.

    Foot 0 (unknown) has none; see the module's docstring for the revisions.
    """

    def __init__(self, window: int = 20, min_stances: int = 5,
                 budget_pct: float = PRIOR_BUDGET_PCT):
        self.window, self.min_stances, self.budget_pct = window, min_stances, budget_pct
        self._fits: dict[int, deque] = {}
        self._kept: dict[int, deque] = {}
        self._commits = 0
        self._pending: Iterator = iter(())   # the last commit's revisions, made as iterated

    def reconfigure(self, window: int, min_stances: int, budget_pct: float) -> None:
        """Take new settings; the most recent fits are kept."""
        self.window, self.min_stances, self.budget_pct = window, min_stances, budget_pct
        self._fits = {f: deque(q, maxlen=window) for f, q in self._fits.items()}
        self._kept = {f: deque(q, maxlen=window) for f, q in self._kept.items()}

    def prior(self, foot: int) -> Prior | None:
        """Give the prior for the next stance of foot, None while it has too few fits."""
        fits = self._fits.get(foot, ())
        if foot == 0 or len(fits) < self.min_stances:
            return None
        return Prior.from_params(list(fits), self.budget_pct)

    def add(self, foot: int, fit: FitResult) -> None:
        if foot and fit.ok:
            self._fits.setdefault(foot, deque(maxlen=self.window)).append(fit.free)

    @property
    def revisable(self) -> list:
        """The keys of the stances a later fit may still revise."""
        return [k.key for q in self._kept.values() for k in q]

    def fit(self, t, f, foot: int, *, key=None, use_prior: bool = True, **options
            ) -> tuple[FitResult, list[tuple[object, FitResult]]]:
        """Fit a stance with this foot's prior; it joins the consensus, its revisions follow.

        The one path of the live decomposer and of `analyse(prior='running')`; no prior when
        use_prior is False. Returns the fit and the revisions, (key, revised FitResult) of
        earlier stances of this foot (none without use_prior).
        """
        result, revised = self.commit(self.propose(t, f, foot, use_prior=use_prior, **options),
                                      key)
        return result, list(revised)

    def propose(self, t, f, foot: int, *, use_prior: bool = True, **options) -> Proposal:
        """Give the fit fit() would make now, the consensus unchanged.

        For a stance fitted before it is confirmed; commit() it while it is current (nothing
        committed since).
        """
        if options.get('method', 'joint') != 'joint':         # the prior is the joint fit's
            return Proposal(t, f, foot, use_prior, options, self._commits, None, None,
                            fit_stance(t, f, **options))
        free = fit_stance(t, f, free_only=True, **options)
        if not free.ok:
            return Proposal(t, f, foot, use_prior, options, self._commits, None, None, free)
        prior = self.prior(foot) if use_prior else None
        result = fit_stance(t, f, prior=prior, free=free.free_fit, **options)
        return Proposal(t, f, foot, use_prior, options, self._commits, free.free_fit,
                        None if prior is None else prior.centre,
                        replace(result, wall_time_s=free.wall_time_s + result.wall_time_s))

    def current(self, proposal: Proposal) -> bool:
        """Tell whether nothing was committed since proposal was made."""
        return proposal.commits == self._commits

    def commit(self, proposal: Proposal, key=None
               ) -> tuple[FitResult, Iterator[tuple[object, FitResult]]]:
        """Add the proposal's fit to the consensus; give the fit and the revisions it brings.

        The stance's own refit, if the new consensus makes one, is in the fit. The revisions of
        the earlier stances, (key, revised FitResult), are made as they are iterated, so that
        the fit can be published first; the next commit completes any left.
        """
        if not self.current(proposal):
            raise ValueError('the consensus changed since this fit was proposed')
        for _ in self._pending:                   # the previous commit's revisions, all made
            pass
        self._commits += 1
        p, result = proposal, proposal.result
        self.add(p.foot, result)             # (a failed fit is not added)
        if p.free is None or not (p.use_prior and p.foot and result.ok):
            self._pending = iter(())
            return result, self._pending
        kept = self._kept.setdefault(p.foot, deque(maxlen=self.window))
        kept.append(_Kept(key, p.t, p.f, p.free, p.options, result, p.centre))
        prior = self.prior(p.foot)
        own = _refit(kept[-1], prior)         # this stance's own: its first fit
        if own is not None:
            kept[-1].fit = result = replace(own, revised=False)
        self._pending = self._revise(list(kept)[:-1], prior)
        return result, self._pending

    @staticmethod
    def _revise(kept: list, prior: Prior | None) -> Iterator[tuple[object, FitResult]]:
        """Fit kept stances outside prior's family toward it; yield those it brings in."""
        for k in kept:
            revised = _refit(k, prior)
            if revised is not None:
                k.fit = replace(revised, revised=True)
                yield k.key, k.fit


def _refit(k: _Kept, prior: Prior | None) -> FitResult | None:
    """Fit kept stance k toward prior if it lies outside prior's family; the fit if it joins.

    A stance is tried again only once the centre has moved by RETRY_REL since its last try.
    """
    if prior is None:
        return None
    centre = prior.centre
    if _in_family(mode2_rad_s(k.fit.params), centre) or (
            k.tried is not None and abs(centre / k.tried - 1.0) <= RETRY_REL):
        return None
    k.tried = centre
    refit = fit_stance(k.t, k.f, prior=prior, free=k.free, **k.options)
    if refit.ok and _in_family(mode2_rad_s(refit.params), centre):
        return refit
    return None
