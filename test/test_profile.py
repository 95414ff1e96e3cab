"""Runner profiles: a trial's per-foot consensus saved, and a later analysis started from it."""
import json

import numpy as np
import pytest

from grf_modal.errors import ConfigError
from grf_modal.fit.profile import load_profile
from grf_modal.fit.profile import save_profile
from grf_modal.offline.analysis import analyse


@pytest.fixture(scope='module')
def trial_and_profile(treadmill, tmp_path_factory):
    path = tmp_path_factory.mktemp('profile') / 'runner.json'
    results = analyse(treadmill, on_priors=lambda priors: save_profile(path, priors, 'trial'))
    return results, path


def test_the_profile_of_a_trial_gives_its_trial_fits_in_one_pass(treadmill, trial_and_profile):
    """Fitted with its own profile, every stance of the trial has the parameters of --prior
    trial, bit for bit (the profile holds the consensus exactly)."""
    trial, path = trial_and_profile
    again = analyse(treadmill, profile=load_profile(path))
    assert len(again) == len(trial) == 96
    for a, b in zip(trial, again):
        if a.fit is None:
            assert b.fit is None
            continue
        assert np.array_equal(a.fit.params.as_array(), b.fit.params.as_array())
        assert a.fit.prior_reason == b.fit.prior_reason


@pytest.mark.parametrize('text, message', [
    ('not json', 'not a readable JSON file'),
    ('{"format": "other"}', 'not a grf_modal runner profile'),
    ('{"format": "grf_modal.profile", "version": 9}', 'version 9'),
    ('{"format": "grf_modal.profile", "version": 1, "feet": {"1": {"a1": 0}}}', 'needs numbers'),
    ('{"format": "grf_modal.profile", "version": 1, "feet": {"3": {"a1": 0, "w1": 1, "a2": 0, '
     '"w2": 2, "a3": -50}}}', 'is not foot 1 or 2'),
    ('{"format": "grf_modal.profile", "version": 1, "feet": {}}', 'no foot'),
])
def test_a_bad_profile_is_refused_naming_the_file_and_the_fault(tmp_path, text, message):
    path = tmp_path / 'bad.json'
    path.write_text(text)
    with pytest.raises(ConfigError, match=message):
        load_profile(path)


def test_a_profile_round_trips_its_feet_and_budget(trial_and_profile):
    _, path = trial_and_profile
    doc = json.loads(path.read_text())
    assert sorted(doc['feet']) == ['1', '2'] and doc['budget_pct'] == 0.10
    assert load_profile(path, budget_pct=0.5)[1].budget_pct == 0.5
