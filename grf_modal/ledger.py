"""The stances a node has published, kept on disk (no rclpy here).

A restarted node that receives a stream's history again then publishes no stance twice.
"""
from __future__ import annotations

from collections import deque
import os
from pathlib import Path


def default_path(node_name: str) -> Path:
    """$ROS_HOME/grf_modal/<node name>.ledger (ROS_HOME defaults to ~/.ros)."""
    home = Path(os.environ.get('ROS_HOME') or Path.home() / '.ros')
    return home / 'grf_modal' / (node_name.strip('/').replace('/', '__') + '.ledger')


class Ledger:
    """Keys (stream id, stance index) seen, the last `keep` of them, kept in a text file.

    One 'stream index' line each, appended and read back at start; path None keeps them in
    memory.
    """

    def __init__(self, path: Path | None, keep: int = 1000):
        self.path = path
        self._keys: deque = deque(maxlen=keep)
        self._set: set = set()
        if path is not None and path.exists():
            for line in path.read_text().splitlines():
                parts = line.split()
                if len(parts) == 2 and all(p.lstrip('-').isdigit() for p in parts):
                    self._remember((int(parts[0]), int(parts[1])))
        if path is not None:
            path.parent.mkdir(parents=True, exist_ok=True)
            path.write_text(''.join(f'{s} {i}\n' for s, i in self._keys))

    def __contains__(self, key) -> bool:
        return key in self._set

    def __len__(self) -> int:
        return len(self._keys)

    def add(self, key: tuple[int, int]) -> None:
        self._remember(key)
        if self.path is not None:
            with self.path.open('a') as fh:
                fh.write(f'{key[0]} {key[1]}\n')

    def _remember(self, key):
        if key in self._set:
            return
        if len(self._keys) == self._keys.maxlen:
            self._set.discard(self._keys[0])
        self._keys.append(key)
        self._set.add(key)
