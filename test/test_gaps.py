"""A gap in the samples at a stance's edge: after its liftoff it keeps the stance, inside the
contact it rejects it; the bulk feed (offline) and one sample at a time (live) alike."""
import numpy as np
import pytest

from grf_modal.segment import StanceSegmenter

CONTACT, FLIGHT, PEAK, EDGE = 0.25, 0.12, 1500.0, 20.0


def trial(rate, n=6, seed=0):
    """Half-sine stances with flights between them and 2 N of noise; the edge crossings."""
    t = np.arange(0.0, FLIGHT + n * (CONTACT + FLIGHT), 1.0 / rate)
    f = np.zeros_like(t)
    lift = []
    for k in range(n):
        t0 = FLIGHT + k * (CONTACT + FLIGHT)
        on = (t > t0) & (t < t0 + CONTACT)
        f[on] = PEAK * np.sin(np.pi * (t[on] - t0) / CONTACT)
        lift.append(t0 + CONTACT - CONTACT / np.pi * np.arcsin(EDGE / PEAK))
    return t, f + np.random.default_rng(seed).normal(0.0, 2.0, t.size), lift


def stances(t, f, live):
    seg = StanceSegmenter()
    if live:
        out = [s for k in range(t.size) for s in seg.feed(t[k:k + 1], f[k:k + 1])]
    else:
        out = seg.feed(t, f)
    return [s for s in out + seg.flush() if s.complete], seg.counters


def cut(t, f, start, length=0.040):
    keep = (t < start) | (t >= start + length)
    return t[keep], f[keep]


@pytest.mark.parametrize('live', [False, True], ids=['offline', 'live'])
@pytest.mark.parametrize('rate', [500.0, 1000.0, 2000.0])
def test_a_gap_after_the_liftoff_edge_ends_the_contact_there_and_keeps_the_stance(rate, live):
    """A 40 ms gap from 3 ms after stance 2's liftoff edge, before the liftoff is confirmed
    (liftoff_confirm_s 5 ms): every stance is kept, stance 2's liftoff is where it is without
    the gap (within a sample)."""
    t, f, lift = trial(rate)
    whole, _ = stances(t, f, live)
    gapped, counters = stances(*cut(t, f, lift[2] + 0.003), live)
    assert len(whole) == len(gapped) == 6
    assert counters['liftoff_before_gap'] == 1 and counters['rejected_gap_in_contact'] == 0
    assert abs(gapped[2].liftoff_s - whole[2].liftoff_s) <= 1.0 / rate
    assert [s.foot for s in gapped] == [s.foot for s in whole]


@pytest.mark.parametrize('live', [False, True], ids=['offline', 'live'])
@pytest.mark.parametrize('rate', [500.0, 1000.0, 2000.0])
def test_a_gap_inside_the_contact_still_rejects_that_stance_only(rate, live):
    """A 40 ms gap 30 ms before stance 2's liftoff edge (the force still far above it)."""
    t, f, lift = trial(rate)
    gapped, counters = stances(*cut(t, f, lift[2] - 0.030 - 0.040), live)
    assert len(gapped) == 5 and counters['rejected_gap_in_contact'] == 1
    assert counters['liftoff_before_gap'] == 0
