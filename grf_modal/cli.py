"""grf-modal: the offline command-line tool (no ROS needed).

  grf-modal fit PATH [--json] [--method joint|stagewise] [--workers N]
  grf-modal segment PATH [--json]
  grf-modal identify PATH [--json] [--workers N]
  grf-modal batch INPUTS... --out DIR [--workers N] [--scheduler ADDRESS] [--resume]
                  [--plates auto|sum|NAME[:FOOT],...] [--meta CSV] [--meta-from-name PATTERN]
  grf-modal study-report DIR --x COLUMN [--by COLUMN] [--out DIR]
  grf-modal modal MODEL [--json]
  grf-modal simulate MODEL --out FILE.csv [--rate HZ]
  grf-modal models
  grf-modal bag-info BAG | bag-repair BAG
  grf-modal report PATH [--out DIR] [--workers N]
  grf-modal lpm-compare PATH --model NAME [--body-mass KG]

fit, segment and report take the segmenter's thresholds: --touchdown, --liftoff (N, or body
weights with --body-weight N). fit, identify, report and batch fit on all cores unless
--workers N says otherwise (the results do not depend on it). Bad input ends with a one-line
error and exit code 2.
"""
from __future__ import annotations

import argparse
import json
import math
import os
import sys

import numpy as np

from grf_modal.cli_options import add_analysis_options
from grf_modal.cli_options import add_reader_options
from grf_modal.cli_options import add_segmenter_options
from grf_modal.cli_options import reader_options
from grf_modal.cli_options import segmenter_config
from grf_modal.errors import GrfModalError
from grf_modal.offline import interrupt
from grf_modal.offline.interrupt import DeferredInterrupt

EXIT_BAD_INPUT = 2
EXIT_INTERRUPTED = 130           # 128 + SIGINT, as a shell reports it


def _finite(v):
    return v if not (isinstance(v, float) and not math.isfinite(v)) else None


def open_input(args):
    """Open the recording named on the command line, as a stream of blocks."""
    from grf_modal.io.recording import open_recording
    return open_recording(args.path, **reader_options(args))


def print_warnings(stream) -> None:
    """Print the reader's warnings, one a line on stderr (known once the stream is read)."""
    for warning in stream.warnings:
        print(f'warning: {warning}', file=sys.stderr)


class Output:
    """Write rows to stdout as they come, as JSON or as a table.

    Rows to stdout as they come: a JSON object (head, rows, then the tail) or a table. close()
    ends the JSON validly after an error or Ctrl-C too, saying which in the tail.
    """

    def __init__(self, as_json: bool, head: dict, columns):
        from grf_modal.io.results import JsonRows
        self.json = JsonRows(sys.stdout, head) if as_json else None
        self.columns = columns
        if not as_json:
            print(' '.join(f'{h:>{len(fmt.format(0))}}' for h, _, fmt in columns))

    def write(self, row: dict) -> None:
        if self.json is not None:
            self.json.write(row)
            return
        print(' '.join(fmt.format(row.get(key, float('nan'))) for _, key, fmt in self.columns))

    def close(self, **tail) -> None:
        if self.json is not None:
            self.json.close(**tail)
            sys.stdout.write('\n')
        sys.stdout.flush()


def stream_rows(rows, output_for, *, empty_error=None, keep=None, tail=None):
    """Write each accepted row through one output, ending it on Ctrl-C or an error.

    Write each row of rows through output_for() (made at the first row that keep(row) accepts:
    rows before it wait, so a run with none writes nothing and raises empty_error()). Ctrl-C is
    taken between stances; on it or an error the output is closed validly, saying so, and the
    exception re-raised; at the end the output closes with tail()'s items.
    """
    from grf_modal.io.results import ended_by
    out, waiting = None, []

    def opened():
        nonlocal out
        out = output_for()
        for w in waiting:
            out.write(w)
        waiting.clear()

    try:
        with DeferredInterrupt():
            for row in rows:
                if out is None and (keep is None or keep(row)):
                    opened()
                if out is None:
                    waiting.append(row)
                else:
                    out.write(row)
                interrupt.check()
    except BaseException as exc:
        if out is not None:
            out.close(**ended_by(exc))
        raise
    if out is None:
        if empty_error is not None:
            raise empty_error()
        opened()
    out.close(**(tail() if tail is not None else {}))


