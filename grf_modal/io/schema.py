"""Every named value of a stance, declared once.

Each has a name, unit, type, description, and where it goes. The fit rows (`grf-modal fit
--json`/CSV, the report, the Python API), the Parquet table's types, the stance/modes and
stance/window layouts and docs/messages.md's tables all follow from these declarations
(`python -m grf_modal.io.schema` rewrites the docs' tables; test_codec.py checks them).

On the wire (Float64MultiArray) every value is a float: names of a ``code`` field travel as
their index in its codes, ``flags`` as the bit mask of grf_modal.segment.stance.
"""
from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path
import re
import sys

from grf_modal.fit.status import PRIOR_REASONS
from grf_modal.fit.status import STATUSES
from grf_modal.model.identification import VALUE_NAMES as ID_VALUES
from grf_modal.model.modal_model import PARAM_NAMES
from grf_modal.fit.runner import MAX_ORDER as RUNNER_ORDER
from grf_modal.segment.stance import FLAG_NAMES

KINDS = ('float', 'int', 'bool', 'str', 'code', 'flags')
PARQUET = {'float': 'float64', 'int': 'int64', 'bool': 'bool', 'str': 'string',
           'code': 'string', 'flags': 'string'}


@dataclass(frozen=True)
class Field:
    """One named value: its SI unit, type, description, and whether stance/modes carries it.

    The unit is '' for counts, ratios and names; the type one of KINDS (rows hold names for
    code and flags fields); required: a message without it is malformed.
    """

    name: str
    unit: str
    kind: str
    doc: str
    modes: bool = True
    required: bool = False
    codes: tuple[str, ...] = ()

    def to_wire(self, value) -> float:
        """Give the float a stance/modes message carries for a row's value."""
        if self.kind == 'code':
            return float(self.codes.index(value))
        if self.kind == 'flags':
            names = set(value.split(',')) if value else set()
            return float(sum(bit for bit, name in FLAG_NAMES.items() if name in names))
        return float(value)


_PARAM_UNITS = {'G': 'N', 'a': '1/s', 'w': 'rad/s', 'p': 'rad', 'E': 'N'}
_PARAM_DOCS = {'G': 'amplitude', 'a': 'decay rate (Eq. 126: e^{a t})', 'w': 'angular frequency',
               'p': 'phase', 'E': 'static offset'}
_ID_UNITS = {'mass_ratio': '', 'k_leg_per_kg': 'N/m/kg', 'k_ground_per_kg': 'N/m/kg',
             'zeta_ground': '', 'k_series_per_kg': 'N/m/kg', 'body_mass_kg': 'kg'}
_ID_DOCS = {'mass_ratio': 'upper over lower mass of the identified two-mass body',
            'k_leg_per_kg': 'leg stiffness per body mass',
            'k_ground_per_kg': 'ground (lower mass) stiffness per body mass',
            'zeta_ground': 'damping ratio of the ground contact',
            'k_series_per_kg': 'series stiffness per body mass (Zener)',
            'body_mass_kg': 'body mass from the static force, E / g'}


def _params() -> list[Field]:
    return [Field(n, _PARAM_UNITS[n[0]], 'float', f'mode {n[1]} {_PARAM_DOCS[n[0]]}',
                  required=True) for n in PARAM_NAMES]


def _standard_errors() -> list[Field]:
    return [Field(f'se_{n}', _PARAM_UNITS[n[0]], 'float',
                  f'standard error of {n}' + (' (NaN: E1 + E2 is what the data sets)'
                                              if n == 'E2' else ''))
            for n in PARAM_NAMES]


def _runner() -> list[Field]:
    k = range(1, RUNNER_ORDER + 1)
    return [*(Field(f'runner_fn{i}_hz', 'Hz', 'float', f"the runner model's pole {i}: natural "
                    "frequency (the foot's where shared, the stance's own where it varies; "
                    'NaN beyond its order)') for i in k),
            *(Field(f'runner_zeta{i}', '', 'float', f"the runner model's pole {i}: damping ratio")
              for i in k),
            Field('runner_a_od', '1/s', 'float', "the runner model's overdamped rate (NaN: none)"),
            Field('runner_nrmse_pct', '%', 'float', 'the runner model (its poles, amplitudes by '
                  'least squares on t0_s..t1_s, offset_N removed) against the measured samples'),
            Field('mode2_pole', '', 'int', "the runner pole (1-based, lowest f_n first) nearest "
                  "to the thesis fit's mode 2 (0: no runner model)")]


