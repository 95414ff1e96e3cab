"""Shared fixtures (the bundled real recording), and the DDS tests kept in one worker.

Under pytest-xdist (``./test.sh``: one worker per core) the modules that start ROS graphs run
one after another in a single worker, beside the others: two graphs at 2 kHz never share
the cores, and a module's fixtures (a recorded live bag) are made once.
"""
from pathlib import Path

import pytest

from grf_modal.io.csv_reader import read_csv

ROOT = Path(__file__).resolve().parents[1]
DATA_CSV = ROOT / 'data' / 'dryft_treadmill' / 'dryft_treadmill_run_1000Hz.csv'


@pytest.fixture(scope='session')
def treadmill():
    """The bundled 1000 Hz treadmill running recording (~94 full stances)."""
    return read_csv(DATA_CSV)


DDS_MODULES = {'test_graph', 'test_faults', 'test_foxglove', 'test_codec', 'test_colcon'}


def pytest_collection_modifyitems(config, items):
    for item in items:
        if item.module.__name__.rsplit('.', 1)[-1] in DDS_MODULES:
            item.add_marker(pytest.mark.xdist_group('dds'))
