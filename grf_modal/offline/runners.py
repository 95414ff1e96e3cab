"""A trial's runner models: the stances collected per foot, the models, each stance's fields.

The runner model (grf_modal.fit.runner) needs every stance of a foot at once; the offline
analysis collects them as the first pass fits them (at most MAX_STANCES a foot: memory stays
bounded however long the recording), estimates each foot's model, and then gives every
stance its runner fields (grf_modal.offline.rows.runner_row). The body mass comes from the
same stances: the mean vertical force over whole strides / g (impulse-momentum).
"""
from __future__ import annotations

from dataclasses import replace

import numpy as np

from grf_modal.fit.fitting import FitResult
from grf_modal.fit import runner
from grf_modal.model.gravity import GRAVITY
from grf_modal.offline.rows import runner_row
from grf_modal.segment import Stance

MAX_STANCES = 400          # a foot's stances the runner model is estimated from (the first)


def stance_body(s: Stance, fit: FitResult) -> runner.StanceBody:
    """Give the stance's window, the samples of it within the contact, its thesis fit's body."""
    p = fit.params
    a_od = p.a3 if fit.modes_used == 3 and p.G3 != 0.0 else float('nan')
    first, last = np.searchsorted(s.t, [s.touchdown_s, s.liftoff_s], side='left')
    inner = slice(int(first), int(last) + (last < s.t.size and s.t[last] == s.liftoff_s))
    return runner.StanceBody(s.t - s.t[0], s.fz, p.a1, p.w1, a_od, inner)


def runner_fields(model: runner.RunnerModel | None, s: Stance, fit: FitResult | None,
                  i: int | None = None) -> dict:
    """Give a stance's runner fields and mode2_pole under model (NaN and 0 without one).

    i: the stance's place among those model was estimated from; None: its own pole 1 and
    overdamped rate fitted with the shared poles fixed, from its thesis fit's.
    """
    if model is None or fit is None or fit.params is None or not s.complete:
        return runner_row(None, None, s, fit)
    b = stance_body(s, fit)
    return runner_row(model, runner.stance_values(model, i, b.t, b.f, (b.a1, b.w1, b.a_od)),
                      s, fit)


