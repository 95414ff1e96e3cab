"""Repeatable modes: standard errors, the ambiguity flag, the consensus prior, and the same
runner's modes stance after stance (per foot) on the bundled trial and its stress cases."""
import numpy as np
import pytest

from grf_modal.offline.analysis import analyse
from grf_modal.fit.consensus import RunningConsensus
from grf_modal.fit.fitting import fit_stance
from grf_modal.fit.consensus import trial_priors
from grf_modal.fit.fitting import Prior
from grf_modal.fit.status import PRIOR_BUDGET_PCT
from grf_modal.fit.status import PRIOR_REASONS
from grf_modal.io.recording import Recording
from grf_modal.model.modal_model import damped_mode_properties
from grf_modal.model.modal_model import evaluate
from grf_modal.reference import THESIS_STANCES
from grf_modal.reference import thesis_params
from grf_modal.reference import thesis_stance
from grf_modal.synthetic import sprint_from_lpm
from grf_modal.synthetic import sprint_from_recording
from grf_modal.synthetic import stress_cases
from grf_modal.fit.uncertainty import SE_NAMES


def robust_cv(x):
    x = np.asarray(x)
    med = np.median(x)
    return 1.4826 * np.median(np.abs(x - med)) / med


def per_foot(results, foot):
    fits = [r.fit for r in results if r.fit is not None and r.stance.foot == foot]
    fn1 = [damped_mode_properties(f.params.a1, f.params.w1)[0] for f in fits]
    fn2 = [damped_mode_properties(f.params.a2, f.params.w2)[0] for f in fits]
    return np.array(fn1), np.array(fn2), np.array([f.nrmse_pct for f in fits])


@pytest.mark.parametrize('name', THESIS_STANCES)
def test_clean_thesis_curves_give_back_their_own_frequencies_and_decays(name):
    """The fit of a Table 15-20 curve recovers its omegas and decay rates to 1e-3 relative
    (a decay rate of zero to 1e-3 /s); where the table has no third mode (G3 = 0, Wojtusch)
    a3 has no meaning and G3 is below 0.1 % of the peak instead."""
    t, f, _ = thesis_stance(name)
    got, want = fit_stance(t, f).params, thesis_params(name)
    keys = ('w1', 'w2', 'a1', 'a2') + (('a3',) if want.G3 else ())
    for key in keys:
        assert getattr(got, key) == pytest.approx(getattr(want, key), rel=1e-3, abs=1e-3), key
    if not want.G3:
        assert abs(got.G3) <= 1e-3 * f.max()


@pytest.mark.parametrize('name', ['tongen_wunderlich_avg10', 'derrick_2000'])
def test_standard_errors_cover_the_truth_and_scale_with_the_noise(name):
    """1 % and 0.25 % white noise on a thesis curve: every nonlinear parameter has a finite
    standard error and the truth lies within 4 of them; se_E2 is NaN (E2 is the stagewise
    split, not estimated: se_E1 is the error of E1 + E2). Where the problem is well
    conditioned (Tongen & Wunderlich), a quarter of the noise gives a quarter of the error
    (+-30 %); Derrick's mode 1 (1.1 Hz, decaying as fast as it turns) is barely identified
    at 1 % noise (se(w1) > w1), which is the point of reporting it."""
    t, f, _ = thesis_stance(name)
    noise = np.random.default_rng(7).normal(0, 0.01 * f.max(), f.size)
    big, small = fit_stance(t, f + noise), fit_stance(t, f + noise / 4)
    truth = thesis_params(name)
    assert np.isnan(big.se['se_E2'])
    for key in ('w1', 'a1', 'w2', 'a2', 'a3'):
        se_big, se_small = big.se[f'se_{key}'], small.se[f'se_{key}']
        assert np.isfinite(se_big) and se_big > 0
        assert abs(getattr(big.params, key) - getattr(truth, key)) <= 4 * se_big, key
        assert abs(getattr(small.params, key) - getattr(truth, key)) <= 4 * se_small, key
        if name == 'tongen_wunderlich_avg10':
            assert se_small / se_big == pytest.approx(0.25, rel=0.3), key
    e_sum = truth.E1 + truth.E2
    assert abs(big.params.E1 + big.params.E2 - e_sum) <= 4 * big.se['se_E1']