def write_rows(stream, bar, rows, output_for, **options) -> None:
    """Run stream_rows, then close the progress bar and print the warnings, whatever happened."""
    try:
        stream_rows(rows, output_for, **options)
    finally:
        if bar:
            bar.close()
        print_warnings(stream)


def no_stance(args) -> GrfModalError:
    return GrfModalError(f'{args.path}: no complete stance found')


def workers(n: int) -> int:
    """--workers checked: processes for fitting, 0 = one per core (resolved where they start)."""
    if n < 0:
        raise GrfModalError(f'--workers must be >= 0, got {n}')
    return n


def analysis(args, **options):
    """(stream, progress bar, StanceFits) of the recording named on the command line."""
    from grf_modal.offline.analysis import analyse_stream
    from grf_modal.offline.progress import progress_for
    from grf_modal.fit.profile import load_profile
    from grf_modal.fit.profile import save_profile
    from grf_modal.offline.runners import TrialRunner
    if args.save_profile and (args.prior != 'trial' or args.profile):
        raise GrfModalError('--save-profile needs --prior trial (and no --profile)')
    profile = load_profile(args.profile, args.prior_budget) if args.profile else None
    stream = open_input(args)
    bar = progress_for(stream, passes=2 if args.prior == 'trial' and not profile else 1)
    on_priors = (lambda priors: save_profile(args.save_profile, priors, args.path)) \
        if args.save_profile else None
    _check_remove_instrument(args, profile)
    runner = None if args.no_runner else TrialRunner(
        plate_modes_hz=args.plate_modes_hz, one_foot=args.foot is not None,
        remove_instrument=args.remove_instrument)
    results = analyse_stream(stream, config=segmenter_config(args),
                             workers=workers(args.workers), prior=args.prior, modes=args.modes,
                             prior_budget_pct=args.prior_budget, progress=bar,
                             profile=profile, on_priors=on_priors, runner=runner, **options)
    return stream, bar, results, runner


SEGMENT_COLUMNS = [('index', 'index', '{:>5}'), ('foot', 'foot', '{:>4}'),
                   ('touchdown_s', 'touchdown_s', '{:>11.4f}'),
                   ('liftoff_s', 'liftoff_s', '{:>10.4f}'),
                   ('contact_s', 'contact_s', '{:>9.4f}'), ('samples', 'samples', '{:>7}'),
                   ('peak_N', 'peak_N', '{:>8.1f}'), ('offset_N', 'offset_N', '{:>8.1f}'),
                   ('noise_N', 'flight_noise_N', '{:>7.1f}'), (' flags', 'flags_text', ' {:<5}')]
FIT_COLUMNS = [('index', 'index', '{:>5}'), ('foot', 'foot', '{:>4}'),
               ('touchdown_s', 'touchdown_s', '{:>11.3f}'),
               ('contact_ms', 'contact_ms', '{:>10.1f}'),
               ('impact_N', 'impact_peak_N', '{:>8.0f}'),
               ('active_N', 'active_peak_N', '{:>8.0f}'),
               ('fn1_hz', 'fn1_hz', '{:>6.2f}'), ('fn2_hz', 'fn2_hz', '{:>6.1f}'),
               ('zeta2', 'zeta2', '{:>5.2f}'), ('modes', 'modes_used', '{:>5}'),
               ('nrmse_pct', 'nrmse_pct', '{:>9.2f}'), ('fit_ms', 'fit_ms', '{:>6.1f}'),
               ('status', 'status', '{:>13}')]


