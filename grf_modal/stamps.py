"""Stamps: data time (s, float) to and from header stamp (sec, nanosec), one rounding rule.

The same rule everywhere, so that an offline run over the same samples sees bit-identical times to
the streaming graph.
"""
from __future__ import annotations

NS = 1_000_000_000


def to_ns(t_s: float) -> int:
    """Nearest integer nanoseconds of t_s (s)."""
    return int(round(t_s * NS))


def split_ns(ns: int) -> tuple[int, int]:
    """(sec, nanosec) of a non-negative stamp in ns."""
    return ns // NS, ns % NS


def seconds(sec: int, nanosec: int) -> float:
    """Float seconds of a header stamp, as the segmenter node computes them."""
    return sec + nanosec * 1e-9


def roundtrip(t_s: float) -> float:
    """t_s as it arrives after a trip through a header stamp."""
    return seconds(*split_ns(to_ns(t_s)))
