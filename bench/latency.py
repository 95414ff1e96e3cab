"""Latency from a stance's liftoff sample to its stance/modes message, by the recorder's receive
times, with player, segmenter, decomposer and recorder as separate processes (real DDS), in
real time, on two 2 kHz trials: the bundled real trial resampled, and a sprint-like stress
case (its stances time-scaled to 150 -> 110 ms contacts and 2.5 -> 4 body weights, 50 N of belt
vibration: grf_modal.synthetic.sprint_from_recording).

The liftoff sample is the first sample at or after the interpolated liftoff (the window's last
sample). Per run: the latency's p50, p99 and worst (the first stances included), and its
split: `confirm`, the liftoff confirmation in data time (from the liftoff sample to the sample
at which the segmenter emits the stance, by the segmenter fed the same samples here: 5 ms, or
more where the force lingers near the liftoff level), `beyond`, the latency less that (what the
processes and DDS add), `window`, the liftoff sample to stance/window less the confirmation
(the segmenter and one hop, by the recorder's receive times), `fit`, the fit's wall time, and
`early`, the share of stances the decomposer fitted from stance/tentative (during the
confirmation), and `late`, how much later than the confirmation the confirming sample itself
reached the recorder after the liftoff sample (the stream's pacing and its hop: a share of
`beyond` that no node after the player can take back); then where `beyond` goes, by the
publish times the recorder keeps (when each message was sent): `seg`, from the player's
sending of the confirming sample to the segmenter's of the window, `dec`, from there to the
decomposer's of stance/modes, `rec`, from there to the recorder's reception; after the
slowest stances, how long the decomposer waited for runner estimates in all. Then the cores
each process used while the player played (its CPU time over the wall time). --no-tentative
runs the segmenter with publish_tentative:=false (the fit after the confirmation), in the same
invocation, for the ratio; --py-spy profiles every process. Run it with another install's
interpreter (a plain pip install: numba's JIT) to time that install.

    python bench/latency.py [--runs 3] [--cases trial,sprint] [--no-tentative] [--py-spy EXE]
"""
import argparse
import os
from pathlib import Path
import re
import resource
import signal
import subprocess
import sys
import tempfile
import time

from mcap.reader import make_reader
from mcap_ros2.decoder import DecoderFactory
import numpy as np

from grf_modal.fit import search
from grf_modal.io.csv_reader import read_csv
from grf_modal.io.csv_reader import write_csv
from grf_modal.ros.procs import Graph
from grf_modal.ros.procs import wait_graph
from grf_modal.segment import SegmenterConfig
from grf_modal.segment import StanceSegmenter
from grf_modal.stamps import to_ns
from grf_modal.synthetic import resample
from grf_modal.synthetic import sprint_from_recording

DATA = Path(__file__).resolve().parents[1] / 'data' / 'dryft_treadmill' / \
    'dryft_treadmill_run_1000Hz.csv'


