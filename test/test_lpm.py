"""Lumped parameter models against their closed forms, conservation laws and the thesis."""
import numpy as np
import pytest

from grf_modal.lpm import get_model
from grf_modal.lpm import IMPLAUSIBLE
from grf_modal.lpm import MODELS
from grf_modal.lpm.alexander import PaddedFoot
from grf_modal.lpm.blickhan import SpringMass1D
from grf_modal.lpm.blickhan import SpringMass2D
from grf_modal.lpm.catalogue import azm5
from grf_modal.lpm.catalogue import lpm3
from grf_modal.lpm.catalogue import MT
from grf_modal.lpm.catalogue import verheul_table5
from grf_modal.lpm.clark import ClarkTwoMass
from grf_modal.lpm.fitting import fit_lpm
from grf_modal.lpm.network import GROUND
from grf_modal.lpm.network import LinearLPM
from grf_modal.lpm.nigg_liu import NiggLiu
from grf_modal.model.modal_model import nrmse_pct
from grf_modal.reference import tables


def test_spring_mass_contact_time_and_peak_with_gravity():
    """m = 70 kg, k = 6 kN/m, v0 = 2 m/s: 0.4446 s, 2153.5 N (pi sqrt(m/k) only for g = 0)."""
    s = SpringMass1D()
    assert s.contact_time() == pytest.approx(0.44458, abs=1e-5)
    t, f = s.stance(20000)
    assert f.max() == pytest.approx(2153.5, abs=0.1)
    assert SpringMass1D(g=0.0).contact_time() == pytest.approx(np.pi * np.sqrt(70 / 6000))


def test_spring_mass_closed_form_equals_the_shared_linear_machinery():
    s = SpringMass1D()
    t = np.linspace(0, s.contact_time(), 200)
    np.testing.assert_allclose(s.as_network().grf(t), s.grf(t), rtol=1e-9, atol=1e-6)


def test_spring_mass_2d_conserves_energy_and_momentum():
    m = SpringMass2D()
    sol = m.solve()
    e = m.energy(sol.y)
    assert np.ptp(e) / e[0] < 1e-8
    t = np.linspace(0, sol.t[-1], 20001)
    fx, fy = m.forces(sol.sol(t))
    vx0, vy0, vx1, vy1 = sol.y[2, 0], sol.y[3, 0], sol.y[2, -1], sol.y[3, -1]
    assert np.trapezoid(fx, t) == pytest.approx(m.m * (vx1 - vx0), rel=1e-6, abs=1e-6)
    assert np.trapezoid(fy - m.m * m.g, t) == pytest.approx(m.m * (vy1 - vy0), rel=1e-6)


def test_spring_mass_2d_soft_spring_is_not_symmetric_stiff_one_is():
    soft = SpringMass2D().solve()
    assert soft.t[-1] == pytest.approx(0.2599, abs=1e-3)
    assert soft.y[3, -1] < 0                    # still moving down at liftoff
    stiff = SpringMass2D(k=32843.7).solve()
    assert stiff.t[-1] == pytest.approx(0.14085, abs=1e-4)
    assert stiff.y[3, -1] == pytest.approx(3.0, abs=1e-3)   # leaves as it landed
    assert stiff.y[0, -1] == pytest.approx(-stiff.y[0, 0], abs=1e-3)


def test_alexander_chattering_follows_eq7_and_peaks_eq6_order():
    """Eq. 7: no chattering for k/K well below 5V/(sqrt(beta) v), chattering well above;
    Eq. 6's f_max/F_max estimate holds within a factor of 2 without chattering."""
    soft = PaddedFoot()                           # k/K = 2.5 < 4.7
    assert soft.eq7_no_chatter() and soft.contact_phases() == 1
    f_max, big_f = soft.peaks()
    assert 0.5 <= (f_max / big_f) / soft.eq6_ratio() <= 2.0
    hard = PaddedFoot(k=4e5)                      # k/K = 20 > 4.7
    assert not hard.eq7_no_chatter() and hard.contact_phases() > 1


def test_clark_impulse_equals_body_weight_times_step_time():
    for case in range(4):
        c = ClarkTwoMass.table3(case)
        t, f = c.stance(20000)
        assert np.trapezoid(f, t) == pytest.approx(c.mass_kg * c.g * (c.tc_s + c.ta_s),
                                                   rel=1e-4)


def test_verheul_rad_per_s_reading_gives_a_plausible_stance():
    model, _ = verheul_table5('optimized')
    t, f = model.stance(10000)
    assert t[-1] == pytest.approx(0.2567, abs=1e-3)
    assert f.max() == pytest.approx(26.5, abs=0.1)        # N/kg


def test_nigg_liu_window_ends_at_the_minimum_after_the_active_peak():
    for sole in ('soft', 'hard'):
        t, f = NiggLiu(sole).stance(2000)
        assert 0.37 < t[-1] < 0.40
    hard, soft = NiggLiu('hard').stance(2000)[1], NiggLiu('soft').stance(2000)[1]
    assert hard[:100].max() > soft[:100].max()          # a hard sole: a higher impact peak


def test_linear_network_refuses_bad_elements():
    with pytest.raises(ValueError, match='joins no valid masses'):
        LinearLPM('x', (1.0,), ((0, 3, 1.0),), (), (0.0,))
    with pytest.raises(ValueError, match='must be >= 0'):
        LinearLPM('x', (1.0,), ((0, GROUND, -1.0),), (), (0.0,))


@pytest.mark.parametrize('sole, limit', [('soft', 1.11), ('hard', 0.75)])
def test_refitting_the_5dof_azm_to_the_nlm_reaches_table8(sole, limit):
    t, f = NiggLiu(sole).stance(2000)
    p = tables()['azm_fit_to_nlm_5dof'][sole]
    start = {k: p[k] for k in ('k0', 'k01', 'c0')}
    printed = nrmse_pct(f, np.maximum(azm5(**start).grf(t), 0))
    assert 1.5 < printed < 3.0                    # the printed parameters are off
    res = fit_lpm(azm5, start, t, f)
    assert res.nrmse_pct <= limit


@pytest.mark.parametrize('sole', ['soft', 'hard'])
def test_refitting_the_3dof_to_the_nlm_reaches_table11(sole):
    t, f = NiggLiu(sole).stance(2000)
    p = tables()['three_dof_fit_to_nlm'][sole]
    start = {k: p[k] for k in ('k0', 'k01', 'k1', 'c0', 'c1')}
    start['m1'] = p['m1_over_mT'] * MT
    assert fit_lpm(lpm3, start, t, f).nrmse_pct <= 1.5


def test_table21_is_flagged_implausible():
    m = get_model('lpm3_table21')
    t, f = m.stance(2500)
    body_weight = 77.51 * 9.81
    assert f.max() / body_weight > 3.5
    assert 'lpm3_table21' in IMPLAUSIBLE


@pytest.mark.parametrize('name', sorted(MODELS))
def test_every_catalogue_model_gives_a_positive_stance(name):
    t, f = get_model(name).stance(2000)
    assert t.size > 10 and np.all(f >= 0) and f.max() > 0


def test_unknown_model_names_the_known_ones():
    with pytest.raises(ValueError, match='known: alexander'):
        get_model('nope')
