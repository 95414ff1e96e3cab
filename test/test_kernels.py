"""The fit kernels built ahead of time are numba's, bit for bit, and are used only while they
match their source."""
import subprocess
import sys

import numpy as np
import pytest

from grf_modal.fit import fitting
from grf_modal.fit import search
from grf_modal.fit import search_kernels
from grf_modal.segment import segment


def aot_module():
    try:
        from grf_modal.fit import _search_aot
    except ImportError:
        pytest.skip('no ahead-of-time build '
                    '(scripts/setup.sh makes it: python -m grf_modal.fit.aot)')
    return _search_aot


def test_the_ahead_of_time_kernels_fit_real_stances_exactly_as_the_jit(treadmill, monkeypatch):
    """Every parameter, NRMSE and evaluation count of 6 real stances, free and with a prior,
    equal whichever build the fit calls."""
    aot = aot_module()
    stances = [s for s in segment(treadmill.t, treadmill.fz) if s.complete][:6]

    def fits(module):
        monkeypatch.setattr(search, '_kernels', module)
        free = [fitting.fit_stance(s.t, s.fz) for s in stances]
        prior = fitting.Prior.from_params([f.free for f in free])
        return [(f.params.as_array(), f.nrmse_pct, f.iterations)
                for f in free + [fitting.fit_stance(s.t, s.fz, prior=prior) for s in stances]]

    for (p_aot, e_aot, n_aot), (p_jit, e_jit, n_jit) in zip(fits(aot), fits(search_kernels)):
        assert np.array_equal(p_aot, p_jit) and e_aot == e_jit and n_aot == n_jit


def test_a_build_from_another_source_or_for_another_cpu_is_not_used(tmp_path, monkeypatch):
    stale = tmp_path / 'stale.sha256'
    monkeypatch.setattr(search, 'AOT_HASH', stale)
    stale.write_text(search.build_stamp().replace(search.source_hash(), '0' * 64))
    assert search._load()[-1] == 'jit'
    stale.write_text(search.build_stamp().replace(search.cpu_signature(), 'f' * 16))
    assert search._load()[-1] == 'jit'
    stale.write_text(search.source_hash() + '\n')              # a stamp without its CPU
    assert search._load()[-1] == 'jit'
    stale.write_text(search.build_stamp())
    aot_module()
    assert search._load()[-1] == 'aot'


def test_with_the_build_a_fit_imports_neither_numba_nor_scipy():
    """The ~0.8 s of numba's import and LLVM start, and the ~0.15 s of scipy's BLAS that
    numba's matrix products would load, are off every process's start-up."""
    aot_module()
    if search.SOURCE != 'aot':
        pytest.fail('the ahead-of-time build does not match its source: run python -m '
                    'grf_modal.fit.aot')
    code = ('import sys; from grf_modal.fit.fitting import warm_up; warm_up(); '
            'print(sorted({"numba", "scipy"} & set(sys.modules)))')
    out = subprocess.run([sys.executable, '-c', code], capture_output=True, text=True,
                         check=True).stdout
    assert out.strip() == '[]'


def test_the_runner_kernels_built_ahead_of_time_are_the_jits_and_load_no_scipy():
    """The runner model's compiled inner loops (grf_modal.fit.shared_kernels) give the same
    arrays whichever build runs them, and a runner estimate with the build imports neither
    numba nor scipy."""
    from grf_modal.fit import shared_kernels
    from grf_modal.fit import shared_poles as sp
    from grf_modal.synthetic import runner_trial
    aot = aot_module()
    t, f, _ = runner_trial('jog', n_steps=8, seed=3)
    windows = [(s.t - s.t[0], s.fz) for s in segment(t, f) if s.complete]
    b = sp.batch(windows)
    N = len(windows)
    own = np.tile(sp.pole(1.8, 0.05), (N, 1))
    a_od = np.full(N, -50.0)
    shared = np.array([sp.pole(21.0, 0.15)])
    for name, args in (('fixed_basis', (b.t, b.f, b.lens, own, True, a_od, True)),
                       ('own_fit', (b.t, b.f, b.lens, own, True, a_od, True, False, shared, 6,
                                    sp.OWN_STOP, sp.OWN_LO, sp.OWN_HI)),
                       ('own_fit', (b.t, b.f, b.lens, own, False, a_od, True, True, shared, 6,
                                    sp.OWN_STOP, sp.OWN_LO, sp.OWN_HI))):
        for x, y in zip(getattr(aot, name)(*args), getattr(shared_kernels, name)(*args)):
            assert np.array_equal(x, y)
    q, f0 = aot.fixed_basis(b.t, b.f, b.lens, own, True, a_od, True)
    for x, y in zip(aot.project_shared(b.t, b.lens, q, f0, shared, True, True),
                    shared_kernels.project_shared(b.t, b.lens, q, f0, shared, True, True)):
        assert np.array_equal(x, y)
    lo, hi = sp._bounds(shared)
    for x, y in zip(aot.polish_shared(b.t, b.lens, q, f0, shared, 8, 1.0, lo, hi),
                    shared_kernels.polish_shared(b.t, b.lens, q, f0, shared, 8, 1.0, lo, hi)):
        assert np.array_equal(x, y)
    if search.SOURCE != 'aot':
        pytest.fail('the ahead-of-time build does not match its source: run python -m '
                    'grf_modal.fit.aot')
    code = ('import sys; from grf_modal.synthetic import runner_trial; '
            'from grf_modal.segment import segment; from grf_modal.fit import runner; '
            't, f, _ = runner_trial("jog", n_steps=8, seed=3); '
            'st = [runner.StanceBody(s.t - s.t[0], s.fz, -1.0, 11.0, float("nan")) '
            'for s in segment(t, f) if s.complete]; '
            'assert runner.estimate(st) is not None; '
            'print(sorted({"numba", "scipy"} & set(sys.modules)))')
    out = subprocess.run([sys.executable, '-c', code], capture_output=True, text=True,
                         check=True).stdout
    assert out.strip() == '[]'