# Fields a stance's window and its row share, declared once.
INDEX = Field('index', '', 'int', "the segmenter's stance number", required=True)
FOOT = Field('foot', '', 'int', '0 unknown (a partial stance), 1 or 2 by alternation')
TOUCHDOWN = Field('touchdown_s', 's', 'float',
                  'touchdown: the interpolated crossing of the edge level', required=True)
LIFTOFF = Field('liftoff_s', 's', 'float', 'liftoff: the interpolated crossing of the edge level',
                required=True)
NOISE = Field('flight_noise_N', 'N', 'float', 'robust SD of the flight before the stance')

STANCE = (
    INDEX,
    FOOT,
    TOUCHDOWN,
    LIFTOFF,
    Field('t0_s', 's', 'float', "the window's first sample: the model's time origin"),
    Field('t1_s', 's', 'float', "the window's last sample"),
    *_params(),
    *_standard_errors(),
    Field('nrmse_pct', '%', 'float', '100 RMSE / peak of the measured samples t0_s..t1_s',
          required=True),
    Field('rmse_N', 'N', 'float', 'root mean square of the residual over t0_s..t1_s'),
    Field('iterations', '', 'int', 'model evaluations the fit took'),
    Field('ambiguous', '', 'bool', 'a materially different decomposition fits about as well'),
    Field('prior', '', 'bool', "fitted with the foot's consensus prior"),
    Field('prior_reason', '', 'code', 'what the prior did', codes=PRIOR_REASONS),
    Field('revised', '', 'bool', "a refit toward the foot's later consensus of a stance "
          'published before (the same index: the last message of an index holds)'),
    Field('modes_used', '', 'int', '2 (no overdamped mode) or 3'),
    Field('bic_margin', '', 'float', 'BIC of two modes minus BIC of three'),
    Field('fit_ms', 'ms', 'float', 'wall time of the fit'),
    Field('status', '', 'code', "the fit's outcome", required=True, codes=STATUSES),
    Field('flags', '', 'flags', 'quality flags of the stance (rows: their names, comma '
          'separated)'),
    Field('offset_N', 'N', 'float', 'the flight baseline the segmenter removed; the fitted '
          'force at t is Eq. 126 at t - t0_s plus offset_N'),
    NOISE,
    Field('fn1_hz', 'Hz', 'float', 'natural frequency of mode 1'),
    Field('zeta1', '', 'float', 'damping ratio of mode 1'),
    Field('fn2_hz', 'Hz', 'float', 'natural frequency of mode 2'),
    Field('zeta2', '', 'float', 'damping ratio of mode 2'),
    Field('impact_peak_N', 'N', 'float', 'impact peak of the fitted force (NaN: none)'),
    Field('impact_peak_s', 's', 'float', 'its time after t0_s'),
    Field('active_peak_N', 'N', 'float', 'active peak of the fitted force'),
    Field('active_peak_s', 's', 'float', 'its time after t0_s'),
    Field('loading_rate_N_per_s', 'N/s', 'float', 'average loading rate, 20-80 % of the '
          'impact peak (else of the active peak)'),
    Field('contact_s', 's', 'float', 'liftoff_s - touchdown_s'),
    Field('impulse_Ns', 'N s', 'float', 'vertical impulse of the fitted force'),
    Field('id_model', '', 'str', "the body identified from the modes: kelvin_voigt, zener, or "
          "'' when not identifiable", modes=False),
    *(Field(f'id_{n}', _ID_UNITS[n], 'float', _ID_DOCS[n], modes=False) for n in ID_VALUES),
    *(Field(f'id_se_{n}', _ID_UNITS[n], 'float', f'standard error of id_{n}', modes=False)
      for n in ID_VALUES),
    Field('id_reason', '', 'str', "why the body is not identifiable ('' when it is)",
          modes=False),
    *_runner(),
)
WINDOW = (
    Field('stream', '', 'int', "the segmenter run's random id (an integer < 2**53)"),
    INDEX,
    TOUCHDOWN,
    LIFTOFF,
    Field('rate_hz', 'Hz', 'float', 'sample rate'),
    Field('offset_N', 'N', 'float', 'the flight baseline removed from fz_N'),
    Field('flags', '', 'int', 'quality flags, bits: ' + ', '.join(
        f'{bit} {name}' for bit, name in FLAG_NAMES.items())),
    FOOT,
    NOISE,
    Field('t_s', 's', 'float', "the window's n stamps (size n)"),
    Field('fz_N', 'N', 'float', 'its n vertical forces, baseline removed (size n)'),
)
COMPARISON = (
    Field('index', '', 'int', 'the stance compared'),
    Field('touchdown_s', 's', 'float', 'its touchdown'),
    Field('lpm_nrmse_pct', '%', 'float', "the LPM's simulated force against the measured one"),
    Field('modal_nrmse_pct', '%', 'float', 'the modal fit against the measured one'),
)

