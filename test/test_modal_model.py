"""The modal model of Eq. (126): evaluation, parameters and derived features."""
import numpy as np
from numpy.testing import assert_allclose
import pytest

from grf_modal.model.modal_model import damped_mode_properties
from grf_modal.model.modal_model import evaluate
from grf_modal.model.modal_model import features
from grf_modal.model.modal_model import ModalParams
from grf_modal.model.modal_model import modes
from grf_modal.model.modal_model import nrmse_pct
from grf_modal.model.modal_model import PARAM_NAMES


def test_modes_sum_to_the_total_and_follow_eq_126():
    """Each mode is G e^{at} sin(wt + p) + E (or G e^{at}); the total is their sum."""
    p = ModalParams(1000, -2, 20, 0.1, 300, 200, -40, 120, -1.0, 5, -150, -60)
    t = np.linspace(0, 0.25, 51)
    m = modes(p, t)
    assert_allclose(m[0], 1000 * np.exp(-2 * t) * np.sin(20 * t + 0.1) + 300)
    assert_allclose(m[1], 200 * np.exp(-40 * t) * np.sin(120 * t - 1.0) + 5)
    assert_allclose(m[2], -150 * np.exp(-60 * t))
    assert_allclose(evaluate(p, t), m.sum(axis=0))


def test_table_rows_convert_frequency_to_angular():
    """Thesis tables give f in Hz; w = 2 pi f."""
    p = ModalParams.from_table([1, -1, 2.0, 0.5, 3], [4, -5, 10.0, 0.6, 7], [8, -9])
    assert p.w1 == pytest.approx(4 * np.pi)
    assert p.w2 == pytest.approx(20 * np.pi)
    assert ModalParams.from_array(p.as_array()) == p
    assert list(p.as_dict()) == list(PARAM_NAMES)


def test_from_array_refuses_the_wrong_length():
    with pytest.raises(ValueError, match='needs 12 values, got 3'):
        ModalParams.from_array([1, 2, 3])


def test_damping_ratio_and_natural_frequency_of_a_pole():
    """Pole -a +/- jw: wn = |pole|, zeta = -a / wn."""
    fn, zeta = damped_mode_properties(-3.0, 4.0)
    assert fn == pytest.approx(5.0 / (2 * np.pi))
    assert zeta == pytest.approx(0.6)


def test_features_of_a_half_sine_stance():
    """A half sine G sin(pi t / T): active peak G at T/2, impulse 2 G T / pi, no impact peak."""
    T, G = 0.25, 1500.0
    p = ModalParams(G, 0.0, np.pi / T, 0.0, 0.0, 0.0, -1.0, 50.0, 0.0, 0.0, 0.0, -10.0)
    feat = features(p, T)
    assert feat['active_peak_N'] == pytest.approx(G, rel=1e-6)
    assert feat['active_peak_s'] == pytest.approx(T / 2, abs=1e-4)
    assert feat['impulse_Ns'] == pytest.approx(2 * G * T / np.pi, rel=1e-5)
    assert np.isnan(feat['impact_peak_N'])
    # 20 % -> 80 % of the peak: asin(0.8) - asin(0.2) over pi / T
    expected = 0.6 * G / ((np.arcsin(0.8) - np.arcsin(0.2)) * T / np.pi)
    assert feat['loading_rate_N_per_s'] == pytest.approx(expected, rel=2e-3)


def test_nrmse_is_rmse_over_the_measured_peak():
    measured = np.array([0.0, 100.0, 200.0, 100.0])
    model = measured + np.array([2.0, -2.0, 2.0, -2.0])
    assert nrmse_pct(measured, model) == pytest.approx(1.0)
