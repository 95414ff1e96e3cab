"""StreamPacer on a fake monotonic clock: items at their own times, a hold that delays the
rest instead of a catch-up burst. The clock is read half-way between item times, so no
comparison depends on rounding."""
import pytest

from grf_modal import pacing
from grf_modal.pacing import StreamPacer


@pytest.fixture
def clock(monkeypatch):
    now = [100.0]
    monkeypatch.setattr(pacing.time, 'monotonic', lambda: now[0])
    return now


def stream(n=100, dt=0.01):
    return lambda: ((i * dt, i) for i in range(n))


def test_items_are_released_at_their_times_scaled_by_the_rate(clock):
    pacer = StreamPacer(stream(), rate=2.0)
    assert list(pacer.due()) == [0]
    clock[0] += 0.1025                                # 0.205 s of stream at rate 2
    assert list(pacer.due()) == list(range(1, 21))


def test_a_hold_delays_the_rest_and_keeps_its_spacing(clock):
    """A replay held for 3 s (a wait for acknowledgements) goes on where it was, not with the
    3 s it missed in one burst."""
    pacer = StreamPacer(stream(), rate=1.0)
    clock[0] += 0.105
    assert list(pacer.due()) == list(range(11))
    clock[0] += 3.0
    pacer.hold(3.0)
    assert list(pacer.due()) == []
    clock[0] += 0.05
    assert list(pacer.due()) == list(range(11, 16))


def test_what_was_due_before_a_hold_stays_due(clock):
    pacer = StreamPacer(stream(), rate=1.0)
    clock[0] += 0.105
    pacer.hold(3.0)
    assert list(pacer.due()) == []
    clock[0] += 3.0
    assert list(pacer.due()) == list(range(11))


def test_rate_zero_releases_at_most_a_burst_per_call(clock):
    pacer = StreamPacer(stream(), rate=0.0, burst=30)
    assert [len(list(pacer.due())) for _ in range(4)] == [30, 30, 30, 10]
    assert pacer.released == 100 and pacer.done


def test_wait_s_is_the_time_until_the_next_item_is_due(clock):
    """Item 1 is due 0.01 s into the stream, 0.005 s at rate 2; none left: inf; rate 0: now."""
    pacer = StreamPacer(stream(n=2), rate=2.0)
    assert list(pacer.due()) == [0]
    assert pacer.wait_s() == pytest.approx(0.005, abs=1e-9)
    clock[0] += 0.0025
    assert pacer.wait_s() == pytest.approx(0.0025, abs=1e-9)
    clock[0] += 0.005
    assert pacer.wait_s() == 0.0 and list(pacer.due()) == [1]
    assert pacer.wait_s() == float('inf')
    assert StreamPacer(stream(), rate=0.0).wait_s() == 0.0
