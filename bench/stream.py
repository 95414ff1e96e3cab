"""Streaming benchmarks across processes (real DDS):

1. the highest sample rate the runner -> segmenter link sustains with zero loss, against a
   plain rclpy subscriber with a trivial callback (the baseline) in the same run;
2. recorder loss at 2.5 and 5 kHz (--recorder-rates), in the same run; with --disk-load,
   while another process writes GiB after GiB through the page cache (as a pip install or a
   copy does), which stalls every writer of that disk now and then.

(The latency from a liftoff to its stance/modes message is bench/latency.py.)

    python bench/stream.py [--rates 1000,2500,5000] [--disk-load]
"""
import argparse
import contextlib
import os
from pathlib import Path
import re
import signal
import subprocess
import sys
import tempfile
import time


from grf_modal.ros.procs import Graph
from grf_modal.ros.procs import ROOT
from grf_modal.ros.procs import wait_graph

BENCH = ROOT / 'bench'


def counter(log: str, key: str) -> float:
    found = re.findall(rf'\b{re.escape(key)}=([0-9.e+-]+)', log)
    return float(found[-1]) if found else float('nan')


def runner(g, rate_hz, n_steps=10, name='simulator'):
    """Samples sent by a runner-mode simulator at rate_hz, and the rate it achieved."""
    g.start('simulator', 'mode:=runner', f'sample_rate_hz:={float(rate_hz)}',
            f'n_steps:={n_steps}', 'step_frequency_hz:=2.5', 'wait_for_subscribers:=1',
            'noise_N:=5.0', name=name)
    assert g.wait(name, timeout=120) == 0, g.log(name)
    return counter(g.log(name), 'samples_out'), counter(g.log(name), 'achieved_rate_hz')


def loss(tmp, rate_hz, node):
    """Fraction of samples the receiving process did not get, at rate_hz."""
    g = Graph(tmp / f'{node}_{rate_hz}')
    g.tmp.mkdir(parents=True, exist_ok=True)
    try:
        if node == 'trivial':
            g.start('trivial', script=BENCH / 'trivial_sub.py')
        else:
            g.start('segmenter')
        wait_graph(g.env, {'/force_plate/wrench': 1})
        sent, achieved = runner(g, rate_hz)
        g.stop(list(g.procs)[0])
        got = counter(g.log(list(g.procs)[0]), 'samples')
    finally:
        g.close()
    return 1.0 - got / sent, achieved


@contextlib.contextmanager
def disk_load(tmp: Path):
    """Write 6 GiB files through the page cache, one after another, until the block ends.

    6 GiB is beyond the kernel's dirty-page limit here: that disk's writers are throttled.
    """
    script = (f'while true; do dd if=/dev/zero of={tmp}/hog bs=1M count=6144 status=none; '
              f'rm -f {tmp}/hog; done')
    hog = subprocess.Popen(['bash', '-c', script], start_new_session=True)
    try:
        yield
    finally:
        os.killpg(hog.pid, signal.SIGTERM)           # the loop and its dd
        hog.wait()
        (tmp / 'hog').unlink(missing_ok=True)


def recorder_loss(tmp, rate_hz=2500, load=False):
    g = Graph(tmp / f'recorder_{rate_hz}_{"load" if load else "idle"}')
    g.tmp.mkdir(parents=True, exist_ok=True)
    bag = g.tmp / 'bag'
    try:
        g.start('recorder', f'output:={bag}', 'topics:=["force_plate/wrench"]')
        wait_graph(g.env, {'/force_plate/wrench': 1})
        with disk_load(g.tmp) if load else contextlib.nullcontext():
            sent, _ = runner(g, rate_hz, n_steps=20)
        time.sleep(1.0)
        g.stop('recorder', sig=signal.SIGTERM)
        got = counter(g.log('recorder'), 'messages[/force_plate/wrench]')
    finally:
        g.close()
    return sent, got


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument('--rates', default='1000,2500,4000,5000,6500')
    ap.add_argument('--recorder-rates', default='2500,5000')
    ap.add_argument('--disk-load', action='store_true',
                    help='measure the recorder also while another process fills the disk')
    args = ap.parse_args()
    rates = [int(r) for r in args.rates.split(',') if r]
    tmp = Path(tempfile.mkdtemp(prefix='grf_bench_'))
    print('1. loss across processes (runner -> receiver), 10 stances per rate')
    print(f'{"rate Hz":>8} {"sent at Hz":>10} {"trivial rclpy sub":>18} {"segmenter":>10}')
    best = {'trivial': 0, 'segmenter': 0}
    failed = set()
    for r in rates:
        (lt, at), (ls, aseg) = loss(tmp, r, 'trivial'), loss(tmp, r, 'segmenter')
        print(f'{r:>8} {min(at, aseg):>10.0f} {100 * lt:>17.2f}% {100 * ls:>9.2f}%', flush=True)
        for k, v in (('trivial', lt), ('segmenter', ls)):
            if v > 0:
                failed.add(k)          # sustained = every rate up to this one lost nothing
            elif k not in failed:
                best[k] = r
    ratio = best['segmenter'] / best['trivial'] if best['trivial'] else float('nan')
    print(f'   highest zero-loss rate: segmenter {best["segmenter"]} Hz, trivial subscriber '
          f'{best["trivial"]} Hz (ratio {ratio:.2f})')
    for r in (int(x) for x in args.recorder_rates.split(',') if x):
        for load in (False, True) if args.disk_load else (False,):
            sent, got = recorder_loss(tmp, r, load)
            print(f'2. recorder at {r} Hz{" under disk load" if load else ""}: {int(got)} of '
                  f'{int(sent)} recorded, loss {100 * (1 - got / sent):.3f} %', flush=True)
    return 0


if __name__ == '__main__':
    sys.exit(main())