def test_a_stance_with_two_equivalent_decompositions_is_flagged_ambiguous():
    """The sum of two fitted real-like decompositions is not ambiguous when clean; an exactly
    degenerate case -- two mode-2 frequencies that fit equally (a pure mode-1 stance, where
    mode 2 fits only noise) -- is."""
    t = np.arange(0, 0.25, 0.001)
    clean = evaluate(thesis_params('wojtusch_female_4mps'), t)
    assert not fit_stance(t, clean).ambiguous
    one_mode = 1800 * np.sin(np.pi * t / 0.25) + np.random.default_rng(3).normal(0, 20, t.size)
    assert fit_stance(t, one_mode).ambiguous


@pytest.fixture(scope='module')
def bundled(treadmill):
    return {prior: analyse(treadmill, prior=prior, workers=2) for prior in ('none', 'trial')}


def family_share(results, foot):
    _, fn2, _ = per_foot(results, foot)
    return np.mean(np.abs(fn2 / np.median(fn2) - 1) <= 0.3)


def costs(free, repeatable):
    """Per stance: NRMSE points the repeatable fit costs against the free fit."""
    nrmse = {r.stance.index: r.fit.nrmse_pct for r in free if r.fit}
    return np.array([r.fit.nrmse_pct - nrmse[r.stance.index] for r in repeatable if r.fit])


def test_the_prior_costs_no_stance_more_than_its_budget(bundled):
    """Whatever a stance's residual level, its repeatable fit is at most PRIOR_BUDGET_PCT
    points of NRMSE worse than its free fit (--prior none), and says what the prior did."""
    cost = costs(bundled['none'], bundled['trial'])
    assert cost.size == 94 and cost.max() <= PRIOR_BUDGET_PCT
    trial = [r.fit for r in bundled['trial'] if r.fit]
    assert {f.prior_reason for f in trial} <= set(PRIOR_REASONS[1:])
    assert all(f.prior == (f.prior_reason != 'over_budget') for f in trial)
    assert all(np.isfinite(f.se['se_w2']) for f in trial)


def test_the_prior_never_makes_a_foot_less_repeatable_than_the_free_fit(bundled):
    """Per foot, at least as many stances have f_n2 within +-30 % of the foot's median as
    the free fits do; most stances land in the consensus' family."""
    for foot in (1, 2):
        assert family_share(bundled['trial'], foot) >= family_share(bundled['none'], foot)
    reasons = [r.fit.prior_reason for r in bundled['trial'] if r.fit]
    assert reasons.count('consensus') >= 0.75 * len(reasons)


def test_a_stance_left_in_another_family_cannot_afford_the_consensus(bundled):
    """'other_family' is the data's verdict, not the search's failure: with the budget raised
    to 5 points the stance lands in the consensus' family, at a cost above the budget."""
    priors = trial_priors([r.stance.foot for r in bundled['none']],
                          [r.fit for r in bundled['none']])
    free = {r.stance.index: r.fit for r in bundled['none'] if r.fit}
    others = [r for r in bundled['trial'] if r.fit and r.fit.prior_reason == 'other_family']
    assert others
    for r in others[:3]:
        strong = Prior(priors[r.stance.foot].mu, budget_pct=5.0)
        forced = fit_stance(r.stance.t, r.stance.fz, prior=strong)
        assert forced.prior_reason == 'consensus'
        assert forced.nrmse_pct - free[r.stance.index].nrmse_pct > PRIOR_BUDGET_PCT


def test_free_fit_is_what_prior_none_gives(bundled, treadmill):
    free = [r.fit for r in bundled['none'] if r.fit]
    assert not any(f.prior for f in free)
    assert {f.prior_reason for f in free} == {'none'}
    s = next(r.stance for r in bundled['none'] if r.fit)
    assert fit_stance(s.t, s.fz).params == free[0].params


@pytest.mark.parametrize('case', ['lowpass30_500Hz_drift', 'resampled_2000Hz_vibration_40N_drift',
                                  'sprint_recording', 'sprint_lpm'])
