"""Stance events on stress cases built from the bundled trial (vibrating belt, a lab's
low-pass and decimation, drifting negative baselines, resampling) and on the noisy thesis
stances: stances found, edges where the force crosses 10-40 N above the flight baseline."""
import numpy as np
import pytest

from events import reference_contacts
from events import score_edges
from grf_modal.fit.fitting import fit_stance
from grf_modal.reference import THESIS_STANCES
from grf_modal.reference import thesis_stance
from grf_modal.segment import segment
from grf_modal.synthetic import stress_cases


@pytest.fixture(scope='module')
def cases(treadmill):
    return stress_cases(treadmill.t, treadmill.fz)


@pytest.fixture(scope='module')
def scores(cases):
    out = {}
    for name, (t, f, clean) in cases.items():
        rate = 1.0 / float(np.median(np.diff(t)))
        out[name] = score_edges(segment(t, f), reference_contacts(t, clean), rate)
    return out


def test_every_stance_is_found_in_every_stress_case(scores):
    for name, s in scores.items():
        assert s.recall >= 0.99 and s.precision >= 0.99, name


def test_edges_lie_in_the_10_to_40_N_band(scores):
    """>= 95 % of the edges of every case inside their band (+-2 samples or 2 ms), the belt
    ringing at 60 N SD (three times the edge level) included."""
    for name, s in scores.items():
        assert s.in_band >= 0.95, name


def test_contact_time_does_not_depend_on_the_plate(cases):
    """Median contact time within 2 ms of the clean signal's own (band centre to band centre;
    a 30 Hz low-pass itself lengthens contacts by ~10 ms): noise, drift and rate do not."""
    for name, (t, f, clean) in cases.items():
        ref = np.median([np.mean(r.liftoff_band_s) - np.mean(r.touchdown_band_s)
                         for r in reference_contacts(t, clean)])
        got = np.median([s.contact_s for s in segment(t, f) if s.complete])
        assert abs(got - ref) < 0.002, name


@pytest.mark.parametrize('name', THESIS_STANCES)
@pytest.mark.parametrize('pct', [1.0, 2.0, 3.0])
def test_noisy_thesis_stances_are_found_at_default_settings(name, pct):
    """Tables 15-20 with 1-3 % white noise (of the peak) and 150 ms of flight either side:
    one whole stance, fitted to NRMSE <= 1.2 x the noise percentage."""
    t, f, rate = thesis_stance(name)
    pad = int(0.15 * rate)
    y = np.r_[np.zeros(pad), f, np.zeros(pad)]
    y = y + np.random.default_rng(int(pct)).normal(0, pct / 100 * f.max(), y.size)
    full = [s for s in segment(np.arange(y.size) / rate, y) if s.complete]
    assert len(full) == 1
    fit = fit_stance(full[0].t, full[0].fz)
    assert fit.nrmse_pct <= 1.2 * pct
