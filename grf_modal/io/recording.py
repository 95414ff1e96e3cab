"""One recording type for every reader: stamps (s) and vertical force (N, z up).

Whole (Recording) or in blocks of bounded size (RecordingStream).
"""
from __future__ import annotations

from dataclasses import dataclass
from dataclasses import field
from pathlib import Path
from typing import Iterator
from typing import NamedTuple

import numpy as np
from numpy.typing import NDArray

from grf_modal.errors import DataError
from grf_modal.io.formats import format_of


DEFAULT_NAME = 'dryft_treadmill/dryft_treadmill_run_1000Hz.csv'


def default_recording_path() -> Path:
    """Return the path of the bundled real treadmill recording.

    The bundled real treadmill recording: the source tree's data/ (pip -e, CI) or the package's
    share/grf_modal/data (colcon install).
    """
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


class Block(NamedTuple):
    """Consecutive samples: stamps (s), vertical force (N), horizontal forces (N) or None."""

    t: NDArray[np.float64]
    fz: NDArray[np.float64]
    fx: NDArray[np.float64] | None = None
    fy: NDArray[np.float64] | None = None


class RecordingStream:
    """A recording read in blocks, in memory bounded whatever its length.

    Iterate it once for Blocks in time order. warnings (one line each) fill as the reader skips
    something; fraction() is the share of the input read so far (for a progress bar).
    """

    def __init__(self, source: str):
        self.source = source
        self.warnings: list[str] = []
        self.done, self.total = 0, 0          # progress, in the reader's unit (bytes, messages)
        self._blocks: Iterator[Block] = iter(())

    @classmethod
    def of(cls, reader, path, **options) -> RecordingStream:
        """Make the stream of reader(stream, path, **options), a generator of Blocks."""
        stream = cls(str(path))
        stream._blocks = reader(stream, Path(path), **options)
        return stream

    def __iter__(self) -> Iterator[Block]:
        return self._blocks

    def collect(self) -> Recording:
        """All the blocks joined into one Recording."""
        blocks = list(self)
        if not blocks:
            raise DataError(f'{self.source}: no data')
        parts = {name: [getattr(b, name) for b in blocks] for name in Block._fields}
        joined = {k: np.concatenate(v) if v[0] is not None else None for k, v in parts.items()}
        return Recording(source=self.source, warnings=tuple(self.warnings), **joined)

    def fraction(self) -> float:
        return min(1.0, self.done / self.total) if self.total else 0.0


def open_recording(path, **options) -> RecordingStream:
    """Open a RecordingStream of any supported file, by its suffix.

    A RecordingStream of any supported file by its suffix: .csv, .mot/.sto, .c3d, a bag (.mcap
    or folder); DataError for a missing file or an option the format does not take.
    """
    path = Path(path)
    if not path.exists():
        raise DataError(f'{path}: no such file or directory')
    try:
        return RecordingStream.of(_reader(path), path, **options)
    except TypeError as exc:
        raise DataError(f'{path}: an option does not apply to this format ({exc})') from None


def plate_options(path, plate: str) -> dict:
    """Reader options that pick one plate of a multi-plate recording.

    A CSV or .mot/.sto column (fz_belt1, r_ground_force_vy), a C3D plate index (0-based) or a
    bag topic.
    """
    if not plate:
        return {}
    return format_of(path).plate(path, plate)


def read_recording(path, **options) -> Recording:
    """Read the whole of a recording (open_recording's blocks joined)."""
    return open_recording(path, **options).collect()


def _reader(path: Path):
    return format_of(path).blocks()
