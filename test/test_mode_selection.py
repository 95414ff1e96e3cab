"""When a stance needs the third (overdamped) mode: two modes or three, chosen per stance by
BIC (thesis sec. 6.2-6.3)."""
import zlib

import numpy as np
import pytest

from grf_modal.fit.fitting import bic
from grf_modal.fit.fitting import fit_stance
from grf_modal.reference import thesis_stance

NEEDS_THIRD = {'tongen_wunderlich_avg10': 3, 'derrick_2000': 3, 'wojtusch_female_2mps': 2,
               'wojtusch_female_4mps': 2, 'wojtusch_male_2mps': 2, 'wojtusch_male_4mps': 2}


@pytest.mark.parametrize('name', sorted(NEEDS_THIRD))
def test_thesis_stances_with_one_percent_noise_choose_their_number_of_modes(name):
    """Tables 16-19 (Wojtusch) print no third mode: 2; Tables 15 and 20: 3. A two-mode fit
    carries G3 = a3 = 0 and no standard errors for them."""
    t, f, _ = thesis_stance(name)
    fit = fit_stance(t, f + np.random.default_rng(2021).normal(0, 0.01 * f.max(), f.size))
    assert fit.modes_used == NEEDS_THIRD[name]
    assert (fit.bic_margin > 0) == (fit.modes_used == 3)
    if fit.modes_used == 2:
        assert (fit.params.G3, fit.params.a3) == (0.0, 0.0)
        assert np.isnan(fit.se['se_G3']) and np.isfinite(fit.se['se_w2'])


@pytest.mark.parametrize('name', sorted(NEEDS_THIRD))
def test_the_right_number_of_modes_over_200_noisy_curves(name):
    """200 seeded curves per case, white noise of 1-3 % of the peak: >= 95 % right."""
    t, f, _ = thesis_stance(name)
    rng = np.random.default_rng(zlib.crc32(name.encode()))
    right = 0
    for _ in range(200):
        noisy = f + rng.normal(0, rng.uniform(0.01, 0.03) * f.max(), f.size)
        right += fit_stance(t, noisy).modes_used == NEEDS_THIRD[name]
    assert right >= 190


def test_modes_3_forces_the_overdamped_mode():
    t, f, _ = thesis_stance('wojtusch_female_4mps')
    fit = fit_stance(t, f, modes='3')
    assert fit.modes_used == 3 and np.isnan(fit.bic_margin)


def test_bic_penalises_each_parameter_by_ln_n():
    assert bic(100.0, 200, 11) - bic(100.0, 200, 9) == pytest.approx(2 * np.log(200))


def test_exact_data_at_rounding_error_chooses_the_simpler_model_on_any_cpu():
    """A noiseless two-mode stance (Wojtusch female 4 m/s, Table 17) and the same stance
    perturbed by 1e-13 of its peak (a CPU's other last digits): both fits reach rounding
    error, whose floor n (1e-12 peak)^2 makes BIC choose two modes every time."""
    t, f, _ = thesis_stance('wojtusch_female_4mps')
    rng = np.random.default_rng(13)
    for scale in (0.0, 1e-13, 1e-13, 1e-13):
        fit = fit_stance(t, f + rng.normal(0, scale * f.max(), f.size))
        assert fit.modes_used == 2 and fit.bic_margin < 0


def test_the_rounding_floor_leaves_real_residuals_alone():
    assert bic(1e-6, 100, 9, 2000.0) == bic(1e-6, 100, 9)
    assert bic(0.0, 100, 9, 2000.0) == bic(100 * (1e-12 * 2000.0) ** 2, 100, 9)