def cmd_segment(args) -> int:
    from grf_modal.offline.analysis import stances_of
    from grf_modal.offline.progress import progress_for
    from grf_modal.segment import flag_names
    from grf_modal.segment import StanceSegmenter
    stream = open_input(args)
    seg = StanceSegmenter(segmenter_config(args))
    bar = progress_for(stream)

    def rows():
        for k, s in enumerate(stances_of(stream, seg), start=1):
            if bar:
                bar(k, 0, None)
            flags = ','.join(flag_names(s.flags))
            yield {'index': s.index, 'foot': s.foot, 'touchdown_s': s.touchdown_s,
                   'liftoff_s': s.liftoff_s, 'contact_s': s.contact_s,
                   'samples': int(s.t.size), 'peak_N': float(s.fz.max()),
                   'offset_N': s.offset_N, 'flight_noise_N': s.flight_noise_N,
                   'complete': s.complete, 'flags': flags}

    class SegmentOutput(Output):
        def write(self, row):
            super().write(row if self.json else {**row, 'flags_text': row['flags'] or '-'})

        def close(self, **tail):
            if self.json is not None:
                tail = {'counters': dict(sorted(seg.counters.items())), **tail}
            elif not tail:
                counts = sorted(seg.counters.items())
                print('counters: ' + ', '.join(f'{k}={v:g}' for k, v in counts))
            super().close(**tail)

    write_rows(stream, bar, rows(), lambda: SegmentOutput(args.json, {'source': str(args.path)},
                                                          SEGMENT_COLUMNS))
    return 0


def cmd_fit(args) -> int:
    stream, bar, results, runner = analysis(args, method=args.method)
    # A table to read; the 12 raw parameters are in --json (and the report's stances.csv).
    head = {'source': str(args.path), 'method': args.method, 'prior': args.prior}

    def rows():
        for r in results:
            row = r.row()
            contact_ms = 1e3 * (row['liftoff_s'] - row['touchdown_s'])
            yield row if args.json else {**row, 'contact_ms': contact_ms}

    write_rows(stream, bar, rows(), lambda: Output(args.json, head, FIT_COLUMNS),
               empty_error=lambda: no_stance(args), keep=lambda row: row['status'] != 'partial',
               tail=lambda: runner.tail() if runner is not None else {})
    if not args.json and runner is not None:
        print('\n' + '\n'.join(runner.lines()))
    return 0


IDENTIFY_COLUMNS = [('index', 'index', '{:>5}'), ('foot', 'foot', '{:>4}'),
                    ('modes', 'modes_used', '{:>5}'), ('model', 'id_model', '{:>12}'),
                    ('m1/m2', 'id_mass_ratio', '{:>6.2f}'),
                    ('+-', 'id_se_mass_ratio', '{:>5.2f}'),
                    ('k_leg/BM', 'id_k_leg_per_kg', '{:>9.0f}'),
                    ('+-', 'id_se_k_leg_per_kg', '{:>5.0f}'),
                    ('k_ground/BM', 'id_k_ground_per_kg', '{:>11.0f}'),
                    ('+-', 'id_se_k_ground_per_kg', '{:>5.0f}'),
                    ('zeta_gnd', 'id_zeta_ground', '{:>8.3f}'),
                    ('k_series/BM', 'id_k_series_per_kg', '{:>11.0f}'),
                    ('mass_kg', 'id_body_mass_kg', '{:>7.1f}'),
                    ('nrmse_pct', 'id_nrmse_pct', '{:>9.2f}'), ('id_ms', 'id_ms', '{:>6.2f}'),
                    (' not identifiable because', 'id_reason', ' {}')]


