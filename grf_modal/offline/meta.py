"""A study's metadata, joined to every row of a recording (`batch --meta`, `--meta-from-name`).

A metadata CSV has a ``file`` column, matched to a recording's path as given, its resolved
path, its name or its name without the suffix, and any other columns (subject, speed, slope,
condition, body mass, ...); a ``plates`` column gives that file's --plates. A name pattern
such as ``{subject}_v{speed}_slope{slope}_r{repeat}`` parses the columns from the recording's
name (without its suffix), the whole name matched. A column whose every value is a number is
a float column, else text.
"""
from __future__ import annotations

import csv
from dataclasses import dataclass
from dataclasses import field
from pathlib import Path
import re

from grf_modal.errors import GrfModalError

FILE = 'file'
PLATES = 'plates'              # a metadata column: the file's --plates spec
FIELD = re.compile(r'\{([A-Za-z_]\w*)\}')


@dataclass(frozen=True)
class Meta:
    """The metadata of a study: the columns joined, each file's values, a name pattern."""

    columns: tuple[str, ...] = ()
    rows: dict = field(default_factory=dict)          # the file column's value -> its values
    pattern: re.Pattern | None = None

    def raw(self, path) -> dict | None:
        """Give a recording's values as text (None: the study has none for it).

        The CSV's row (by path, resolved path, name or stem) over the values parsed from its
        name.
        """
        p = Path(path)
        values = {}
        if self.pattern is not None:
            m = self.pattern.fullmatch(p.stem if p.suffix else p.name)
            if m:
                values.update(m.groupdict())
        for key in (str(path), str(p.resolve()), p.name, p.stem):
            if key in self.rows:
                values.update(self.rows[key])
                break
        return values or None

    def join(self, paths) -> tuple[dict, dict[str, str]]:
        """Give each path's typed values (None: none) and each column's kind.

        A column is 'float64' where every value (of the CSV and of paths) is a number or
        empty, else 'string'.
        """
        raw = {p: self.raw(p) for p in paths}
        every = [r for r in raw.values() if r] + list(self.rows.values())
        kinds = {c: 'float64' if all(_number(r.get(c, '')) for r in every) else 'string'
                 for c in self.columns}
        typed = {p: {c: _value(r.get(c, ''), kinds[c]) for c in self.columns} if r else None
                 for p, r in raw.items()}
        return typed, kinds

    def unmatched(self, paths) -> list[str]:
        """Name the metadata's files that none of paths is."""
        taken = set()
        for path in paths:
            p = Path(path)
            taken.update((str(path), str(p.resolve()), p.name, p.stem))
        return [k for k in self.rows if k not in taken]


def _number(text) -> bool:
    if text in ('', None):
        return True
    try:
        float(text)
    except (TypeError, ValueError):
        return False
    return True


def _value(text, kind: str):
    if kind == 'float64':
        return float(text) if text not in ('', None) else float('nan')
    return str(text) if text is not None else ''


def read(csv_path=None, name_pattern: str = '', reserved=()) -> Meta:
    """Read a study's metadata: a CSV (csv_path) and/or a name pattern.

    GrfModalError (before anything is fitted) for a CSV without a file column, a pattern
    without a {field}, or a column that is also a column of the rows or the summary
    (reserved).
    """
    rows, columns = {}, []
    if csv_path:
        path = Path(csv_path)
        try:
            with path.open(newline='') as fh:
                reader = csv.DictReader(fh)
                names = [n.strip() for n in reader.fieldnames or []]
                if FILE not in names:
                    raise GrfModalError(f'{path}: the metadata has no {FILE!r} column '
                                        f'(columns: {", ".join(names) or "none"})')
                for raw in reader:
                    r = {k.strip(): (v or '').strip() for k, v in raw.items() if k}
                    rows[r.pop(FILE)] = r
        except OSError as exc:
            raise GrfModalError(f'{path}: {exc.strerror or exc}') from None
        columns = [n for n in names if n != FILE]
    pattern = None
    if name_pattern:
        fields = FIELD.findall(name_pattern)
        if not fields:
            raise GrfModalError(f'--meta-from-name {name_pattern!r} names no {{field}}')
        parts = FIELD.split(name_pattern)
        regex = ''.join(f'(?P<{p}>.+?)' if i % 2 else re.escape(p) for i, p in enumerate(parts))
        try:
            pattern = re.compile(regex)
        except re.error as exc:
            raise GrfModalError(f'--meta-from-name {name_pattern!r}: {exc}') from None
        columns = [*fields, *(c for c in columns if c not in fields)]
    clash = sorted(set(columns) & set(reserved))
    if clash:
        raise GrfModalError(f'metadata columns {", ".join(clash)} are also columns of the '
                            'results: rename them')
    return Meta(tuple(columns), rows, pattern)
