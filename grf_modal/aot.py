"""Build the fit kernels ahead of time: ``python -m grf_modal.aot [--force]`` compiles
grf_modal.varpro's four entry points into grf_modal/_varpro_aot (an extension module for this
machine's CPU, as numba's JIT compiles them) and stores the source's SHA-256 beside it, so
that grf_modal.kernels uses the build only while it matches the source (an up-to-date build
is kept unless --force). Needs numba and a C compiler at build time only; ~6 s, ~25 s when
numba's own cache is cold."""
from __future__ import annotations

import sys
import time

from numba.pycc import CC

from grf_modal import kernels
from grf_modal import varpro

V, M = 'f8[::1]', 'f8[:, ::1]'                 # C-contiguous float64 vector and matrix


# Each entry point calls varpro's own jitted function, so that it is compiled with varpro's
# options (error_model='numpy'): the results are the JIT's, bit for bit (tested).

def levenberg_marquardt(t, dt, y, n_osc, n_exp, theta0, lo, hi, max_nfev, ftol, xtol, gtol,
                        mu_prior, w_prior):
    return varpro.levenberg_marquardt(t, dt, y, n_osc, n_exp, theta0, lo, hi, max_nfev, ftol,
                                      xtol, gtol, mu_prior, w_prior)


def multistart(t, dt, y, n_osc, n_exp, starts, lo, hi, margin, probe_nfev, max_nfev, refine,
               tol, mu_prior, w_prior):
    return varpro.multistart(t, dt, y, n_osc, n_exp, starts, lo, hi, margin, probe_nfev,
                             max_nfev, refine, tol, mu_prior, w_prior)


def screen(t, dt, y, kinds, cand, counts):
    return varpro.screen(t, dt, y, kinds, cand, counts)


def residual_jacobian(t, dt, y, theta, n_osc, n_exp):
    return varpro.residual_jacobian(t, dt, y, theta, n_osc, n_exp)


SIGNATURES = {
    levenberg_marquardt: f'Tuple(({V}, {V}, f8, i8, b1))({V}, f8, {V}, i8, i8, {V}, {V}, {V}, '
                         f'i8, f8, f8, f8, {V}, {V})',
    multistart: f'Tuple(({V}, {V}, f8, b1, i8, {M}, {V}))({V}, f8, {V}, i8, i8, {M}, {V}, {V}, '
                f'f8, i8, i8, b1, f8, {V}, {V})',
    screen: f'{V}({V}, f8, {V}, i8[::1], f8[:, :, ::1], i8[::1])',
    residual_jacobian: f'Tuple(({V}, {M}, {V}))({V}, f8, {V}, {V}, i8, i8)',
}


def build() -> float:
    """Compile the extension and write its source hash; the seconds it took."""
    start = time.perf_counter()
    cc = CC('_varpro_aot')
    cc.output_dir = str(kernels.HERE)
    cc.target_cpu = 'host'
    for fn, signature in SIGNATURES.items():
        cc.export(fn.__name__, signature)(fn)
    kernels.AOT_HASH.unlink(missing_ok=True)        # a half-written build is never used
    cc.compile()
    kernels.AOT_HASH.write_text(kernels.source_hash() + '\n')
    return time.perf_counter() - start


if __name__ == '__main__':
    if kernels.SOURCE == 'aot' and '--force' not in sys.argv:
        print(f'grf_modal.aot: the ahead-of-time kernels are up to date ({kernels.HERE})',
              file=sys.stderr)
    else:
        print(f'grf_modal.aot: fit kernels built ahead of time in {build():.1f} s '
              f'({kernels.HERE})', file=sys.stderr)