def one_run(tmp: Path, csv: Path, last: int, tentative: bool, py_spy: str = ''):
    tmp.mkdir(parents=True)
    g = Graph(tmp)
    bag = tmp / 'bag'
    try:
        g.start('recorder', f'output:={bag}',
                'topics:=["force_plate/wrench","stance/window","stance/modes"]')
        g.start('decomposer', 'publish_model:=false', *DECOMPOSER)
        g.start('segmenter', f'publish_tentative:={str(tentative).lower()}')
        wait_graph(g.env, {'/force_plate/wrench': 2, '/stance/window': 1, '/stance/modes': 1,
                           '/stance/tentative': 1})
        g.wait_for_log('decomposer', 'fit kernels ready', timeout=120)
        before = {name: cpu_s(p.pid) for name, p in g.procs.items()}
        children = resource.getrusage(resource.RUSAGE_CHILDREN)
        start = time.monotonic()
        g.start('player', f'file:={csv}', 'wait_for_subscribers:=2')
        spies = [subprocess.Popen([py_spy, 'record', '--nonblocking', '--format', 'raw', '-r',
                                   '200', '-o', str(tmp / f'{name}.stacks'), '--pid',
                                   str(p.pid)], stdout=subprocess.DEVNULL,
                                  stderr=subprocess.DEVNULL)
                 for name, p in g.procs.items()] if py_spy else []
        assert g.wait('player', timeout=180) == 0, g.log('player')
        for spy in spies:
            spy.send_signal(signal.SIGINT)
            spy.wait(timeout=30)
        wall = time.monotonic() - start
        after = resource.getrusage(resource.RUSAGE_CHILDREN)
        cpu = {name: (cpu_s(g.procs[name].pid) - s) / wall for name, s in before.items()}
        cpu['player'] = (after.ru_utime + after.ru_stime - children.ru_utime
                         - children.ru_stime) / wall
        g.wait_for_log('decomposer', f'stance {last}:', timeout=60)
        g.stop('decomposer')
        g.stop('recorder', sig=signal.SIGTERM)
    finally:
        g.close()
    counters = re.findall(r'counters: (.*)', g.log('decomposer'))[-1]
    count = {k: float(v) for k, v in (x.split('=') for x in counters.split(', '))}
    wrench_stamp, wrench_recv, wrench_sent, modes, windows = [], [], [], [], {}
    for path in sorted(bag.glob('*.mcap')):
        with path.open('rb') as fh:
            reader = make_reader(fh, decoder_factories=[DecoderFactory()])
            for _, channel, message, msg in reader.iter_decoded_messages():
                if channel.topic == '/force_plate/wrench':
                    wrench_stamp.append(msg.header.stamp.sec * 10**9 + msg.header.stamp.nanosec)
                    wrench_recv.append(message.log_time)
                    wrench_sent.append(message.publish_time)
                elif channel.topic == '/stance/window':
                    f = {d.label: msg.data[d.stride] for d in msg.layout.dim}
                    windows[f['liftoff_s']] = (message.log_time, message.publish_time)
                else:
                    f = {d.label: msg.data[d.stride] for d in msg.layout.dim}
                    if f.get('revised', 0.0) != 1.0:     # a revision is not a stance's latency
                        modes.append((f['liftoff_s'], f['fit_ms'], message.log_time,
                                      int(f['index']), message.publish_time))
    order = np.argsort(wrench_stamp)
    stamps, recv = np.asarray(wrench_stamp)[order], np.asarray(wrench_recv)[order]
    sent = np.asarray(wrench_sent)[order]
    rows = []
    for liftoff_s, fit_ms, recv_modes, index, sent_modes in modes:
        i = int(np.searchsorted(stamps, round(liftoff_s * 1e9) - 1))   # first at/after liftoff
        recv_window, sent_window = windows[liftoff_s]
        rows.append((index, (recv_modes - recv[i]) * 1e-6, (recv_window - recv[i]) * 1e-6,
                     fit_ms, i, sent_window, sent_modes, recv_modes))
    early = count.get('fitted_before_confirmed', 0.0) / max(1.0, len(modes))
    index, lat, window, fit, at, sent_w, sent_m, recv_m = (np.array(c) for c in zip(*rows))

    def late(conf_ms):
        """The confirming sample's arrival after the liftoff sample's (ms), less conf_ms; and
        the hops after the player sent it (ms, by the publish times the recorder kept): to the
        segmenter's window, to the decomposer's stance/modes, to the recorder."""
        j = np.searchsorted(stamps, stamps[at] + np.round(conf_ms * 1e6).astype(np.int64))
        j = np.minimum(j, stamps.size - 1)
        return (recv[j] - recv[at]) * 1e-6 - conf_ms, \
            ((sent_w - sent[j]) * 1e-6, (sent_m - sent_w) * 1e-6, (recv_m - sent_m) * 1e-6)
    return index.astype(int), lat, window, fit, early, cpu, late, \
        count.get('runner_wait_ms_total', 0.0)


def hot_frames(path: Path, n: int = 8) -> list[str]:
    """The n functions with the most samples in py-spy's raw stacks at path: own samples, and
    with what they call (a share of all active samples)."""
    own, total, active = {}, {}, 0
    for line in path.read_text().splitlines():
        stack, _, count = line.rpartition(' ')
        frames = [re.sub(r' \(.*?/(site-packages|grf_modal)/', ' (', f)
                  for f in stack.split(';')[1:]]         # [0] is the thread
        active += int(count)
        if frames:
            own[frames[-1]] = own.get(frames[-1], 0) + int(count)
        for f in set(frames):
            total[f] = total.get(f, 0) + int(count)
    top = sorted(total, key=lambda f: (-own.get(f, 0), -total[f]))[:n]
    return [f'{100 * own.get(f, 0) / active:5.1f} % own, {100 * total[f] / active:5.1f} % with '
            f'callees: {f}' for f in top]


def cpu_s(pid: int) -> float:
    """CPU time (user + system, s) a running process has used so far."""
    fields = Path(f'/proc/{pid}/stat').read_text().rsplit(')', 1)[1].split()
    return (int(fields[11]) + int(fields[12])) / os.sysconf('SC_CLK_TCK')


