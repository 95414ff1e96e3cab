"""Identification of a two-mass LPM from a stance's modes (the inverse of thesis ch. 4)."""
import dataclasses
import json
import subprocess
import sys

import numpy as np
import pytest

from grf_modal.fit.fitting import fit_stance
from grf_modal.model.identification import identify
from grf_modal.model.identification import NotIdentifiable
from grf_modal.model.identification import TwoMassLPM
from grf_modal.lpm import get_model
from grf_modal.lpm.network import contact_window
from grf_modal.model.modal_model import ModalParams
from grf_modal.model.modal_model import nrmse_pct
from grf_modal.ros.procs import ROOT


def verheul_75kg() -> TwoMassLPM:
    """The catalogue's Verheul 2-DOF (Table 5, optimized; N/kg) for a 75 kg runner."""
    v = get_model('verheul')
    (m1, m2), (_, _, k1), (_, _, k2) = v.masses, v.springs[0], v.springs[1]
    return TwoMassLPM('kelvin_voigt', 75 * m1, 75 * m2, 75 * k1, 75 * k2,
                      75 * v.dampers[0][2], np.inf, (v.x0[0], v.v0[0], v.x0[1], v.v0[1]))


def zener_75kg() -> TwoMassLPM:
    """A Derrick-like two-mass body on a Zener contact (the 3-DOF model's masses, its 0.01 kg
    contact mass taken to zero)."""
    return TwoMassLPM('zener', 58.96, 16.11, 20000.0, 15000.0, 600.0, 60000.0,
                      (0.0, 2.0, 0.0, 0.96, 0.0))


def variations(model):
    """model, then each element 20 % lower and higher."""
    yield model
    for name in ('m1', 'k1', 'k2', 'c2') + (('k3',) if model.kind == 'zener' else ()):
        for factor in (0.8, 1.2):
            yield dataclasses.replace(model, **{name: getattr(model, name) * factor})


def simulated_stance(model, rate_hz=1000.0):
    t = np.arange(0.0, 1.0, 1.0 / rate_hz)
    return contact_window(t, model.grf(t))


@pytest.mark.parametrize('model', [verheul_75kg(), zener_75kg()], ids=['verheul', 'zener'])
def test_modes_of_a_two_mass_lpm_give_it_back(model):
    back = identify(model.modal_params())
    assert back.kind == model.kind
    for k, v in model.values().items():
        assert back.values()[k] == pytest.approx(v, rel=1e-9, nan_ok=True)
    np.testing.assert_allclose(back.y0, model.y0, atol=1e-9)


@pytest.mark.parametrize('model', [*variations(verheul_75kg()), *variations(zener_75kg())])
def test_lpm_identified_from_the_fitted_modes_of_its_simulated_grf(model):
    """Acceptance: Verheul's model and a Zener two-mass body, at their parameters and 20 %
    either side: the fit chooses their number of modes, every determined value comes back
    within 2 %, and the identified model's GRF is within 0.5 % NRMSE of the simulated one."""
    t, f = simulated_stance(model)
    fit = fit_stance(t, f)
    assert fit.modes_used == (2 if model.kind == 'kelvin_voigt' else 3)
    found = identify(fit.params, fit.modes_used)
    for k, v in model.values().items():
        assert found.values()[k] == pytest.approx(v, rel=0.02, nan_ok=True), k
    assert nrmse_pct(f, found.grf(t)) < 0.5


def test_the_modes_fix_ratios_not_sizes_the_weight_sets_the_scale():
    """Scaling every mass, stiffness and damper alike keeps the poles: the same mass ratio and
    stiffness per kg; only the static force (the weight) tells the body mass."""
    model = zener_75kg()
    heavy = dataclasses.replace(model, **{k: 1.5 * getattr(model, k) for k in
                                          ('m1', 'm2', 'k1', 'k2', 'c2', 'k3')})
    a, b = identify(model.modal_params()).values(), identify(heavy.modal_params()).values()
    for k in a:
        assert b[k] == pytest.approx(a[k] * (1.5 if k == 'body_mass_kg' else 1.0), rel=1e-9)


