"""Shared fixtures: the bundled real recording."""
from pathlib import Path

import pytest

from grf_modal.io.csv_reader import read_csv

ROOT = Path(__file__).resolve().parents[1]
DATA_CSV = ROOT / 'data' / 'dryft_treadmill' / 'dryft_treadmill_run_1000Hz.csv'


@pytest.fixture(scope='session')
def treadmill():
    """The bundled 1000 Hz treadmill running recording (~94 full stances)."""
    return read_csv(DATA_CSV)
