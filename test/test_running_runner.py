"""The runner model as the stances come (the live decomposer's runner/modes), without ROS."""
import numpy as np
import pytest

from grf_modal.io.codec import decode_runner_modes
from grf_modal.io.codec import encode
from grf_modal.io.codec import runner_modes_fields
from grf_modal.io.recording import Block
from grf_modal.offline.analysis import analyse_stream
from grf_modal.offline.rows import runner_row
from grf_modal.offline.running_runner import FIRST
from grf_modal.offline.running_runner import RunningRunner
from grf_modal.offline.runners import TrialRunner
from grf_modal.synthetic import runner_trial


@pytest.fixture(scope='module')
def trial():
    """A simulated jog of two shared poles: its fitted stances (live prior) and the offline
    whole-trial runner models."""
    t, f, _ = runner_trial('jog', n_steps=60, rate_hz=1000.0, n_shared=2, noise_pct=0.5,
                           seed=2)
    whole = TrialRunner()
    fits = [(r.stance, r.fit) for r in analyse_stream([Block(t, f)], prior='running',
                                                      runner=whole)]
    return fits, whole.models


def _live(fits, **options):
    live = RunningRunner(**options)
    given, estimates = [], []
    for s, fit in fits:
        given.append((s, fit, live.model(s.foot), live.fields(s, fit)))
        live.add(s, fit)
        estimates += live.ready()
    estimates += live.ready(wait=True)
    live.close()
    return given, estimates


def test_every_fitted_stance_is_followed_by_its_foots_estimate(trial):
    """One estimate per fitted stance, in stance order, of that stance's foot; none after a
    foot's first stance."""
    fits, _ = trial
    _, estimates = _live(fits, worker=False)
    fitted = [s for s, fit in fits if fit is not None and fit.params is not None and s.complete]
    assert [(e.foot, e.index) for e in estimates] == [(s.foot, s.index) for s in fitted]
    for foot in (1, 2):
        mine = [e for e in estimates if e.foot == foot]
        assert [e.model is None for e in mine[:2]] == [True, False]


def test_after_a_foots_10th_stance_its_poles_lie_within_3_percent_of_the_whole_trial(trial):
    """From a foot's 10th stance on, the live estimate has the whole trial's order and each
    pole within 3 % of its f_n."""
    fits, whole = trial
    _, estimates = _live(fits, worker=False)
    for foot in (1, 2):
        mine = [e for e in estimates if e.foot == foot][FIRST - 1:]
        assert mine
        for e in mine:
            assert e.model.order == whole[foot].order
            for p, q in zip(e.model.poles, whole[foot].poles):
                assert abs(p.fn_hz / q.fn_hz - 1) <= 0.03, (e.index, p, q)


def test_a_stance_is_given_its_foots_estimate_one_then_every_stances_back(trial):
    """A stance's runner fields are runner_row under the estimate that followed its foot's
    previous stance, from the foot's FIRST + 1-th stance on its stance `every` before (0 and
    NaN before one exists: a foot's first estimate is after its second stance, so its third is
    the first given one): they depend on the stances before it."""
    fits, _ = trial
    every = 5
    given, estimates = _live(fits, worker=False, every=every)
    after = {(e.foot, e.index): e.model for e in estimates}
    back: dict = {}                    # foot -> the estimates after its last `every`
    seen: dict = {}                    # foot -> its stances so far
    for s, fit, model, fields in given:
        last = back.get(s.foot, [])
        lag = every if seen.get(s.foot, 0) >= FIRST else 1
        assert model is (last[-lag] if len(last) >= lag else None)
        seen[s.foot] = seen.get(s.foot, 0) + ((s.foot, s.index) in after)
        if model is None:
            assert fields.keys() == runner_row(None, None, s, fit).keys()
            assert fields['mode2_pole'] == 0 and all(
                np.isnan(v) for k, v in fields.items() if k != 'mode2_pole')
        else:
            assert fields['mode2_pole'] >= 1 and np.isfinite(fields['runner_nrmse_pct'])
        if (s.foot, s.index) in after:
            back[s.foot] = (last + [after[(s.foot, s.index)]])[-every:]
    firsts = {}
    for s, fit, model, fields in given:
        firsts.setdefault(s.foot, []).append(model is not None)
    assert all(flags[:3] == [False, False, True] for flags in firsts.values())


def test_a_worker_process_gives_the_same_estimates_as_this_process(trial):
    """The estimates made in the worker process equal those made in this one, bit for bit."""
    fits, _ = trial
    _, here = _live(fits[:30], worker=False)
    _, there = _live(fits[:30], worker=True)
    assert [(e.foot, e.index) for e in there] == [(e.foot, e.index) for e in here]
    assert [e.model.poles if e.model else None for e in there] == \
        [e.model.poles if e.model else None for e in here]


def test_a_runner_modes_message_decodes_to_its_model(trial):
    """runner/modes by label: foot, index, order, the poles lowest f_n first, NaN beyond."""
    fits, whole = trial
    model = whole[1]
    dims, data = encode(runner_modes_fields(1, 41, model))
    got = decode_runner_modes(dims, data)
    assert (got['foot'], got['index'], got['order'], got['n_stances']) == \
        (1, 41, model.order, model.n_stances)
    assert [got[f'fn{k}_hz'] for k in range(1, model.order + 1)] == \
        [p.fn_hz for p in model.poles]
    assert np.isnan(got[f'fn{model.order + 1}_hz'])
    none = decode_runner_modes(*encode(runner_modes_fields(2, 3, None)))
    assert none['order'] == 0 and np.isnan(none['fn1_hz'])


def test_the_worker_ends_when_its_node_is_killed():
    """A process holding a runner worker is SIGKILLed: the worker exits by itself (it would
    otherwise wait for jobs forever, an orphan)."""
    assert not _workers_left_by_a_killed_node('.result()')


def test_the_worker_ends_when_its_node_is_killed_while_it_starts():
    """The node is SIGKILLed right after it asked for its worker (which takes ~1 s to start):
    the worker, reparented before it ever ran, exits too."""
    assert not _workers_left_by_a_killed_node('')


def _workers_left_by_a_killed_node(wait: str) -> list[int]:
    """SIGKILL a process once it submitted a job to its runner worker (and, with wait
    '.result()', had the answer); give its workers still alive 20 s later."""
    import os
    import signal
    import subprocess
    import sys
    import time
    code = ('import os, time\n'
            'from grf_modal.offline.running_runner import RunningRunner\n'
            'r = RunningRunner()\n'
            f'r._executor().submit(os.getpid){wait}\n'
            'print(*r._pool._processes, flush=True)\n'
            'time.sleep(600)\n')
    node = subprocess.Popen([sys.executable, '-c', code], stdout=subprocess.PIPE, text=True)
    try:
        workers = [int(p) for p in node.stdout.readline().split()]
        assert workers
        os.kill(node.pid, signal.SIGKILL)
        node.wait(timeout=10)
        deadline = time.monotonic() + 20
        while time.monotonic() < deadline and any(map(_alive, workers)):
            time.sleep(0.1)
        return [w for w in workers if _alive(w)]
    finally:
        node.kill()


def _alive(pid: int) -> bool:
    import os
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    with open(f'/proc/{pid}/stat') as fh:           # a zombie is gone, only not reaped
        return fh.read().rsplit(')', 1)[1].split()[0] != 'Z'
