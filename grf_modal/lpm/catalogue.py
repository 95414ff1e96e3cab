"""The thesis' linear LPMs built on LinearLPM, with the parameters of its tables.

Mass indices follow the thesis' names; x positive downwards; touchdown velocities as in Table 9 /
Table 12 (0.96 m/s for the foot masses, 2.0 m/s for the upper body), the reading that reproduces
the thesis (errata: Table 1's 0.6 m/s is the original NLM's).
"""
from __future__ import annotations

from grf_modal.lpm.network import GROUND
from grf_modal.lpm.network import LinearLPM
from grf_modal.reference import tables

NLM_BODY = {'m1': 6.15, 'm2': 6.0, 'm3': 12.58, 'm4': 50.34,
            'k1': 6000.0, 'k2': 6000.0, 'k3': 10000.0, 'k4': 10000.0, 'k5': 18000.0,
            'c1': 300.0, 'c2': 650.0, 'c4': 1900.0}
M0 = 0.01          # kg, the AZM's small mass
MT = 75.08         # kg, total body mass of the 3-DOF model (Table 11)


def azm5(k0: float, k01: float, c0: float, *, v_foot: float = 0.96, v_body: float = 2.0,
         name: str = 'azm5') -> LinearLPM:
    """Nigg & Liu's body with the adapted Zener ground contact (5-DOF, Eq. 31 with M/C/K_5D).

    Masses [m0, m1, m2, m3, m4]; ground: k0 on m0, k01 on m1; c0 joins m0 and m1.
    """
    b = NLM_BODY
    return LinearLPM(
        name=name,
        masses=(M0, b['m1'], b['m2'], b['m3'], b['m4']),
        springs=((0, GROUND, k0), (1, GROUND, k01), (1, 3, b['k1']), (1, 2, b['k2']),
                 (2, 3, b['k3']), (3, 4, b['k4']), (3, 4, b['k5'])),
        dampers=((0, 1, c0), (1, 3, b['c1']), (1, 2, b['c2']), (3, 4, b['c4'])),
        v0=(v_foot, v_foot, v_foot, v_body, v_body))


def lpm3(k0: float, k01: float, k1: float, c0: float, c1: float, m1: float, *,
         m_total: float = MT, v_foot: float = 0.96, v_body: float = 2.0,
         name: str = 'lpm3') -> LinearLPM:
    """Derrick's two-mass model with the AZM (3-DOF, Eq. 106).

    Masses [m0, m1, m3], m3 the rest of m_total; k1 and c1 join m1 and m3.
    """
    m3 = m_total - M0 - m1
    if m3 <= 0:
        raise ValueError(f'm1 = {m1} kg leaves no upper-body mass of {m_total} kg')
    return LinearLPM(
        name=name, masses=(M0, m1, m3),
        springs=((0, GROUND, k0), (1, GROUND, k01), (1, 2, k1)),
        dampers=((0, 1, c0), (1, 2, c1)),
        v0=(v_foot, v_foot, v_body))


def azm5_table8(sole: str) -> LinearLPM:
    """Table 8's fitted AZM (sole 'soft' or 'hard')."""
    p = tables()['azm_fit_to_nlm_5dof'][sole]
    return azm5(p['k0'], p['k01'], p['c0'], name=f'azm5_{sole}')


def lpm3_table11(sole: str) -> LinearLPM:
    """Table 11's fitted 3-DOF model (sole 'soft' or 'hard'); m1 = ratio * m_T."""
    p = tables()['three_dof_fit_to_nlm'][sole]
    return lpm3(p['k0'], p['k01'], p['k1'], p['c0'], p['c1'], p['m1_over_mT'] * MT,
                name=f'lpm3_{sole}')


def lpm3_table12() -> LinearLPM:
    """Table 12's 3-DOF model as printed (masses rounded: m1 = 16.11, m3 = 58.96 kg)."""
    p = tables()['three_dof_modal_analysis']
    ms, ks, cs = p['masses_kg'], p['springs_N_per_m'], p['dampers_Ns_per_m']
    return lpm3(ks['k0'], ks['k01'], ks['k1'], cs['c0'], cs['c1'], ms['m1'],
                m_total=ms['m0'] + ms['m1'] + ms['m3'], name='lpm3_table12')


def lpm3_table21() -> LinearLPM:
    """Appendix A's Table 21 (3-DOF fitted to Tongen & Wunderlich).

    As printed it gives an implausible stance (about 4 BW active peak, impulse 40 % above the
    data): likely misprinted. Kept to show it, flagged by ``IMPLAUSIBLE``.
    """
    p = tables()['three_dof_fit_to_tongen_appendix_a']
    ms, ks, cs = p['masses_kg'], p['springs_N_per_m'], p['dampers_Ns_per_m']
    return lpm3(ks['k0'], ks['k01'], ks['k1'], cs['c0'], cs['c1'], ms['m1'],
                m_total=ms['m0'] + ms['m1'] + ms['m3'], name='lpm3_table21')


IMPLAUSIBLE = {'lpm3_table21': 'Table 21 as printed: ~4 BW active peak, impulse ~40 % above '
                               'the Tongen & Wunderlich data it was fitted to (misprint?)'}


def verheul(p1: float, p2: float, v1: float, v2: float, w1: float, w2: float, lam: float,
            zeta: float, *, body_mass: float = 1.0, name: str = 'verheul') -> LinearLPM:
    """Verheul et al. (2019) 2-DOF in its natural parameters (Table 4).

    Reading stated: w1, w2 are natural angular frequencies in rad/s (Table 5's 'N/m/kg' unit is
    ambiguous; read so, the optimized row gives a plausible stance). Errata applied: (1 + lambda)
    in Eq. 22-23 and GRF = -(k2 p2 + c v2) in Eq. 27. Verheul's p, v are positive upwards; here
    x = -p, so v0 = (-v1, -v2) and x0 = (-p1, -p2). Masses m1 = lam/(1+lam) BM (upper),
    m2 = BM/(1+lam) (lower); k1 = m1 w1^2 joins them, k2 = m2 w2^2 and c = 2 zeta sqrt(k2 m2)
    join m2 to the ground. The default body_mass of 1 kg gives the GRF in N/kg.
    """
    m1 = lam / (1.0 + lam) * body_mass
    m2 = body_mass / (1.0 + lam)
    k1, k2 = m1 * w1 ** 2, m2 * w2 ** 2
    c = 2.0 * zeta * (k2 * m2) ** 0.5
    return LinearLPM(name=name, masses=(m1, m2), springs=((0, 1, k1), (1, GROUND, k2)),
                     dampers=((1, GROUND, c),), v0=(-v1, -v2), x0=(-p1, -p2))


def verheul_table5(row: str = 'optimized') -> tuple[LinearLPM, dict]:
    """Table 5's row ('optimized' or 'derrick_2000') and its raw values."""
    p = tables()['verheul_2019_two_dof'][row]
    return verheul(p['p1_m'], p['p2_m'], p['v1_mps'], p['v2_mps'], p['w1'], p['w2'],
                   p['lambda'], p['zeta'], name=f'verheul_{row}'), p