RUNNER_MODES = (
    Field('foot', '', 'int', '1 or 2 (the foot whose model it is)', required=True),
    Field('index', '', 'int', 'the stance it follows (estimated after it, or carried over '
          'from an earlier one)', required=True),
    Field('order', '', 'int', "the model's underdamped poles (0: fewer than 3 stances yet)",
          required=True),
    Field('n_stances', '', 'int', 'the stances it was estimated from (the foot\'s last '
          '`runner_window`)'),
    *(Field(name.format(k), unit, kind, f'pole {k} (lowest f_n first): {doc} (NaN beyond '
            'the order)') for k in range(1, RUNNER_ORDER + 1) for name, unit, kind, doc in (
        ('fn{}_hz', 'Hz', 'float', 'natural frequency'),
        ('zeta{}', '', 'float', 'damping ratio'),
        ('se_fn{}_hz', 'Hz', 'float', 'standard error of the natural frequency'),
        ('se_zeta{}', '', 'float', 'standard error of the damping ratio'),
        ('varies{}', '', 'bool', 'estimated per stance (the values: the median over stances)'))),
)
RUNNER_MODES_FIELDS = tuple(f.name for f in RUNNER_MODES)
RUNNER_MODES_REQUIRED = tuple(f.name for f in RUNNER_MODES if f.required)

# --- the study table: a row per recording, plate and foot (`grf-modal batch`'s summary) ------

FLIGHT = Field('flight_s', 's', 'float', "the flight after a stance: the recording's next "
               'touchdown (any plate) minus its liftoff (NaN: none, or the contacts overlap)')
SUMMARIZED = ('contact_s', 'flight_s', 'impact_peak_N', 'active_peak_N', 'loading_rate_N_per_s',
              'impulse_Ns', 'nrmse_pct', 'fn1_hz', 'zeta1', 'fn2_hz', 'zeta2',
              'runner_nrmse_pct', *(f'id_{n}' for n in ID_VALUES))
STATS = {'median': 'median over the fitted stances', 'q25': 'first quartile',
         'q75': 'third quartile', 'ci_lo': 'lower end of the 95 % bootstrap interval of the '
         'median', 'ci_hi': 'upper end of the 95 % bootstrap interval of the median'}
MODE2_ONLY = ('fn2_hz', 'zeta2')    # summarized over the stances of the dominant mode2_pole


def _summarized() -> list[Field]:
    units = {f.name: f for f in (*STANCE, FLIGHT)}
    out = []
    for x in SUMMARIZED:
        where = " (the stances whose mode2_pole is the foot's dominant one)" \
            if x in MODE2_ONLY else ''
        out += [Field(f'{x}_{k}', units[x].unit, 'float', f'{doc} of {x}{where}', modes=False)
                for k, doc in STATS.items()]
    return out