def cmd_identify(args) -> int:
    import time
    from grf_modal.model.identification import identify
    from grf_modal.model.identification import NotIdentifiable
    from grf_modal.model.modal_model import nrmse_pct
    stream, bar, results, _ = analysis(args)

    def rows():
        for r in results:
            if r.fit is None:
                continue
            row = {k: v for k, v in r.row().items() if k in (
                'index', 'foot', 'touchdown_s', 'liftoff_s', 'modes_used', 'nrmse_pct',
                'status') or k.startswith('id_')}
            start = time.perf_counter()
            try:        # the identified model's own GRF against the measured samples
                model = identify(r.fit.params, r.fit.modes_used) if r.fit.ok else None
                row['id_nrmse_pct'] = nrmse_pct(r.stance.fz, model.grf(
                    r.stance.t - r.stance.t[0])) if model else float('nan')
            except NotIdentifiable:
                row['id_nrmse_pct'] = float('nan')
            row['id_ms'] = 1e3 * (time.perf_counter() - start)
            row['touchdown_state'] = list(model.y0) if r.fit.ok and row['id_model'] else None
            yield row

    write_rows(stream, bar, rows(), lambda: Output(args.json, {'source': str(args.path)},
                                                   IDENTIFY_COLUMNS),
               empty_error=lambda: no_stance(args))
    return 0


def cmd_batch(args) -> int:
    import time
    from grf_modal.offline.batch import DIED
    from grf_modal.offline.batch import MISSING_FILE
    from grf_modal.offline.batch import run_batch
    from grf_modal.offline.batch import STATUS_FILE_ERROR
    _check_remove_instrument(args)
    n_workers = workers(args.workers)
    from grf_modal.offline import meta
    from grf_modal.offline.batch import RESERVED
    options = {'reader': reader_options(args), 'config': segmenter_config(args),
               'method': args.method, 'prior': args.prior, 'modes': args.modes,
               'plate_modes_hz': args.plate_modes_hz, 'runner': not args.no_runner,
               'remove_instrument': args.remove_instrument, 'plates': args.plates}
    study = meta.read(args.meta, args.meta_from_name, reserved=RESERVED)
    bar, start, new = None, time.perf_counter(), []

    def progress(summary, n_done, n_total):
        nonlocal bar
        if summary is not None:
            new.append(summary)
        if not sys.stderr.isatty():
            return
        if bar is None:
            from tqdm import tqdm
            bar = tqdm(total=n_total, unit='file', file=sys.stderr)
        if summary is not None:
            bar.set_postfix_str(f'{sum(s["stances"] for s in new)} stances', refresh=False)
            bar.update(1)
    try:
        rows = run_batch(args.inputs, args.out, options=options, workers=n_workers,
                         scheduler=args.scheduler or '', resume=args.resume, progress=progress,
                         meta=study)
    finally:
        if bar is not None:
            bar.close()
    elapsed = time.perf_counter() - start
    for r in rows:
        if r['status'] not in ('ok', 'no_stance', MISSING_FILE):
            print(f'{r["status"]}: {r["error"]}', file=sys.stderr)
    failed = sum(r['status'] in (STATUS_FILE_ERROR, DIED) for r in rows)
    stances = sum(r['stances'] for r in new)
    print(f'{args.out}: {len(new)} recordings analysed now ({len(rows) - len(new)} in it '
          f'already or duplicates), {stances} stances, {failed} failed; {elapsed:.1f} s '
          f'({60 * stances / max(elapsed, 1e-9):.0f} stances/min); '
          f'read with pandas.read_parquet("{args.out}/stances")')
    return 0


def cmd_study_report(args) -> int:
    from grf_modal.offline.study_report import study_report
    bar = None

    def progress(done, total):
        nonlocal bar
        if bar is None and sys.stderr.isatty():
            from tqdm import tqdm
            bar = tqdm(total=total, unit='figure', file=sys.stderr)
        if bar is not None:
            bar.update(1)
    try:
        written = study_report(args.study, args.x, args.by or '', args.out, progress)
    finally:
        if bar is not None:
            bar.close()
    print(f'{len(written) - 1} figures and {written[-1]} in {written[-1].parent}')
    return 0


