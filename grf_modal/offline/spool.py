"""Objects kept for a second look, in bounded memory.

The first ones as they are, the rest in an append-only temporary file of pickles, read back by
position. A trial's stances (or their fits) wait here for a second pass or a figure; a day-long
recording's spill to disk, where memory holds only their file offsets.
"""
from __future__ import annotations

import pickle
import tempfile

IN_MEMORY = 2048    # objects kept as they are (~2048 stances and free fits: ~15 MB)


class Spool:
    """Append objects, then read them back by index or in order; the file goes with close().

    The first in_memory objects are kept as they are (not copied: pickling each cost a trial's
    second pass ~0.2 ms a stance), the later ones are pickled to the file.
    """

    def __init__(self, in_memory: int = IN_MEMORY):
        self._head: list = []
        self._in_memory = in_memory
        self._file = None
        self._offsets: list[int] = []
        self._end = 0

    def __len__(self) -> int:
        return len(self._head) + len(self._offsets)

    def append(self, obj) -> int:
        """Store obj; its index."""
        if len(self._head) < self._in_memory:
            self._head.append(obj)
            return len(self) - 1
        if self._file is None:
            self._file = tempfile.TemporaryFile(prefix='grf_modal_spool_')
        data = pickle.dumps(obj, protocol=pickle.HIGHEST_PROTOCOL)
        self._file.seek(self._end)
        self._file.write(data)
        self._offsets.append(self._end)
        self._end += len(data)
        return len(self) - 1

    def __getitem__(self, k: int):
        if not 0 <= k < len(self):
            raise IndexError(f'spool index {k} out of range ({len(self)} objects)')
        if k < len(self._head):
            return self._head[k]
        self._file.seek(self._offsets[k - len(self._head)])
        return pickle.load(self._file)

    def __iter__(self):
        for k in range(len(self)):
            yield self[k]

    def close(self) -> None:
        self._head.clear()
        if self._file is not None:
            self._file.close()

    def __enter__(self) -> Spool:
        return self

    def __exit__(self, *_) -> None:
        self.close()
