"""The options of grf-modal's commands that read, segment and fit a recording."""
from __future__ import annotations

import argparse

from grf_modal.errors import GrfModalError
from grf_modal.fit.status import PRIOR_BUDGET_PCT


def reader_options(args) -> dict:
    """Return the reader options given on the command line (--column, --units, --plate, ...)."""
    names = ('column', 'units', 'plate', 'vertical_sign')
    out = {n: getattr(args, n) for n in names if getattr(args, n, None) is not None}
    if getattr(args, 'strict', False):
        out['strict'] = True
    return out


def add_reader_options(p) -> None:
    p.add_argument('--column', help='.csv, .mot/.sto: the vertical force column of one plate '
                   '(fz_belt1, r_ground_force_vy; default: fz_N, or the plates summed)')
    p.add_argument('--units', choices=('N', 'kN'), help='.c3d: force units of the channel')
    p.add_argument('--plate', type=int, help='.c3d: plate index (0-based; default: sum all)')
    p.add_argument('--vertical-sign', type=int, choices=(1, -1),
                   help='.c3d: +1 if loading reads positive, -1 if negative')
    p.add_argument('--strict', action='store_true',
                   help='.csv: refuse a file with a bad row (default: skip it and say so)')


def add_segmenter_options(p) -> None:
    p.add_argument('--touchdown', type=float, help='rise above the baseline that opens a '
                   'contact (N, or body weights with --body-weight; default 60 N)')
    p.add_argument('--liftoff', type=float, help='fall below this ends a contact (N, or body '
                   'weights; default 30 N)')
    p.add_argument('--edge', type=float, help='touchdown and liftoff are the crossings of this '
                   'level above the flight baseline (N, or body weights; default 20 N)')
    p.add_argument('--body-weight', type=float,
                   help='body weight (N): --touchdown and --liftoff are then multiples of it')
    p.add_argument('--foot', type=int, choices=(1, 2),
                   help='every stance is this foot (a plate or belt under one foot, as the '
                   "segmenter node's foot:=); default: feet by alternation")


def segmenter_config(args):
    """Make a SegmenterConfig from the command line (its defaults where no option is given)."""
    from grf_modal.segment import SegmenterConfig
    changes = {k: getattr(args, k) for k in ('touchdown', 'liftoff', 'edge', 'foot')
               if getattr(args, k, None) is not None}
    if getattr(args, 'body_weight', None) is not None:
        if not args.body_weight > 0:
            raise GrfModalError(f'--body-weight must be > 0 (N), got {args.body_weight}')
        changes.update(threshold_unit='BW', body_weight_N=args.body_weight)
        if not {'touchdown', 'liftoff'} <= set(changes):
            raise GrfModalError('--body-weight needs --touchdown and --liftoff in body weights')
        changes.setdefault('edge', SegmenterConfig.edge / args.body_weight)
    return SegmenterConfig(**changes).validate()


def _positive(text: str) -> float:
    """Parse a number > 0 (argparse type)."""
    value = float(text)
    if not value > 0:
        raise argparse.ArgumentTypeError(f'must be > 0, got {text}')
    return value


def _prior_option(p) -> None:
    p.add_argument('--prior', choices=('trial', 'running', 'none'), default='trial',
                   help="repeatable fit: 'trial' refits each stance with a weak prior toward "
                   "its foot's consensus over the trial (default), 'running' as the live "
                   "decomposer does (the last 20 stances of the foot), 'none' the free fit")
    p.add_argument('--prior-budget', type=_positive, default=PRIOR_BUDGET_PCT, metavar='POINTS',
                   help="the most NRMSE (points) the prior may cost a stance against its free "
                   f"fit (default {PRIOR_BUDGET_PCT:g})")
    p.add_argument('--profile', metavar='JSON', help="a runner profile (--save-profile): "
                   "every stance fitted with its foot's saved consensus, in one pass")
    p.add_argument('--save-profile', metavar='JSON', help="with --prior trial: write each "
                   "foot's consensus as a runner profile")
    p.add_argument('--modes', choices=('auto', '3'), default='auto',
                   help="'auto': each stance with or without the overdamped mode, whichever "
                   "has the lower BIC (default); '3': always three modes")
    p.add_argument('--plate-modes-hz', type=_hz_list, default=(), metavar='HZ[,HZ...]',
                   help="the plate's known resonances: runner poles within 5 %% of one are "
                   "flagged instrument")
    p.add_argument('--no-runner', action='store_true',
                   help="skip the runner model (each foot's shared modes)")
    p.add_argument('--remove-instrument', action='store_true',
                   help="with --prior trial: fit each stance again, free, with the part of its "
                   "force its foot's instrument-flagged runner poles hold removed")


def _hz_list(text: str) -> tuple[float, ...]:
    return tuple(_positive(x) for x in text.split(',') if x.strip())


def add_analysis_options(p, *, method: bool = True) -> None:
    """Add the options of every command that segments and fits a recording."""
    if method:
        p.add_argument('--method', choices=('joint', 'stagewise'), default='joint')
    _prior_option(p)
    add_reader_options(p)
    add_segmenter_options(p)