def cmd_modal(args) -> int:
    from grf_modal.lpm import get_model
    from grf_modal.lpm import linear_network
    net = linear_network(get_model(args.model))
    if net is None:
        raise GrfModalError(f'model {args.model!r} is nonlinear: no modal analysis')
    ana = net.analysis()
    modes = net.modes()
    out = []
    for mode in modes:
        out.append({'kind': mode.kind, 'eigenvalue_re': mode.a, 'eigenvalue_im': mode.omega,
                    'fn_hz': mode.fn_hz, 'fd_hz': mode.fd_hz, 'zeta': mode.zeta,
                    'G_N': mode.G, 'phi_rad': mode.phi, 'E_N': mode.E})
    if args.json:
        json.dump({'model': args.model, 'eigenvalues': [[float(e.real), float(e.imag)]
                                                        for e in ana.eigenvalues],
                   'modes': out}, sys.stdout, indent=1)
        sys.stdout.write('\n')
        return 0
    print(f'{"mode":>4} {"kind":>11} {"Re(alpha)":>11} {"Im(alpha)":>10} {"fn_Hz":>9} '
          f'{"zeta":>7} {"G_N":>10} {"phi_rad":>8} {"E_N":>9}')
    for i, m in enumerate(out, start=1):
        print(f'{i:>4} {m["kind"]:>11} {m["eigenvalue_re"]:>11.2f} {m["eigenvalue_im"]:>10.2f} '
              f'{m["fn_hz"]:>9.2f} {m["zeta"]:>7.4f} {m["G_N"]:>10.2f} {m["phi_rad"]:>8.4f} '
              f'{m["E_N"]:>9.2f}')
    return 0


def cmd_simulate(args) -> int:
    from grf_modal.io.csv_reader import write_csv
    from grf_modal.lpm import get_model
    if not args.rate > 0:
        raise GrfModalError(f'--rate must be > 0, got {args.rate}')
    t, f = get_model(args.model).stance(args.rate)
    # one flight phase either side, so the file reads as a recording with one full stance
    pad = int(round(0.1 * args.rate))
    tt = np.arange(t.size + 2 * pad) / args.rate
    ff = np.concatenate([np.zeros(pad), f, np.zeros(pad)])
    write_csv(args.out, tt, ff)
    print(f'{args.out}: {args.model}, {t.size} stance samples at {args.rate:g} Hz, '
          f'contact {t[-1]:.4f} s, peak {np.max(f):.1f} N')
    return 0


def cmd_models(_args) -> int:
    from grf_modal.lpm import IMPLAUSIBLE
    from grf_modal.lpm import linear_network
    from grf_modal.lpm import MODELS
    for name in sorted(MODELS):
        kind = 'linear' if linear_network(MODELS[name]()) is not None else 'nonlinear'
        note = f'  WARNING: {IMPLAUSIBLE[name]}' if name in IMPLAUSIBLE else ''
        print(f'{name:16} {kind}{note}')
    return 0


def cmd_bag_info(args) -> int:
    from collections import Counter
    from grf_modal.io.bag_reader import RawBag
    counts, types, first, last = Counter(), {}, None, None
    bag = RawBag(args.bag)
    for topic, msgtype, stamp, _ in bag:        # one message at a time: any length of bag
        counts[topic] += 1
        types[topic] = msgtype
        first = stamp if first is None else first
        last = stamp
    for text in bag.warnings:
        print(f'warning: {text}', file=sys.stderr)
    print(f'{args.bag}: {sum(counts.values())} messages, '
          f'{((last or 0) - (first or 0)) * 1e-9:.3f} s')
    for topic in sorted(counts):
        print(f'  {topic:28} {types[topic]:36} {counts[topic]:>8}')
    return 0