def test_a_leg_damper_is_not_determined_by_the_modes():
    """The thesis' 3-DOF model has a leg damper: more ratios than its modes have numbers. Its
    GRF is reproduced, by a body without one, whose mass ratio is not the model's."""
    lpm3 = get_model('lpm3_soft')
    t, f = lpm3.stance(1000.0)
    fit = fit_stance(t, f)
    found = identify(fit.params, fit.modes_used)
    assert nrmse_pct(f, found.grf(t - t[0])) < 0.5
    m0, m1, m3 = lpm3.masses
    assert abs(found.values()['mass_ratio'] / (m3 / m1) - 1) > 0.2


def test_any_two_decaying_modes_are_a_kelvin_voigt_body():
    """Routh-Hurwitz: every stable quartic has positive k1/m2 = p2 - p3/p1 - p1 p4/p3, so two
    decaying underdamped modes always identify (here over random modes)."""
    rng = np.random.default_rng(0)
    for _ in range(200):
        a1, a2 = -10 ** rng.uniform(-3, 2.5, 2)
        w1, w2 = 2 * np.pi * rng.uniform(0.3, 12), 2 * np.pi * rng.uniform(3, 120)
        model = identify(ModalParams(900, a1, w1, 0.2, 700, 150, a2, w2, 1.0, 0.0, 0.0, 0.0))
        assert all(v > 0 for k, v in model.values().items() if k != 'k_series_per_kg')


@pytest.mark.parametrize('change, reason', [
    ({'a1': 0.0}, 'mode 1 is undamped'),
    ({'a2': -1e-12}, 'mode 2 is undamped'),
    ({'E1': -800.0}, 'is not a weight'),
    ({'a3': 5.0}, 'does not decay'),
])
def test_modes_no_body_reproduces_are_refused_with_the_reason(change, reason):
    base = ModalParams(1000, -2.0, 2 * np.pi * 3.5, 0.1, 700, 200, -20.0, 2 * np.pi * 30,
                       1.0, 0.0, -300.0, -90.0)
    with pytest.raises(NotIdentifiable, match=reason):
        identify(dataclasses.replace(base, **change), 3)


def test_identify_cli_reports_every_stance_with_its_model_or_reason():
    out = subprocess.run([sys.executable, '-m', 'grf_modal.cli', 'identify', '--json',
                          str(ROOT / 'test' / 'data' / 'treadmill_3s.csv')],
                         capture_output=True, text=True, timeout=300)
    assert out.returncode == 0, out.stderr
    rows = json.loads(out.stdout)['stances']
    assert len(rows) >= 7
    for r in rows:
        assert bool(r['id_model']) != bool(r['id_reason'])
        if r['id_model']:
            assert r['id_nrmse_pct'] == pytest.approx(r['nrmse_pct'], abs=1e-6)
            assert r['id_mass_ratio'] > 0 and r['id_body_mass_kg'] > 0


def test_identified_values_carry_standard_errors_that_cover_the_truth():
    """Verheul's model and the Zener body, 6 stances each at 0.25, 0.5, 1 and 2 % white noise:
    the truth lies within 2 standard errors (delta method through the identification map) for
    90-98 % of the values, and a quarter of the noise gives errors about a quarter as large."""
    from grf_modal.model.identification import VALUE_NAMES
    from grf_modal.offline.rows import fit_row
    from grf_modal.segment import Stance
    rng = np.random.default_rng(2021)
    hits, total, rel = 0, 0, {}
    for model in (verheul_75kg(), zener_75kg()):
        truth = model.values()
        t, f = simulated_stance(model)
        for noise in (0.0025, 0.005, 0.01, 0.02):
            for _ in range(6):
                noisy = f + rng.normal(0, noise * f.max(), f.size)
                row = fit_row(Stance(index=0, t=t, fz=noisy, offset_N=0.0, rate_hz=1000.0),
                              fit_stance(t, noisy))
                for name in VALUE_NAMES:
                    value, se = row[f'id_{name}'], row[f'id_se_{name}']
                    if np.isfinite(truth[name]) and np.isfinite(value) and np.isfinite(se):
                        total += 1
                        hits += abs(value - truth[name]) <= 2 * se
                        rel.setdefault((model.kind, noise), []).append(se / abs(truth[name]))
    assert total >= 240 and 0.90 <= hits / total <= 0.98, (hits, total)
    for kind in ('kelvin_voigt', 'zener'):
        ratio = np.median(rel[kind, 0.0025]) / np.median(rel[kind, 0.01])
        assert ratio == pytest.approx(0.25, rel=0.4), kind
