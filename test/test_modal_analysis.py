"""State-space modal analysis against Eq. (87), Eq. (109) and direct integration."""
import numpy as np
import pytest

from grf_modal.lpm.catalogue import azm5_table8
from grf_modal.lpm.catalogue import lpm3_table12
from grf_modal.reference import tables


def test_5dof_eigenvalues_equal_eq87_to_every_printed_digit():
    ana = azm5_table8('soft').analysis()
    printed = tables()['five_dof_modal_analysis']['eigenvalues']
    for got, (re, im) in zip(ana.eigenvalues, printed):
        decimals = 0 if abs(re) > 1e4 else 2
        assert round(got.real, decimals) == pytest.approx(re)
        assert round(got.imag, 2) == pytest.approx(im)


def test_3dof_eigenvalues_equal_eq109_within_a_tenth_of_a_percent():
    ana = lpm3_table12().analysis()
    printed = tables()['three_dof_modal_analysis']['eigenvalues']   # 109d conjugated (errata)
    for got, (re, im) in zip(ana.eigenvalues, printed):
        assert abs(got - complex(re, im)) <= 1e-3 * abs(complex(re, im))


def test_thesis_order_is_underdamped_pairs_then_overdamped():
    ana = azm5_table8('soft').analysis()
    assert ana.n_underdamped == 3
    assert all(abs(e.imag) > 0 for e in ana.eigenvalues[:6])
    assert all(e.imag == 0 for e in ana.eigenvalues[6:])


@pytest.mark.parametrize('model', [azm5_table8('soft'), lpm3_table12()], ids=['5dof', '3dof'])
def test_sum_of_modal_grfs_equals_direct_integration(model):
    t = np.linspace(0.0, 0.35, 701)
    modal = np.sum([m.evaluate(t) for m in model.modes()], axis=0)
    direct = model.integrate(t)
    assert np.max(np.abs(modal - direct)) <= 1e-6 * np.max(np.abs(direct))


def test_modal_grf_starts_at_zero_for_the_azm():
    """The AZM has no ground damper: GRF(0) = k0 x0 + k01 x1 = 0 at touchdown."""
    model = azm5_table8('soft')
    assert abs(sum(m.evaluate(np.array([0.0]))[0] for m in model.modes())) < 1e-6


def test_mode_table_corrects_table10_and_table13():
    """Table 10 prints zeta 0.6105 / fn 16.27 Hz and zeta 0.8591; Table 13 zeta 0.6577 /
    25.08 Hz. The eigenvalues give 0.6128 / 16.20 Hz, 0.8519 and 0.673 / 24.28 Hz."""
    five = azm5_table8('soft').analysis().table()
    assert five[1]['zeta'] == pytest.approx(0.6128, abs=5e-4)
    assert five[1]['fn_hz'] == pytest.approx(16.20, abs=0.01)
    assert five[2]['zeta'] == pytest.approx(0.8519, abs=5e-4)
    three = lpm3_table12().analysis().table()
    assert three[1]['zeta'] == pytest.approx(0.673, abs=1e-3)
    assert three[1]['fn_hz'] == pytest.approx(24.28, abs=0.01)
