"""Peak memory and time of the offline tools on long recordings, synthesized by tiling the
bundled trial (random gain and 3 N noise per tile; grf_modal.synthetic.long_run): the streaming
`grf-modal fit --json` against the same command of an earlier revision (default 497e707, the
last whole-recording one; extracted with git archive, kernels compiled before timing), in the
same run, and `segment`, `report`, `bag-info` and `bag-repair` alone. Each command runs as its
own process; its peak RSS is the kernel's (wait4 of the finished child), and for process trees
(report's workers) the largest sum over the tree, polled every 0.1 s.

    python bench/memory.py [--cases 1h_1000Hz,4h_2000Hz] [--tools fit,baseline,segment,...]
        [--baseline-rev REV]
"""
import argparse
import os
from pathlib import Path
import subprocess
import sys
import tempfile
import threading
import time

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
CASES = {'10min_1000Hz': (600.0, 1000.0), '1h_1000Hz': (3600.0, 1000.0),
         '4h_2000Hz': (14400.0, 2000.0)}


def compiled(tree: Path) -> Path:
    """tree, its fit kernels compiled (as scripts/setup.sh does): a first compilation (~370 MB,
    once per install) is not what a long recording costs."""
    subprocess.run([sys.executable, '-c', 'from grf_modal.fit.fitting import warm_up; warm_up()'],
                   cwd=tree, check=True, env={**os.environ, 'PYTHONPATH': str(tree)})
    return tree


def baseline_tree(rev: str, into: Path) -> Path:
    """The source tree of revision rev (git archive), its fit kernels compiled."""
    tree = into / f'grf_modal_{rev}'
    if not tree.exists():
        tree.mkdir(parents=True)
        archive = subprocess.run(['git', '-C', str(ROOT), 'archive', rev], check=True,
                                 capture_output=True).stdout
        subprocess.run(['tar', '-x', '-C', str(tree)], input=archive, check=True)
    return compiled(tree)


def synthesize(path: Path, duration_s: float, rate_hz: float) -> None:
    """A project CSV of the tiled bundled trial (written tile by tile)."""
    from grf_modal.io.csv_reader import read_csv
    from grf_modal.io.recording import default_recording_path
    from grf_modal.synthetic import long_run
    rec = read_csv(default_recording_path())
    with path.open('w') as fh:
        fh.write('time_s,fz_N\n')
        for t, f in long_run(rec.t, rec.fz, duration_s,
                             rate_hz=0.0 if rate_hz == 1000.0 else rate_hz):
            np.savetxt(fh, np.column_stack([t, f]), delimiter=',', fmt=['%.6f', '%.2f'])


def write_bag(csv_path: Path, bag: Path) -> int:
    """The CSV's samples as force_plate/wrench messages of an MCAP bag (block by block)."""
    from grf_modal.io.bag_writer import BagWriter
    from grf_modal.io.recording import open_recording
    from grf_modal.io.wrench_cdr import pack
    n, topic = 0, '/force_plate/wrench'
    w = BagWriter(bag)
    w.add_topic(topic, 'geometry_msgs/msg/WrenchStamped')
    for block in open_recording(csv_path):
        for t, f in zip(np.rint(block.t * 1e9).astype(np.int64).tolist(), block.fz.tolist()):
            w.write(topic, pack(t, f, 'force_plate'), t)
            n += 1
    w.close()
    return n


def tree_rss_kb(pid: int) -> int:
    """Resident memory of pid and its descendants (kB), from /proc."""
    total, todo = 0, [pid]
    while todo:
        p = todo.pop()
        try:
            with open(f'/proc/{p}/status') as fh:
                total += next(int(x.split()[1]) for x in fh if x.startswith('VmRSS'))
            for task in os.listdir(f'/proc/{p}/task'):
                with open(f'/proc/{p}/task/{task}/children') as fh:
                    todo += [int(c) for c in fh.read().split()]
        except (OSError, StopIteration):
            pass
    return total


