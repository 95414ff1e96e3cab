"""The recording formats, one table: suffixes, reader and plate choice.

Each format has its suffixes, its reader and how one plate of a multi-plate recording is picked.
open_recording, `grf-modal batch` (which files of a folder it takes) and the player's `plate`
parameter follow from it; a new format is one row here.
"""
from __future__ import annotations

from dataclasses import dataclass
from importlib import import_module
from pathlib import Path

from grf_modal.errors import DataError


@dataclass(frozen=True)
class Format:
    name: str
    suffixes: tuple[str, ...]
    reader: str               # 'module:function' giving a RecordingStream's blocks
    plate_option: str         # the reader option that picks one plate
    plate_help: str
    lister: str = ''          # 'module:function' naming the plates of a file ('' : one)

    def plates(self, path) -> list[str]:
        """Name the plates of a recording, as the plate option takes them (in file order)."""
        if not self.lister:
            return []
        module, function = self.lister.split(':')
        return getattr(import_module(module), function)(Path(path))

    def blocks(self):
        """Return the reader function (imported when first used)."""
        module, function = self.reader.split(':')
        return getattr(import_module(module), function)

    def plate(self, path, plate: str) -> dict:
        """Return the reader options that pick one plate, given as text, of a recording."""
        if self.plate_option != 'plate':
            return {self.plate_option: plate}
        try:
            return {'plate': int(plate)}
        except ValueError:
            raise DataError(f'{path}: a C3D plate is its index (0, 1, ...), got {plate!r}') \
                from None


FORMATS = (
    Format('CSV', ('.csv',), 'grf_modal.io.csv_reader:csv_blocks', 'column',
           'a vertical force column (fz_belt1)', 'grf_modal.io.csv_reader:csv_plates'),
    Format('OpenSim', ('.mot', '.sto'), 'grf_modal.io.opensim:mot_blocks', 'column',
           'a vertical force column (r_ground_force_vy)', 'grf_modal.io.opensim:mot_plates'),
    Format('C3D', ('.c3d',), 'grf_modal.io.c3d_reader:c3d_blocks', 'plate',
           'a plate index (0, 1, ...)', 'grf_modal.io.c3d_reader:c3d_plates'),
    Format('MCAP bag', ('.mcap',), 'grf_modal.io.bag_reader:wrench_blocks', 'topic',
           'a WrenchStamped topic'),
)
SUFFIXES = tuple(s for f in FORMATS for s in f.suffixes)
BAG = FORMATS[-1]             # a directory is a rosbag2 bag


def format_of(path) -> Format:
    """Return the format of the recording at path, by its suffix.

    The format of the recording at path, by its suffix (a directory: a bag); DataError for an
    unknown one, naming the known.
    """
    path = Path(path)
    suffix = path.suffix.lower()
    for f in FORMATS:
        if suffix in f.suffixes:
            return f
    if path.is_dir():
        return BAG
    raise DataError(f'{path}: unknown format {suffix!r}; expected {", ".join(SUFFIXES)} or a '
                    'bag directory')