def cmd_bag_repair(args) -> int:
    from grf_modal.io.bag_repair import repair_bag
    rep = repair_bag(args.bag)
    state = 'was truncated' if rep.truncated else 'was intact'
    print(f'{args.bag}: {state}; rewrote {rep.files} file(s) with {rep.messages} messages')
    for topic, n in sorted(rep.per_topic.items()):
        print(f'  {topic:28} {n:>8}')
    return 0


def _check_remove_instrument(args, profile=None) -> None:
    if args.remove_instrument and (args.prior != 'trial' or getattr(args, 'no_runner', False)
                                   or profile):
        raise GrfModalError('--remove-instrument needs --prior trial and the runner model')


def cmd_report(args) -> int:
    from grf_modal.offline.report import write_report
    _check_remove_instrument(args)
    paths = write_report(args.path, args.out, workers=workers(args.workers), stance=args.stance,
                         method=args.method, options=reader_options(args),
                         config=segmenter_config(args), prior=args.prior, modes=args.modes,
                         prior_budget_pct=args.prior_budget, plate_modes_hz=args.plate_modes_hz,
                         remove_instrument=args.remove_instrument)
    for p in paths:
        print(p)
    return 0


def cmd_lpm_compare(args) -> int:
    from grf_modal.offline.report import lpm_compare
    rows = lpm_compare(args.path, args.model, body_mass_kg=args.body_mass)
    print(f'{"index":>5} {"touchdown_s":>11} {"lpm_nrmse_pct":>14} {"modal_nrmse_pct":>16}')
    for r in rows:
        print(f'{r["index"]:>5} {r["touchdown_s"]:>11.3f} {r["lpm_nrmse_pct"]:>14.2f} '
              f'{r["modal_nrmse_pct"]:>16.2f}')
    lpm = np.median([r['lpm_nrmse_pct'] for r in rows])
    modal = np.median([r['modal_nrmse_pct'] for r in rows])
    print(f'median NRMSE: {args.model} {lpm:.2f} %, modal model {modal:.2f} %')
    return 0


def _add_study_parsers(sub) -> None:
    """Add batch and study-report to the subcommands."""
    bat = sub.add_parser('batch', help='many recordings to one Parquet dataset, on all cores '
                         'or a Dask cluster')
    bat.add_argument('inputs', nargs='+', help='files, directories, globs or bags')
    bat.add_argument('--out', required=True, help='output directory (the Parquet dataset is '
                     'DIR/stances, the per-recording summary DIR/files.csv)')
    bat.add_argument('--workers', type=int, default=0, help='processes (0 = all cores)')
    bat.add_argument('--scheduler', help='address of a running Dask scheduler '
                     '(tcp://host:8786): the recordings run on its workers instead')
    bat.add_argument('--resume', action='store_true',
                     help='skip recordings whose content is already in DIR')
    bat.add_argument('--plates', default='auto', metavar='auto|sum|NAME[:FOOT],...',
                     help="auto (default): one pipeline per vertical column or plate of a "
                     "file (a belt1/belt2 carries foot 1/2), sum: the plates summed, or the "
                     "plates named with their feet (fz_belt1_N:1,fz_belt2_N:2)")
    bat.add_argument('--meta', metavar='CSV', help="the study's metadata: a 'file' column "
                     "(a recording's path, name or stem) and any others, joined to its rows")
    bat.add_argument('--meta-from-name', metavar='PATTERN', default='',
                     help="metadata parsed from each recording's name, e.g. "
                     "'{subject}_v{speed}_slope{slope}_r{repeat}'")
    add_analysis_options(bat)
    bat.set_defaults(func=cmd_batch)
    rep = sub.add_parser('study-report', help="a batch's study table against a covariate: a "
                         'figure per feature and runner pole, the table as Markdown')
    rep.add_argument('study', help='the batch output directory (its summary.parquet)')
    rep.add_argument('--x', required=True, help='the covariate: a numeric metadata column')
    rep.add_argument('--by', help='a metadata column: one line per group')
    rep.add_argument('--out', help='output directory (default STUDY/report)')
    rep.set_defaults(func=cmd_study_report)


