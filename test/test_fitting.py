"""Per-stance fitting: the thesis stances, noise, failures, and the bundled real data."""
import numpy as np
import pytest

from grf_modal.fit.fitting import _prominent_maxima
from grf_modal.fit.fitting import active_region_start
from grf_modal.fit.fitting import fit_stance
from grf_modal.model.modal_model import evaluate
from grf_modal.reference import THESIS_STANCES
from grf_modal.reference import thesis_stance
from grf_modal.segment import segment


@pytest.mark.parametrize('name', THESIS_STANCES)
def test_joint_fit_recovers_a_clean_thesis_stance(name):
    """Tables 15-20 synthesized at their rates fit to NRMSE <= 0.1 %."""
    t, f, _ = thesis_stance(name)
    res = fit_stance(t, f)
    assert res.status == 'ok', res.message
    assert res.nrmse_pct <= 0.1


@pytest.mark.parametrize('name', THESIS_STANCES)
def test_joint_fit_with_one_percent_white_noise(name):
    """Seeded white noise of 1 % of peak: NRMSE <= 1.2 % (the noise alone is ~1 %)."""
    t, f, _ = thesis_stance(name)
    rng = np.random.default_rng(2021)
    noisy = f + rng.normal(0.0, 0.01 * f.max(), f.size)
    res = fit_stance(t, noisy)
    assert res.status == 'ok'
    assert res.nrmse_pct <= 1.2


def test_stagewise_is_biased_and_joint_removes_it():
    """On the model's own curve the stagewise fit leaves >= 0.05 % NRMSE; joint < 0.01 %."""
    t, f, _ = thesis_stance('tongen_wunderlich_avg10')
    stage = fit_stance(t, f, method='stagewise')
    joint = fit_stance(t, f)
    assert stage.nrmse_pct >= 0.05
    assert joint.nrmse_pct < 0.01


def test_joint_keeps_the_stagewise_split_of_the_offsets():
    """E1 + E2 is identified, not each: joint keeps E2 from the stagewise residual fit."""
    t, f, _ = thesis_stance('derrick_2000')
    res = fit_stance(t, f)
    assert res.params.E2 == res.stagewise.E2
    model = evaluate(res.params, t - t[0])
    assert np.sqrt(np.mean((model - f) ** 2)) == pytest.approx(res.rmse_N)


def test_overdamped_mode_stays_decaying_and_a_two_mode_fit_has_none():
    t, f, _ = thesis_stance('wojtusch_male_4mps')
    assert fit_stance(t, f, modes='3').params.a3 < 0
    two = fit_stance(t, f)
    assert two.modes_used == 2 and (two.params.G3, two.params.a3) == (0.0, 0.0)


def test_active_region_starts_at_the_dip_after_an_impact_peak():
    """Derrick (high impact peak) has a dip; the smooth Wojtusch female 2 m/s stance has none."""
    t, f, _ = thesis_stance('derrick_2000')
    i0 = active_region_start(t, f)
    assert 0.02 < t[i0] < 0.06
    t2, f2, _ = thesis_stance('wojtusch_female_2mps')
    assert active_region_start(t2, f2) == 0


def test_prominent_maxima_are_those_of_scipy_find_peaks():
    """The dip finder's own peak search (scipy.signal is not imported on the fitting path)
    gives find_peaks' indices, flat maxima (integer-valued series) included."""
    from scipy.signal import find_peaks
    rng = np.random.default_rng(1)
    for k in range(3000):
        n = int(rng.integers(3, 60))
        x = rng.integers(0, 6, n).astype(float) if k % 2 else rng.normal(size=n).cumsum()
        height, prominence = rng.uniform(x.min(), x.max()), rng.uniform(0.0, 2.0)
        expected = find_peaks(x, height=height, prominence=prominence)[0]
        assert np.array_equal(_prominent_maxima(x, height, prominence), expected), x


@pytest.mark.parametrize('t, f, status', [
    (np.arange(5) / 1000, np.ones(5), 'too_short'),
    (np.arange(100) / 1000, np.zeros(100), 'no_load'),
    (np.arange(100) / 1000, -np.ones(100), 'no_load'),
    (np.arange(100) / 1000, np.r_[np.ones(50), np.nan, np.ones(49)], 'not_finite'),
    (np.r_[0.0, np.arange(99) / 1000], np.ones(100), 'error'),
    (np.arange(100) / 1000, np.ones(101), 'error'),
])
def test_an_unfittable_stance_gets_a_status_not_an_exception(t, f, status):
    res = fit_stance(t, f)
    assert res.status == status
    assert res.params is None
    assert res.message


def test_unknown_method_is_refused():
    with pytest.raises(ValueError, match="method must be one of"):
        fit_stance(np.arange(50) / 1e3, np.ones(50), method='magic')


def test_every_real_stance_converges_and_joint_beats_stagewise(treadmill):
    """Bundled treadmill data: all full stances fit, the three-mode joint fit <= stagewise,
    median near 2.2 %."""
    stances = [s for s in segment(treadmill.t, treadmill.fz) if s.complete]
    assert len(stances) >= 90
    joint, stage = [], []
    for s in stances:
        j = fit_stance(s.t, s.fz, modes='3')
        st = fit_stance(s.t, s.fz, method='stagewise')
        assert j.status == 'ok' and st.status == 'ok'
        joint.append(j.nrmse_pct)
        stage.append(st.nrmse_pct)
    joint, stage = np.array(joint), np.array(stage)
    assert np.all(joint <= stage + 1e-9)
    assert np.median(joint) <= 2.25
    assert np.max(joint) <= 3.5


def test_real_stance_modes_stay_on_the_scale_of_the_force(treadmill):
    """No pair of terms cancels: every amplitude and offset of every real stance is below 1.5
    peak forces (before the a3 <= -10/s bound and the mode 1/2 frequency split, a slow mode 3
    cancelled E1 with |G3| up to 10 kN, and equal-frequency modes 1 and 2 cancelled with
    G1 ~ G2 ~ 19 peak forces)."""
    for s in [s for s in segment(treadmill.t, treadmill.fz) if s.complete]:
        p = fit_stance(s.t, s.fz).params
        scale = 1.5 * s.fz.max()
        assert max(p.G1, p.G2, abs(p.G3), abs(p.E1), abs(p.E2)) <= scale, s.index
        assert p.w1 < p.w2


def test_jittered_stamps_fit_like_uniform_ones():
    """Stamps with 0.1 ms jitter (a software-timestamped stream) take the direct-evaluation path
    of the solver; the fit of the model's own curve stays as good as on uniform stamps."""
    t, f, _ = thesis_stance('derrick_2000')
    jittered = t + np.random.default_rng(4).uniform(-1e-4, 1e-4, t.size)
    jittered[0] = t[0]
    res = fit_stance(jittered, evaluate(fit_stance(t, f).params, jittered))
    assert res.status == 'ok'
    assert res.nrmse_pct <= 0.1
