"""One recording type for every reader: stamps (s) and vertical force (N, z up)."""
from __future__ import annotations

from dataclasses import dataclass
from dataclasses import field
from pathlib import Path

import numpy as np
from numpy.typing import NDArray

from grf_modal.errors import DataError


DEFAULT_NAME = 'dryft_treadmill/dryft_treadmill_run_1000Hz.csv'


def default_recording_path() -> Path:
    """The bundled real treadmill recording: the source tree's data/ (pip -e, CI) or the
    package's share/grf_modal/data (colcon install)."""
    here = Path(__file__).resolve()
    candidates = [here.parents[2] / 'data' / DEFAULT_NAME]
    try:
        from ament_index_python.packages import get_package_share_directory
        candidates.append(Path(get_package_share_directory('grf_modal')) / 'data' / DEFAULT_NAME)
    except Exception:    # ament_index absent or the package not in its index
        pass
    for c in candidates:
        if c.exists():
            return c
    raise DataError(f'bundled recording {DEFAULT_NAME} not found (looked in '
                    f'{", ".join(map(str, candidates))})')


@dataclass(frozen=True)
class Recording:
    """A vertical GRF recording; t strictly increasing (s), fz in N, positive = loading."""

    t: NDArray[np.float64]
    fz: NDArray[np.float64]
    source: str = ''
    fx: NDArray[np.float64] | None = field(default=None, repr=False)
    fy: NDArray[np.float64] | None = field(default=None, repr=False)
    warnings: tuple[str, ...] = ()     # one line each: what the reader skipped, and where

    @property
    def rate_hz(self) -> float:
        """Nominal sample rate: 1 / median sample interval (Hz)."""
        if self.t.size < 2:
            return float('nan')
        return 1.0 / float(np.median(np.diff(self.t)))

    @property
    def duration_s(self) -> float:
        return float(self.t[-1] - self.t[0]) if self.t.size else 0.0


def read_recording(path, **options) -> Recording:
    """Read any supported file by its suffix: .csv, .mot/.sto, .c3d, a bag (.mcap or folder)."""
    path = Path(path)
    if not path.exists():
        raise DataError(f'{path}: no such file or directory')
    try:
        return _read(path, **options)
    except TypeError as exc:
        raise DataError(f'{path}: an option does not apply to this format ({exc})') from None


def _read(path: Path, **options) -> Recording:
    suffix = path.suffix.lower()
    if suffix == '.csv':
        from grf_modal.io.csv_reader import read_csv
        return read_csv(path, **options)
    if suffix in ('.mot', '.sto'):
        from grf_modal.io.opensim import read_mot
        return read_mot(path, **options)
    if suffix == '.c3d':
        from grf_modal.io.c3d_reader import read_c3d
        return read_c3d(path, **options)
    if suffix == '.mcap' or path.is_dir():
        from grf_modal.io.bag_reader import read_wrench_bag
        return read_wrench_bag(path, **options)
    raise DataError(f'{path}: unknown format {suffix!r}; expected .csv, .mot, .sto, .c3d, '
                    '.mcap or a bag directory')
