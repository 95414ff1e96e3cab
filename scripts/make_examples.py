"""Write the example recordings the README's commands use (data/examples/), made from the
bundled trial's first 10 s: a split-belt treadmill CSV (one belt per foot) and an OpenSim .mot
file. Run again, they are byte for byte the same (test_examples.py checks it).

    python scripts/make_examples.py [OUT_DIR]
"""
from pathlib import Path
import sys

import numpy as np

from grf_modal.io.csv_reader import read_csv
from grf_modal.synthetic import split_belt

ROOT = Path(__file__).resolve().parents[1]
TRIAL = ROOT / 'data' / 'dryft_treadmill' / 'dryft_treadmill_run_1000Hz.csv'
SECONDS = 10.0


def write_examples(out: Path) -> list[Path]:
    rec = read_csv(TRIAL)
    keep = rec.t < SECONDS
    t, fz = rec.t[keep], rec.fz[keep]
    out.mkdir(parents=True, exist_ok=True)
    belts = out / 'split_belt.csv'
    np.savetxt(belts, np.column_stack(split_belt(t, fz)), delimiter=',', fmt='%.6f',
               header='time_s,fz_belt1_N,fz_belt2_N', comments='')
    mot = out / 'trial.mot'
    with mot.open('w') as fh:
        fh.write(f'trial.mot\nversion=1\nnRows={t.size}\nnColumns=2\ninDegrees=no\n'
                 'endheader\ntime\tground_force_vy\n')
        np.savetxt(fh, np.column_stack([t, fz]), delimiter='\t', fmt='%.6f')
    return [belts, mot]


if __name__ == '__main__':
    for path in write_examples(Path(sys.argv[1]) if len(sys.argv) > 1 else
                               ROOT / 'data' / 'examples'):
        print(f'wrote {path}')
