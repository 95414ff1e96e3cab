"""Stance segmentation of a vertical GRF stream.

The segmenter (its state machine and feeds) is in segmenter.py, its settings in config.py,
what it emits in stance.py; the flight noise and levels, the edge arithmetic, the foot chain
and the bulk feed's array view beside them.
"""
from grf_modal.segment.config import SegmenterConfig
from grf_modal.segment.segmenter import StanceSegmenter
from grf_modal.segment.segmenter import segment
from grf_modal.segment.stance import FLAG_NAMES
from grf_modal.segment.stance import Stance
from grf_modal.segment.stance import flag_names

__all__ = ['FLAG_NAMES', 'SegmenterConfig', 'Stance', 'StanceSegmenter', 'flag_names',
           'segment']