def build_parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(prog='grf-modal', description=__doc__.splitlines()[0])
    sub = p.add_subparsers(dest='command', required=True)
    fit = sub.add_parser('fit', help='segment a recording and fit every stance')
    fit.add_argument('path')
    fit.add_argument('--json', action='store_true')
    fit.add_argument('--workers', type=int, default=0,
                     help='processes for fitting (0 = all cores)')
    add_analysis_options(fit)
    fit.set_defaults(func=cmd_fit)
    seg = sub.add_parser('segment', help='find the stances of a recording (no fitting)')
    seg.add_argument('path')
    seg.add_argument('--json', action='store_true')
    add_reader_options(seg)
    add_segmenter_options(seg)
    seg.set_defaults(func=cmd_segment)
    _add_study_parsers(sub)
    ident = sub.add_parser('identify', help='the two-mass LPM behind each stance\'s modes')
    ident.add_argument('path')
    ident.add_argument('--json', action='store_true')
    ident.add_argument('--workers', type=int, default=0,
                       help='processes for fitting (0 = all cores)')
    add_analysis_options(ident, method=False)
    ident.set_defaults(func=cmd_identify)
    modal = sub.add_parser('modal', help='modal analysis of a linear LPM')
    modal.add_argument('model')
    modal.add_argument('--json', action='store_true')
    modal.set_defaults(func=cmd_modal)
    sim = sub.add_parser('simulate', help="write an LPM's GRF as a CSV")
    sim.add_argument('model')
    sim.add_argument('--out', required=True)
    sim.add_argument('--rate', type=float, default=1000.0, help='sample rate (Hz)')
    sim.set_defaults(func=cmd_simulate)
    models = sub.add_parser('models', help='list the LPM catalogue')
    models.set_defaults(func=cmd_models)
    info = sub.add_parser('bag-info', help='topics, types and counts of a bag')
    info.add_argument('bag')
    info.set_defaults(func=cmd_bag_info)
    repair = sub.add_parser('bag-repair', help="rebuild a killed recorder's bag index")
    repair.add_argument('bag')
    repair.set_defaults(func=cmd_bag_repair)
    report = sub.add_parser('report', help='per-stance tables, summary and figures')
    report.add_argument('path')
    report.add_argument('--out', default='report', help='output directory')
    report.add_argument('--workers', type=int, default=0, help='processes (0 = all cores)')
    report.add_argument('--stance', type=int, default=-1,
                        help='stance index of the Fig. 27 panels (-1 = median NRMSE)')
    add_analysis_options(report)
    report.set_defaults(func=cmd_report)
    cmp_ = sub.add_parser('lpm-compare', help="fit an LPM to each stance beside the modal model")
    cmp_.add_argument('path')
    cmp_.add_argument('--model', required=True)
    cmp_.add_argument('--body-mass', type=float, default=0.0,
                      help='runner mass (kg); 0 = mean force over whole steps / g')
    cmp_.set_defaults(func=cmd_lpm_compare)
    return p


def main(argv=None) -> int:
    args = build_parser().parse_args(argv)
    try:
        return args.func(args)
    except KeyboardInterrupt:                 # Ctrl-C: the output so far was closed validly
        print(f'grf-modal {args.command}: interrupted', file=sys.stderr)
        return EXIT_INTERRUPTED
    except BrokenPipeError:                   # the reader went away (`| head`): no traceback
        os.dup2(os.open(os.devnull, os.O_WRONLY), sys.stdout.fileno())
        return 1
    except (GrfModalError, ValueError, OSError) as exc:
        print(f'grf-modal {args.command}: error: {exc}', file=sys.stderr)
        return EXIT_BAD_INPUT


if __name__ == '__main__':
    sys.exit(main())