class TrialRunner:
    """The stances of a trial, per foot, and their runner models once estimated."""

    def __init__(self, *, plate_modes_hz: tuple[float, ...] = (), on: bool = True,
                 one_foot: bool = False, remove_instrument: bool = False):
        self.on = on                  # off: takes nothing, estimates nothing
        self.plate_modes_hz = tuple(plate_modes_hz)
        self.remove_instrument = remove_instrument and on   # see without_instrument
        self.bodies: dict[int, list] = {}           # foot -> StanceBody
        self.place: dict[tuple, int] = {}            # (stream, index) -> its place in bodies
        self.models: dict[int, runner.RunnerModel | None] = {}
        self._starts: dict[tuple, tuple] = {}     # past MAX_STANCES, with remove_instrument
        self._strides = _Strides(1 if one_foot else 2)

    def add(self, s: Stance, fit: FitResult | None) -> None:
        """Take a stance in stance order (partial or unfitted ones count for the strides)."""
        if not self.on:
            return
        self._strides.add(s)
        if fit is None or fit.params is None or not s.complete:
            return
        bodies = self.bodies.setdefault(s.foot, [])
        if len(bodies) < MAX_STANCES:
            self.place[(s.stream, s.index)] = len(bodies)
            bodies.append(stance_body(s, fit))
        elif self.remove_instrument:     # its own pole 1 to start from, for without_instrument
            b = stance_body(s, fit)
            self._starts[(s.stream, s.index)] = (b.a1, b.w1, b.a_od)

    def estimate(self, pool=None) -> dict[int, runner.RunnerModel | None]:
        """Estimate every foot's model (None for a foot of fewer than 3 stances).

        pool: an executor whose processes estimate the feet at once (the same models).
        """
        if not self.on:
            return {}
        jobs = {foot: pool.submit(runner.estimate, b, plate_modes_hz=self.plate_modes_hz)
                for foot, b in sorted(self.bodies.items())} if pool is not None else {}
        models = {foot: jobs[foot].result() if jobs else
                  runner.estimate(b, plate_modes_hz=self.plate_modes_hz)
                  for foot, b in sorted(self.bodies.items())}
        self.models = runner.flag_instrument(models)
        return self.models

    def row(self, s: Stance, fit: FitResult | None) -> dict:
        """Give the stance's runner fields under its foot's model."""
        return runner_fields(self.models.get(s.foot), s, fit,
                             self.place.get((s.stream, s.index)))

    def without_instrument(self, s: Stance) -> Stance:
        """Give the stance with the part of its force its foot's instrument poles hold removed.

        The analysis' second pass fits that force (free: neither the first pass's consensus nor
        its free fit was of it) where remove_instrument; the stance as it is where its foot has
        no instrument pole or no model, or the stance had no first-pass fit.
        """
        model = self.models.get(s.foot)
        key = (s.stream, s.index)
        i, start = self.place.get(key), self._starts.get(key)
        if model is None or (i is None and start is None) or \
                not any(p.source == 'instrument' for p in model.poles):
            return s
        part = runner.instrument_part(model, i, s.t - s.t[0], s.fz, start)
        return replace(s, fz=s.fz - part)

    @property
    def body_mass_kg(self) -> float:
        """Give the mean vertical force over the trial's whole strides / g (kg; NaN: none).

        Under one_foot (a plate or belt that carries one foot) the plate's share of it.
        """
        return self._strides.body_mass_kg()

    def summary(self) -> dict:
        """Give the JSON object of the runner models: foot -> RunnerModel.as_dict() (or None)."""
        return {str(foot): (m.as_dict() if m is not None else None)
                for foot, m in self.models.items()}

    def tail(self) -> dict:
        """Give the JSON tail of a fit: each foot's runner model, the trial's body mass (kg)."""
        return {'runner': self.summary(), 'body_mass_kg': self.body_mass_kg}

    def lines(self) -> list[str]:
        """Give the body mass and each foot's runner poles as lines of text."""
        out = [f'body mass from the whole strides: {self.body_mass_kg:.1f} kg']
        for foot, m in self.models.items():
            if m is None:
                out.append(f'runner, foot {foot}: fewer than 3 stances')
                continue
            poles = ', '.join(f'{p.fn_hz:.2f}+-{p.se_fn_hz:.2f} Hz zeta {p.zeta:.3f}'
                              f'{" (varies)" if p.varies else ""}'
                              f'{" [instrument]" if p.source == "instrument" else ""}'
                              for p in m.poles)
            out.append(f'runner, foot {foot} ({m.n_stances} stances, order {m.order}, NRMSE '
                       f'median {m.nrmse_pct_median:.2f} %): {poles}')
        return out


class _Strides:
    """Whole strides of consecutive complete stances: their impulse (N s) and duration (s).

    A stride is `step` stances: 2 where the feet alternate on the plate, 1 under one foot.
    """

    def __init__(self, step: int = 2):
        self.step = step
        self.impulse, self.duration = 0.0, 0.0           # of the closed runs
        self.run: list[tuple[float, float]] = []       # the open run: (touchdown s, impulse N s)
        self.last_index = None

    def add(self, s: Stance) -> None:
        follows = self.last_index is not None and s.index == self.last_index + 1
        self.last_index = s.index
        if not s.complete or not follows:
            impulse, duration = _whole_strides(self.run, self.step)
            self.impulse, self.duration = self.impulse + impulse, self.duration + duration
            self.run = []
        if s.complete:
            self.run.append((s.touchdown_s, float(np.trapezoid(s.fz, s.t))))

    def body_mass_kg(self) -> float:
        impulse, duration = _whole_strides(self.run, self.step)
        duration += self.duration
        return float((self.impulse + impulse) / (duration * GRAVITY)) if duration > 0 \
            else float('nan')


def _whole_strides(run, step: int = 2) -> tuple[float, float]:
    """(impulse N s, duration s) of a run's whole strides: touchdown k to k + step j."""
    strides = (len(run) - 1) // step
    if strides <= 0:
        return 0.0, 0.0
    return sum(i for _, i in run[:step * strides]), run[step * strides][0] - run[0][0]
