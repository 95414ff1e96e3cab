"""Write test/data/two_plates.c3d (run once; committed): two force plates at 1000 Hz analog
(100 Hz points), plate 1 carrying 3 stances of the bundled treadmill excerpt, plate 2 empty,
Fz stored as in most labs (negative = loading, plate z into the floor), in N, with an analog
scale of 0.5 and offset 10 (so the reader must apply both)."""
from pathlib import Path

import c3d
import numpy as np

HERE = Path(__file__).parent


def main():
    d = np.loadtxt(HERE / 'treadmill_3s.csv', delimiter=',', skiprows=1)[:1000]
    fz = d[:, 1]
    n_ch, per = 12, 10
    scale, offset = 0.5, 10
    raw = np.zeros((n_ch, fz.size))
    raw[2] = -fz / scale + offset             # Fz of plate 1, stored raw
    raw[8] = offset                           # Fz of plate 2: empty
    w = c3d.Writer(point_rate=100.0, analog_rate=1000.0)
    frames = [(np.zeros((1, 5)), raw[:, k * per:(k + 1) * per]) for k in range(fz.size // per)]
    w.add_frames(frames)
    w.set_point_labels(['M1'])
    w.set_analog_labels([f'{a}{p}' for p in (1, 2) for a in ('Fx', 'Fy', 'Fz', 'Mx', 'My', 'Mz')])
    w.set_analog_scales(np.full(n_ch, scale))
    w.set_analog_offsets(np.full(n_ch, offset, dtype=int))
    analog = w.get('ANALOG')
    analog.add_str('UNITS', '', 'N ' * n_ch, 2, n_ch)
    fp = w.add_group(7, 'FORCE_PLATFORM', 'force platforms')
    fp.add('USED', '', 2, '<h', 2)
    fp.add('TYPE', '', 2, '<h', 2)
    fp.add_array('CHANNEL', '', np.arange(1, 13, dtype=np.int16).reshape(2, 6))
    with (HERE / 'two_plates.c3d').open('wb') as fh:
        w.write(fh)


if __name__ == '__main__':
    main()
