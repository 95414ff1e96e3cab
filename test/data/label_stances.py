"""Write dryft_labels.csv: stance boundaries of the bundled treadmill file, labelled by a method
independent of the segmenter's code (run once; the labels are committed, spot-checked on plots).

For each contact (force above 300 N, far above the flight noise of ~12 N SD; dips below 300 N of
less than 50 ms bridged):
- the local baseline is the median of the flight samples from 50 ms after the previous contact
  fell below 300 N to 30 ms before this one rose above it (the next flight, for the liftoff
  edge: this keeps the post-contact shelf of 20-50 N out of it)
  -- a robust statistic, not the segmenter's running mean;
- the contact definition is the project's physical one, computed offline with knowledge of both
  neighbouring flights (which an online segmenter lacks): touchdown is the last sample before
  the rise at or below baseline + 10 N; liftoff the first sample after the fall at or below the
  next flight's baseline + 10 N after which the force stays below baseline + 30 N for 10 ms.
Contacts that touch the ends of the file are labelled partial (1 = start, 2 = end).

Each label also carries its own uncertainty: the range of each edge when its baseline moves by
+-BASELINE_SE_N (about the standard error of a flight median: ~11 N of flight noise over ~75
samples, ~1.6 N, rounded up). Where a toe-off shelf or flight ringing hovers near the 10/30 N
levels, that range is wider than 2 samples: there the edge is not defined to 2 samples by the
data, whatever the method.
"""
from pathlib import Path

import numpy as np

HERE = Path(__file__).parent
DATA = HERE.parents[1] / 'data' / 'dryft_treadmill' / 'dryft_treadmill_run_1000Hz.csv'
BASELINE_SE_N = 2.0
SHIFTS = np.linspace(-BASELINE_SE_N, BASELINE_SE_N, 9)


def touchdown(f, start, base):
    """Last sample before start at or below base + 10 N."""
    i = start
    while i > 0 and f[i] - base > 10.0:
        i -= 1
    return i


def liftoff(f, start, base):
    """First sample after start at or below base + 10 N, followed by 10 samples below
    base + 30 N."""
    for i in range(start, len(f) - 11):
        if f[i] - base <= 10.0 and np.all(f[i + 1:i + 11] - base < 30.0):
            return i
    return len(f) - 1


def main():
    d = np.loadtxt(DATA, delimiter=',', skiprows=1)
    f = d[:, 1]
    on = f > 300
    for i in np.flatnonzero(on[:-1] & ~on[1:]) + 1:  # a dip below 300 N for < 50 ms is no flight
        nxt = np.flatnonzero(on[i:i + 50])
        if nxt.size:
            on[i:i + nxt[0]] = True
    ups = np.flatnonzero(~on[:-1] & on[1:]) + 1
    downs = np.flatnonzero(on[:-1] & ~on[1:]) + 1
    rows = []
    for u in ups:
        dn = downs[downs > u]
        if u < 100 and f[0] > 50:           # the file starts inside this contact
            rows.append((0, int(dn[0]) + 40, 1, 0, 0, 0, 0))
            continue
        if not dn.size:
            rows.append((int(u) - 30, len(f) - 1, 2, 0, 0, 0, 0))
            break
        dn = int(dn[0])
        prev_dn = downs[downs < u]
        next_u = ups[ups > dn]
        pre = f[(int(prev_dn[-1]) + 50 if prev_dn.size else max(0, u - 100)):u - 30]
        post = f[dn + 50:(int(next_u[0]) - 30 if next_u.size else dn + 100)]
        b0, b1 = np.median(pre), np.median(post)
        tds = [touchdown(f, u, b0 + x) for x in SHIFTS]
        los = [liftoff(f, dn, b1 + x) for x in SHIFTS]
        rows.append((touchdown(f, u, b0), liftoff(f, dn, b1), 0, min(tds), max(tds), min(los),
                     max(los)))
    out = HERE / 'dryft_labels.csv'
    with out.open('w') as fh:
        fh.write('touchdown_index,liftoff_index,partial,touchdown_min,touchdown_max,'
                 'liftoff_min,liftoff_max\n')
        for r in rows:
            fh.write(','.join(map(str, r)) + '\n')
    print(f'{out}: {len(rows)} contacts')


if __name__ == '__main__':
    main()
