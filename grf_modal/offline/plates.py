"""Which plates of a recording are analysed, and the foot each carries (`batch --plates`).

A spec is 'auto' (every vertical force column or plate of the file, each its own pipeline; a
file with one is analysed as it is), 'sum' (the plates summed into one force) or the plates
named, each with the foot it carries: 'fz_belt1_N:1,fz_belt2_N:2' (a name without ':N' takes
its feet by alternation). Under 'auto' a plate named belt1 or belt2 (fz_belt1_N, ...) carries
that foot, as a split-belt treadmill's belts do; any other plate takes both by alternation.
Each Plate's analysis is `grf-modal fit --column NAME [--foot N]` of the file.
"""
from __future__ import annotations

from dataclasses import dataclass
import re

from grf_modal.errors import DataError
from grf_modal.errors import GrfModalError
from grf_modal.io.formats import format_of
from grf_modal.io.recording import plate_options

SPECS = ('auto', 'sum')
BELT = re.compile(r'belt[_ ]?([12])(?!\d)', re.I)


@dataclass(frozen=True)
class Plate:
    """One pipeline of a file.

    Its label in the rows ('' for a file's only force), the reader options that give its
    force and the foot it carries (0: by alternation).
    """

    name: str
    reader: dict
    foot: int = 0


def parse(spec: str) -> list[tuple[str, int]] | str:
    """Check a --plates spec: 'auto', 'sum', or the (name, foot) pairs it names.

    GrfModalError for a malformed one (a foot other than 1 or 2, an empty name).
    """
    spec = (spec or 'auto').strip()
    if spec in SPECS:
        return spec
    out = []
    for item in spec.split(','):
        name, _, foot = item.strip().partition(':')
        if not name or foot not in ('', '1', '2'):
            raise GrfModalError(f"--plates: {item.strip()!r} is not NAME or NAME:1 or NAME:2 "
                                "(or give 'auto' or 'sum')")
        out.append((name, int(foot or 0)))
    return out


def plan(path, spec: str = 'auto', reader: dict | None = None) -> list[Plate]:
    """Give the pipelines of the file at path under spec (DataError: a named plate it lacks).

    reader: the batch's other reader options, kept in each plate's.
    """
    reader = dict(reader or {})
    parsed = parse(spec)
    fmt = format_of(path)
    if parsed == 'auto' and fmt.plate_option in reader:
        parsed = [(str(reader.pop(fmt.plate_option)), 0)]     # one plate given: as fit does
    names = fmt.plates(path)
    if parsed == 'auto':
        if len(names) <= 1:
            return [Plate('', {**reader, **(plate_options(path, names[0]) if names else {})})]
        return [Plate(n, {**reader, **plate_options(path, n)}, _belt(n)) for n in names]
    if parsed == 'sum':
        if fmt.name == 'CSV' and len(names) > 1:          # the others sum their plates
            return [Plate('sum', {**reader, 'column': '+'.join(names)})]
        return [Plate('sum' if len(names) > 1 else '', reader)]
    for name, _ in parsed:
        if names and name not in names and f'{name}_N' not in names:
            raise DataError(f'{path}: no plate {name!r} (plates: {", ".join(names)})')
    return [Plate(name, {**reader, **plate_options(path, name)}, foot) for name, foot in parsed]


def _belt(name: str) -> int:
    m = BELT.search(name)
    return int(m.group(1)) if m else 0