def _summary_runner() -> list[Field]:
    k = range(1, RUNNER_ORDER + 1)
    per = [('fn{}_hz', 'Hz', 'float', 'natural frequency'),
           ('zeta{}', '', 'float', 'damping ratio'),
           ('se_fn{}_hz', 'Hz', 'float', 'standard error of the natural frequency'),
           ('se_zeta{}', '', 'float', 'standard error of the damping ratio'),
           ('varies{}', '', 'bool', 'estimated per stance (the values: their median)'),
           ('source{}', '', 'str', "body or instrument ('' beyond the order)")]
    return [Field('runner_order', '', 'int', "the runner model's underdamped poles (0: none)",
                  modes=False),
            *(Field('runner_' + n.format(i), u, kind, f"the runner model's pole {i}: {doc}",
                    modes=False) for i in k for n, u, kind, doc in per),
            Field('trial_body_mass_kg', 'kg', 'float', 'the mean vertical force over whole '
                  'strides / g, over the plate', modes=False)]


SUMMARY = (
    Field('source', '', 'str', 'the recording', modes=False),
    Field('plate', '', 'str', "the plate or belt ('' for a recording's only force; sum: "
          'the plates summed)', modes=False),
    Field('foot', '', 'int', '1 or 2', modes=False),
    Field('n_stances', '', 'int', 'fitted stances summarized', modes=False),
    Field('n_rejected', '', 'int', 'complete stances not fitted (status other than ok)',
          modes=False),
    *_summarized(),
    Field('mode2_pole', '', 'int', "the runner pole most stances' mode 2 is nearest to "
          '(0: no runner model)', modes=False),
    Field('mode2_share', '', 'float', 'the share of the fitted stances whose mode2_pole it is',
          modes=False),
    *_summary_runner(),
)
SUMMARY_COLUMNS = tuple(f.name for f in SUMMARY)

ROW_COLUMNS = tuple(f.name for f in STANCE)
MODES = tuple(f for f in STANCE if f.modes)
MODES_FIELDS = tuple(f.name for f in MODES)
MODES_REQUIRED = tuple(f.name for f in MODES if f.required)
WINDOW_HEAD = tuple(f.name for f in WINDOW[:-2])
WINDOW_ARRAYS = tuple(f.name for f in WINDOW[-2:])
COMPARISON_FIELDS = tuple(f.name for f in COMPARISON)


def parquet_kinds(fields: tuple[Field, ...] = STANCE) -> dict[str, str]:
    """Give column -> grf_modal.offline.arrow kind of the fit rows (or of fields)."""
    return {f.name: PARQUET[f.kind] for f in fields}


def markdown(fields: tuple[Field, ...], *, where: bool = False) -> str:
    """Give a docs table of fields: name, unit, type, (where: on stance/modes,) description."""
    head = '| field | unit | type |' + (' on `stance/modes` |' if where else '') + \
        ' description |'
    lines = [head, '|' + '---|' * (head.count('|') - 1)]
    for f in fields:
        kind = f.kind if not f.codes else f'{f.kind}: ' + ', '.join(
            f'{i} {c}' for i, c in enumerate(f.codes))
        mark = (' required |' if f.required else ' yes |' if f.modes else ' — |') if where \
            else ''
        lines.append(f'| `{f.name}` | {f.unit} | {kind} |{mark} {f.doc} |')
    return '\n'.join(lines)


TABLES = {'stance': (STANCE, True), 'window': (WINDOW, False),
          'comparison': (COMPARISON, False), 'runner': (RUNNER_MODES, False),
          'summary': (SUMMARY, False)}
DOC = Path(__file__).resolve().parents[2] / 'docs' / 'messages.md'


def render_doc(text: str) -> str:
    """Generate every block of text between <!-- schema:NAME --> and <!-- /schema -->."""
    def block(m):
        fields, where = TABLES[m.group(1)]
        return f'<!-- schema:{m.group(1)} -->\n{markdown(fields, where=where)}\n<!-- /schema -->'
    return re.sub(r'<!-- schema:(\w+) -->.*?<!-- /schema -->', block, text, flags=re.S)


def main() -> int:
    DOC.write_text(render_doc(DOC.read_text()))
    print(f'wrote {DOC}')
    return 0


if __name__ == '__main__':
    sys.exit(main())
