"""A progress bar on a terminal (tqdm on stderr), nothing otherwise.

It shows the share of the input read (or of the second pass fitted) and the stances found and
fitted so far.
"""
from __future__ import annotations

import sys


class Progress:
    """Progress of grf_modal.offline.analysis.analyse_stream: progress(found, fitted, total).

    progress(found, fitted, total) for grf_modal.offline.analysis.analyse_stream;
    stream.fraction() measures the first pass, fitted / total the second (total given once
    known).
    """

    def __init__(self, stream, passes: int = 1, label: str = ''):
        from tqdm import tqdm
        self.stream, self.passes = stream, passes
        self.label = label
        self.bar = tqdm(total=100.0, file=sys.stderr, leave=True,
                        bar_format='{percentage:3.0f}%|{bar}| {desc} [{elapsed}]')

    def __call__(self, found: int, fitted: int, total: int | None) -> None:
        share = fitted / total if total else self.stream.fraction() / self.passes
        self.bar.n = round(100.0 * min(share, 1.0), 1)
        self.bar.set_description_str(f'{self.label}{found} stances found, {fitted} fits',
                                     refresh=False)
        self.bar.refresh() if self.bar.n >= 100.0 else self.bar.update(0)

    def close(self) -> None:
        self.bar.close()


def progress_for(stream, passes: int = 1, label: str = '') -> Progress | None:
    """Return a Progress when stderr is a terminal, else None."""
    return Progress(stream, passes, label) if sys.stderr.isatty() else None
