"""A disk that stalls under the recorder at 2 kHz: its writes blocked for --stall seconds.

The recorder writes its bag to an ext4 file system on a loop device, which `fsfreeze` freezes
mid-stream (every write to it blocks, in the kernel, until it is thawed), while the bundled
trial resampled to 2 kHz plays in real time through segmenter and decomposer over DDS in an
isolated domain. Printed: the samples and stances of the file missing from the bag (read back
with mcap's reader), and the recorder's counters. Needs root (losetup, mount, fsfreeze); says
so and exits 2 without.

    sudo python bench/disk_stall.py [--stall 2] [--at 10]
"""
import argparse
import os
from pathlib import Path
import shutil
import signal
import subprocess
import sys
import tempfile
import time

import numpy as np

from grf_modal.io.csv_reader import read_csv
from grf_modal.io.csv_reader import write_csv
from grf_modal.io.recording import default_recording_path
from grf_modal.ros.procs import Graph
from grf_modal.ros.procs import wait_graph
from grf_modal.segment import segment
from grf_modal.synthetic import resample
from graphs import read_bags

TOOLS = ('losetup', 'mkfs.ext4', 'mount', 'umount', 'fsfreeze')


def run(cmd):
    subprocess.run(cmd, check=True, capture_output=True)


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument('--stall', type=float, default=2.0, help='seconds the disk is frozen')
    ap.add_argument('--at', type=float, default=10.0, help='seconds into the stream')
    args = ap.parse_args()
    missing = [t for t in TOOLS if shutil.which(t) is None]
    if os.geteuid() != 0 or missing:
        print('bench/disk_stall.py: needs root and ' + ', '.join(TOOLS)
              + (f' (missing: {", ".join(missing)})' if missing else ' (run it as root)'))
        return 2
    rec = read_csv(default_recording_path())
    with tempfile.TemporaryDirectory(prefix='grf_bench_stall_') as tmp:
        tmp = Path(tmp)
        t, f = resample(rec.t, rec.fz, 2000.0)
        path = tmp / 'trial_2000Hz.csv'
        write_csv(path, t, f)
        rec = read_csv(path)
        expected = [s for s in segment(rec.t, rec.fz) if s.complete]
        image, mnt = tmp / 'disk.img', tmp / 'mnt'
        mnt.mkdir()
        with image.open('wb') as fh:
            fh.truncate(512 << 20)
        loop = subprocess.run(['losetup', '-f', '--show', str(image)], check=True,
                              capture_output=True, text=True).stdout.strip()
        frozen = False
        try:
            run(['mkfs.ext4', '-q', loop])
            run(['mount', loop, str(mnt)])
            bag = mnt / 'bag'
            g = Graph(tmp)
            try:
                g.start('recorder', f'output:={bag}',
                        'topics:=["force_plate/wrench", "stance/window", "stance/modes"]')
                g.start('decomposer')
                g.start('segmenter')
                wait_graph(g.env, {'/force_plate/wrench': 2, '/stance/window': 2,
                                   '/stance/modes': 1})
                g.start('player', f'file:={path}', 'wait_for_subscribers:=2')
                start = time.monotonic()
                time.sleep(max(0.0, args.at - (time.monotonic() - start)))
                run(['fsfreeze', '-f', str(mnt)])
                frozen = True
                time.sleep(args.stall)
                run(['fsfreeze', '-u', str(mnt)])
                frozen = False
                print(f'disk frozen at {args.at:.1f} s for {args.stall:.1f} s', flush=True)
                code = g.wait('player', timeout=120)
                g.wait_for_log('decomposer', f'stance {expected[-1].index}:', timeout=60)
                g.stop('segmenter')
                g.stop('decomposer')
                g.stop('recorder', sig=signal.SIGTERM, timeout=60)
                counters = [x for x in g.log('recorder').splitlines() if 'counters:' in x]
            finally:
                if frozen:
                    subprocess.run(['fsfreeze', '-u', str(mnt)])
                g.close()
            stamps, fits = read_bags([bag])
            touchdowns = {t for t, _ in fits}
        finally:
            subprocess.run(['umount', str(mnt)], capture_output=True)
            subprocess.run(['losetup', '-d', loop], capture_output=True)
    want = np.rint(rec.t * 1e9).astype(np.int64)
    lost = np.setdiff1d(want, stamps)
    absent = [s for s in expected if s.touchdown_s not in touchdowns]
    print(f'{want.size} samples at 2 kHz, {len(expected)} stances, player exit {code}')
    print(f'samples missing from the bag: {lost.size}; stances without stance/modes: '
          f'{len(absent)} of {len(expected)}')
    print((counters[-1].split(']: ')[-1] if counters else 'recorder: no counters logged'))
    return 0


if __name__ == '__main__':
    sys.exit(main())