def measure(cmd: list, out_path: Path, cwd=None, env=None) -> dict:
    """Run cmd (stdout to out_path): wall time (s), peak RSS of its largest process (the
    kernel's, from wait4) and of the whole tree (polled)."""
    start = time.perf_counter()
    err_path = out_path.with_suffix('.err')
    with out_path.open('w') as out, err_path.open('w') as err:
        proc = subprocess.Popen(cmd, stdout=out, stderr=err, cwd=cwd, env=env)
        peak, running = [0], [True]

        def poll():
            while running[0]:
                peak[0] = max(peak[0], tree_rss_kb(proc.pid))
                time.sleep(0.1)
        watcher = threading.Thread(target=poll, daemon=True)
        watcher.start()
        _, status, usage = os.wait4(proc.pid, 0)
        running[0] = False
        watcher.join()
        proc.returncode = os.waitstatus_to_exitcode(status)
    wall = time.perf_counter() - start
    if proc.returncode:
        raise RuntimeError(f'{" ".join(map(str, cmd))} failed: '
                           f'{err_path.read_text().strip()[-500:]}')
    return {'wall_s': wall, 'rss_mb': usage.ru_maxrss / 1024, 'tree_mb': peak[0] / 1024}


def stances_in(path: Path) -> int:
    import json
    return sum(r['status'] != 'partial' for r in json.loads(path.read_text())['stances'])


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument('--cases', default='1h_1000Hz,4h_2000Hz')
    ap.add_argument('--tools', default='fit,baseline,segment,report,bag-info,bag-repair',
                    help='baseline (fit of --baseline-rev) is skipped for recordings over 2 h '
                    '(its memory grows with the length)')
    ap.add_argument('--baseline-rev', default='497e707')
    ap.add_argument('--keep', help='directory for the synthesized files (default: temporary)')
    args = ap.parse_args()
    tools = args.tools.split(',')
    cli = [sys.executable, '-m', 'grf_modal.cli']
    work = Path(args.keep or tempfile.mkdtemp(prefix='grf_bench_memory_'))
    work.mkdir(parents=True, exist_ok=True)
    old = baseline_tree(args.baseline_rev, work) if 'baseline' in tools else None
    compiled(ROOT)
    print(f'{"case":14} {"tool":22} {"samples":>10} {"stances":>8} {"wall s":>8} '
          f'{"ms/stance":>9} {"peak RSS MB":>11} {"tree MB":>8}', flush=True)
    for case in args.cases.split(','):
        duration, rate = CASES[case]
        src = work / f'{case}.csv'
        if not src.exists():
            synthesize(src, duration, rate)
        samples = int(round(duration * rate))
        runs = {'fit': cli + ['fit', '--json', '--workers', '1', str(src)],   # as the baseline
                'baseline': cli + ['fit', '--json', str(src)],
                'segment': cli + ['segment', '--json', str(src)],
                'report': cli + ['report', str(src), '--out', str(work / f'{case}_report')]}
        bag = work / f'{case}_bag'
        if {'bag-info', 'bag-repair'} & set(tools) and not bag.exists():
            write_bag(src, bag)
        runs['bag-info'] = cli + ['bag-info', str(bag)]
        runs['bag-repair'] = cli + ['bag-repair', str(bag)]
        n_stances = None
        for tool in tools:
            if tool == 'baseline' and duration > 7200:
                continue
            out = work / f'{case}_{tool}.out'
            where = {'cwd': old, 'env': {**os.environ, 'PYTHONPATH': str(old)}} \
                if tool == 'baseline' else {}
            m = measure(runs[tool], out, **where)
            if tool == 'fit':
                n_stances = stances_in(out)
            if tool == 'baseline':
                n_stances = n_stances or stances_in(out)
            n = n_stances if tool in ('fit', 'baseline', 'report') else None
            per = f'{1e3 * m["wall_s"] / n:9.2f}' if n else f'{"":9}'
            name = f'fit@{args.baseline_rev}' if tool == 'baseline' else tool
            print(f'{case:14} {name:22} {samples:>10} {n or "":>8} {m["wall_s"]:>8.1f} {per} '
                  f'{m["rss_mb"]:>11.0f} {m["tree_mb"]:>8.0f}', flush=True)
    return 0


if __name__ == '__main__':
    sys.exit(main())