def test_stress_cases_keep_the_budget_and_the_repeatability(treadmill, case):
    """On stress cases and sprint-like trials (contacts 150 -> 110 ms, peaks 2.5 -> 4 body
    weights, 2 kHz, 50 N belt vibration): no stance pays more than the budget, and no foot is
    less repeatable than with free fits."""
    if case.startswith('sprint'):
        t, f = (sprint_from_recording(treadmill.t, treadmill.fz) if case == 'sprint_recording'
                else sprint_from_lpm())[:2]
    else:
        t, f, _ = stress_cases(treadmill.t, treadmill.fz)[case]
    rec = Recording(t=t, fz=f)
    free, trial = analyse(rec, prior='none', workers=2), analyse(rec, workers=2)
    assert costs(free, trial).max() <= PRIOR_BUDGET_PCT
    for foot in (1, 2):
        assert family_share(trial, foot) >= family_share(free, foot)


def test_running_consensus_fits_a_foots_first_stances_free():
    consensus = RunningConsensus(window=3, min_stances=2)
    t, f, _ = thesis_stance('derrick_2000')
    fit = fit_stance(t, f)
    assert consensus.prior(1) is None
    consensus.add(1, fit)
    consensus.add(2, fit)
    assert consensus.prior(1) is None
    consensus.add(1, fit)
    prior = consensus.prior(1)
    assert isinstance(prior, Prior) and prior.mu[1] == pytest.approx(fit.params.w1)
    assert consensus.prior(0) is None and consensus.prior(2) is None


def test_the_live_consensus_revises_a_foots_early_stances_into_its_family(treadmill):
    """The running consensus (the live decomposer's) fits a foot's first stances free and some
    before its consensus settles in another family; once it has, it fits them again toward
    it: each revision is an earlier stance of that foot, lands within 30 % of the consensus'
    mode-2 frequency, and costs no more than the budget against the stance's free fit; most
    of the stances fitted free are revised."""
    from grf_modal.fit.fitting import FAMILY_REL
    from grf_modal.segment import segment
    stances = [s for s in segment(treadmill.t, treadmill.fz) if s.complete and s.foot == 1]
    consensus, seen, revisions = RunningConsensus(), [], []
    for s in stances[:24]:
        fit, revised = consensus.fit(s.t, s.fz, 1, key=s)
        assert not fit.revised and all(k in seen for k, _ in revised)
        seen.append(s)
        centre = np.hypot(*consensus.prior(1).mu[2:4]) if revised else None
        for k, refit in revised:
            free = fit_stance(k.t, k.fz, prior=None)
            assert refit.revised and refit.nrmse_pct <= free.nrmse_pct + PRIOR_BUDGET_PCT
            assert abs(np.hypot(refit.params.a2, refit.params.w2) / centre - 1) <= FAMILY_REL
            revisions.append(k.index)
    free_first = {s.index for s in stances[:consensus.min_stances]}
    assert len(free_first & set(revisions)) >= 3           # 4 of the 5 fitted free, here


def test_live_fits_keep_a_foots_family_as_the_trial_prior_does(treadmill, bundled):
    """With its revisions, the live fit's share of a foot's f_n2 within 30 % of its median is
    the offline trial prior's, to one stance in 47 (before revisions, foot 1 lost 4 in 47)."""
    live = analyse(treadmill, prior='running')
    for foot in (1, 2):
        assert family_share(live, foot) >= family_share(bundled['trial'], foot) - 1 / 47


def test_se_names_cover_every_parameter():
    assert len(SE_NAMES) == 12 and SE_NAMES[0] == 'se_G1'


def test_a_proposed_fit_committed_is_the_fit_and_a_stale_one_is_refused(treadmill):
    from grf_modal.segment import segment
    stances = [s for s in segment(treadmill.t, treadmill.fz) if s.complete][:12]
    direct, staged = RunningConsensus(), RunningConsensus()
    for s in stances:
        fit, revised = direct.fit(s.t, s.fz, s.foot, key=s.index)
        proposal = staged.propose(s.t, s.fz, s.foot)
        got, got_revised = staged.commit(proposal, key=s.index)
        assert got.params == fit.params and [k for k, _ in got_revised] == \
            [k for k, _ in revised]
    stale = staged.propose(stances[0].t, stances[0].fz, stances[0].foot)
    staged.fit(stances[1].t, stances[1].fz, stances[1].foot)
    with pytest.raises(ValueError, match='changed'):
        staged.commit(stale)