def trials(tmp: Path, names) -> dict:
    """name -> (2 kHz CSV, index of its last whole stance, index -> its confirmation in data
    time: ms from the liftoff sample to the sample at which the segmenter emits the stance)."""
    rec = read_csv(DATA)
    made = {'trial': resample(rec.t, rec.fz, 2000.0),
            'sprint': sprint_from_recording(rec.t, rec.fz)[:2]}
    out = {}
    for name in names:
        t, f = made[name]
        csv = tmp / f'{name}_2000Hz.csv'
        write_csv(csv, t, f)
        seg, ns, confirmation = StanceSegmenter(SegmenterConfig()), [to_ns(x) for x in t], {}
        for k in range(t.size):                        # sample by sample, as the node does
            s = seg.push_ns(ns[k], float(f[k]))
            if s is not None and s.complete:
                i = int(np.searchsorted(ns, round(s.liftoff_s * 1e9) - 1))
                confirmation[s.index] = (ns[k] - ns[i]) * 1e-6
        out[name] = (csv, max(confirmation), confirmation)
    return out


DECOMPOSER: list = []          # --decomposer's parameters


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument('--runs', type=int, default=3)
    ap.add_argument('--decomposer', default='', metavar='PARAMS',
                    help="the decomposer's parameters, space-separated (e.g. runner:=false)")
    ap.add_argument('--cases', default='trial,sprint')
    ap.add_argument('--no-tentative', action='store_true',
                    help='also run without stance/tentative (the fit after confirmation)')
    ap.add_argument('--py-spy', default='', metavar='PY_SPY',
                    help="profile every process of each run with this py-spy executable and "
                         "print each one's hottest functions")
    args = ap.parse_args()
    DECOMPOSER.extend(args.decomposer.split())
    tmp = Path(tempfile.mkdtemp(prefix='grf_latency_'))
    confirm_ms = 1e3 * SegmenterConfig().liftoff_confirm_s
    print(f'liftoff sample -> stance/modes, 2 kHz, real time, 4 processes, kernels: '
          f'{search.SOURCE}; liftoff_confirm_s {confirm_ms:.0f} ms')
    print(f'{"case":7} {"tentative":>9} {"run":>3} {"stances":>7} {"p50 ms":>7} {"p99 ms":>7} '
          f'{"max ms":>7} | {"confirm":>7} {"max":>5} | {"beyond":>6} {"p99":>5} {"max":>5} | '
          f'{"window":>6} {"p99":>5} | {"fit":>5} {"p99":>5} | {"early":>5} | {"late":>5} '
          f'{"p99":>5} | {"seg":>4} {"p99":>5} | {"dec":>4} {"p99":>5} | {"rec":>4} {"p99":>5}')
    cores = []
    for name, (csv, last, confirmation) in trials(tmp, args.cases.split(',')).items():
        for tentative in (True, False) if args.no_tentative else (True,):
            for k in range(args.runs):
                run = tmp / f'{name}_{tentative}_{k}'
                index, lat, window, fit, early, cpu, late, waited = one_run(
                    run, csv, last, tentative, args.py_spy)
                cores.append(cpu)
                conf = np.array([confirmation[i] for i in index])
                beyond = lat - conf
                stream, hops = late(conf)
                p = lambda x, q: np.percentile(x, q)             # noqa: E731
                print(f'{name:7} {str(tentative):>9} {k:>3} {lat.size:>7} {p(lat, 50):>7.1f} '
                      f'{p(lat, 99):>7.1f} {lat.max():>7.1f} | {p(conf, 99):>7.1f} '
                      f'{conf.max():>5.1f} | {p(beyond, 50):>6.1f} {p(beyond, 99):>5.1f} '
                      f'{beyond.max():>5.1f} | {p(window - conf, 50):>6.1f} '
                      f'{p(window - conf, 99):>5.1f} | {p(fit, 50):>5.1f} {p(fit, 99):>5.1f} | '
                      f'{100 * early:>4.0f}% | {p(stream, 50):>5.1f} {p(stream, 99):>5.1f} | '
                      + ' | '.join(f'{p(h, 50):>4.1f} {p(h, 99):>5.1f}' for h in hops),
                      flush=True)
                print('  slowest: ' + '; '.join(
                    f'stance {index[i]} {lat[i]:.1f} ms (confirmation {conf[i]:.1f}, fit '
                    f'{fit[i]:.1f})' for i in np.argsort(lat)[::-1][:3])
                    + f'; the decomposer waited {waited:.1f} ms in all for runner estimates')
                for stacks in sorted(run.glob('*.stacks')):
                    print(f'  {stacks.stem} ({cpu[stacks.stem]:.2f} cores):')
                    print('\n'.join(f'    {x}' for x in hot_frames(stacks)))
    print('cores used while the player plays (1.0 = one core), mean of the runs: ' + ', '.join(
        f'{name} {np.mean([c[name] for c in cores]):.2f}' for name in cores[0]))
    return 0


if __name__ == '__main__':
    sys.exit(main())
