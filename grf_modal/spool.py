"""Objects kept on disk for a second look: an append-only temporary file of pickles, read back
by position. A long recording's stances (or their fits) wait here for a second pass or a
figure while memory holds only their file offsets."""
from __future__ import annotations

import pickle
import tempfile


class Spool:
    """Append objects, then read them back by index or in order; the file goes with close()."""

    def __init__(self):
        self._file = tempfile.TemporaryFile(prefix='grf_modal_spool_')
        self._offsets: list[int] = []
        self._end = 0

    def __len__(self) -> int:
        return len(self._offsets)

    def append(self, obj) -> int:
        """Store obj; its index."""
        data = pickle.dumps(obj, protocol=pickle.HIGHEST_PROTOCOL)
        self._file.seek(self._end)
        self._file.write(data)
        self._offsets.append(self._end)
        self._end += len(data)
        return len(self._offsets) - 1

    def __getitem__(self, k: int):
        self._file.seek(self._offsets[k])
        return pickle.load(self._file)

    def __iter__(self):
        for k in range(len(self._offsets)):
            yield self[k]

    def close(self) -> None:
        self._file.close()

    def __enter__(self) -> Spool:
        return self

    def __exit__(self, *_) -> None:
        self.close()
