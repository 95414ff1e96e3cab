"""The spool: every object back by index and in order, the later ones through its file."""
import numpy as np
import pytest

from grf_modal.offline.spool import Spool


def test_objects_beyond_the_memory_head_come_back_equal_from_the_file():
    items = [(k, np.arange(k, k + 5.0)) for k in range(7)]
    with Spool(in_memory=3) as spool:
        assert [spool.append(x) for x in items] == list(range(7))
        assert spool._file is not None and len(spool._offsets) == 4      # 3 kept, 4 pickled
        back = list(spool)
        assert spool[5][0] == 5 and spool[1] is items[1]
    assert [k for k, _ in back] == list(range(7))
    assert all(np.array_equal(a, b) for (_, a), (_, b) in zip(back, items))


def test_a_small_spool_never_opens_a_file():
    with Spool() as spool:
        spool.append('x')
        assert spool._file is None and spool[0] == 'x'


def test_an_index_past_the_end_is_refused():
    with Spool(in_memory=1) as spool:
        spool.append(1)
        spool.append(2)
        with pytest.raises(IndexError, match='out of range'):
            spool[2]
