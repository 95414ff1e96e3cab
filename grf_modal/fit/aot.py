"""Build the fit kernels ahead of time for this machine's CPU.

``python -m grf_modal.fit.aot [--force]`` (scripts/setup.sh) compiles
grf_modal.fit.search_kernels's three entry points and grf_modal.fit.shared_kernels' four (the
runner model's) into grf_modal/fit/_search_aot, an extension
module for this machine's CPU (as numba's JIT compiles them), with a stamp beside it (the
source's SHA-256 and the CPU's signature): grf_modal.fit.search uses the build only while both
match. An up-to-date build is kept unless --force. ``--into DIR`` builds into a wheel's build
directory (setup.py). Needs numba and a C compiler at build time only; ~6 s, ~65 s when numba's
own cache is cold.
"""
from __future__ import annotations

from pathlib import Path
import sys
import time

from numba.pycc import CC

from grf_modal.fit import search
from grf_modal.fit import search_kernels
from grf_modal.fit import shared_kernels

V, M, B = 'f8[::1]', 'f8[:, ::1]', 'b1'      # C-contiguous float64 vector, matrix; a bool


# Each entry point calls the search's own jitted function, so that it is compiled with its
# options (error_model='numpy'): the results are the JIT's, bit for bit (tested).

def stagewise(t, dt, f, i0, max_nfev):
    return search_kernels.stagewise(t, dt, f, i0, max_nfev)


def free_fit(t, dt, f, i0, max_nfev, probe_nfev):
    return search_kernels.free_fit(t, dt, f, i0, max_nfev, probe_nfev)


def refit(t, dt, f, stage, free_theta, free_params, others, mu, w, with_prior, two_modes,
          max_nfev, probe_nfev):
    return search_kernels.refit(t, dt, f, stage, free_theta, free_params, others, mu, w,
                                with_prior, two_modes, max_nfev, probe_nfev)


def fixed_basis(t, f, lens, own, has_own, a_od, has_od):
    return shared_kernels.fixed_basis(t, f, lens, own, has_own, a_od, has_od)


def project_shared(t, lens, q0, f0, shared, jacobian, basis):
    return shared_kernels.project_shared(t, lens, q0, f0, shared, jacobian, basis)


def polish_shared(t, lens, q0, f0, shared, iterations, tol, lo, hi):
    return shared_kernels.polish_shared(t, lens, q0, f0, shared, iterations, tol, lo, hi)


def own_fit(t, f, lens, own, has_own, a_od, has_od, log_rate, shared, iterations, tol, lo, hi):
    return shared_kernels.own_fit(t, f, lens, own, has_own, a_od, has_od, log_rate, shared,
                                  iterations, tol, lo, hi)


T = 'f8[:, :, ::1]'           # a C-contiguous 3-d array
IV = 'i8[::1]'              # a C-contiguous int64 vector

# Results in the order of grf_modal.fit.search's Stagewise, FreeFitOut and Refit fields, and
# of the runner's kernels (grf_modal.fit.shared_kernels).
SIGNATURES = {
    stagewise: f'Tuple(({V}, i8, {B}))({V}, f8, {V}, i8, i8)',
    free_fit: f'Tuple(({V}, {B}, i8, {V}, {V}, f8, {M}, {B}, {B}, i8))({V}, f8, {V}, i8, i8, i8)',
    refit: f'Tuple(({V}, {B}, {V}, f8, {B}, i8))({V}, f8, {V}, {V}, {V}, {V}, {M}, {V}, {V}, '
           f'{B}, {B}, i8, i8)',
    fixed_basis: f'Tuple(({T}, {M}))({M}, {M}, {IV}, {M}, {B}, {V}, {B})',
    project_shared: f'Tuple(({M}, {T}, {T}))({M}, {IV}, {T}, {M}, {M}, {B}, {B})',
    polish_shared: f'Tuple(({M}, {M}))({M}, {IV}, {T}, {M}, {M}, i8, f8, {V}, {V})',
    own_fit: f'Tuple(({M}, {V}))({M}, {M}, {IV}, {M}, {B}, {V}, {B}, {B}, {M}, i8, f8, {V}, '
             f'{V})',
}


def build(out: Path = search.HERE) -> float:
    """Compile the extension into out with its stamp (source and CPU); the seconds it took."""
    start = time.perf_counter()
    cc = CC('_search_aot')
    cc.output_dir = str(out)
    cc.target_cpu = 'host'
    for fn, signature in SIGNATURES.items():
        cc.export(fn.__name__, signature)(fn)
    stamp = Path(out) / search.AOT_HASH.name
    stamp.unlink(missing_ok=True)                  # a half-written build is never used
    cc.compile()
    stamp.write_text(search.build_stamp())
    return time.perf_counter() - start


if __name__ == '__main__':
    if len(sys.argv) > 1 and sys.argv[1] == '--into':      # setup.py: into a wheel's build
        print(f'grf_modal.fit.aot: fit kernels built ahead of time in '
              f'{build(Path(sys.argv[2])):.1f} s', file=sys.stderr)
    elif search.SOURCE == 'aot' and '--force' not in sys.argv:
        print(f'grf_modal.fit.aot: the ahead-of-time kernels are up to date ({search.HERE})',
              file=sys.stderr)
    else:
        print(f'grf_modal.fit.aot: fit kernels built ahead of time in {build():.1f} s '
              f'({search.HERE})', file=sys.stderr)
