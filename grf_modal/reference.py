"""The thesis' published numbers (resources/thesis_tables.json) and stances made from them."""
from __future__ import annotations

from functools import lru_cache
import json
from pathlib import Path

import numpy as np
from numpy.typing import NDArray

from grf_modal.model.modal_model import evaluate
from grf_modal.model.modal_model import ModalParams

TABLES_PATH = Path(__file__).with_name('resources') / 'thesis_tables.json'

# Tables 15-20; Derrick 2000 has no rate in the thesis, 1000 Hz as for HuMoD.
THESIS_STANCES = ('tongen_wunderlich_avg10', 'wojtusch_female_2mps', 'wojtusch_female_4mps',
                  'wojtusch_male_2mps', 'wojtusch_male_4mps', 'derrick_2000')


@lru_cache(maxsize=1)
def tables() -> dict:
    """All transcribed thesis tables and the errata list."""
    return json.loads(TABLES_PATH.read_text())


def thesis_params(name: str) -> ModalParams:
    """Modal parameters of one of Tables 15-20."""
    row = tables()['modal_decomposition_fits'][name]
    return ModalParams.from_table(row['mode1'], row['mode2'], row['mode3'])


def thesis_stance(name: str) -> tuple[NDArray[np.float64], NDArray[np.float64], float]:
    """(t s, F N, rate Hz) of a thesis stance synthesized from its table.

    The tables' curves keep oscillating past liftoff, so the stance is cut at the end of the
    first lobe: from the first positive sample to the first sample, after the largest value
    within 0.2 s, at which the model reaches zero or a local minimum below 10 % of that value
    (a force plate reads no negative load).
    """
    row = tables()['modal_decomposition_fits'][name]
    rate = float(row.get('rate_hz', 1000.0))
    params = thesis_params(name)
    t = np.arange(0.0, 1.0, 1.0 / rate)
    f = evaluate(params, t)
    i_peak = int(np.argmax(f[: int(0.2 * rate)]))
    tail = f[i_peak:]
    inner = tail[1:-1]
    local_min = (inner <= tail[:-2]) & (inner < tail[2:]) & (inner < 0.1 * tail[0])
    stop = (inner <= 0.0) | local_min
    end = i_peak + 1 + int(np.flatnonzero(stop)[0])
    first = int(np.flatnonzero(f[:end] > 0.0)[0])
    return t[first:end] - t[first], f[first:end], rate
