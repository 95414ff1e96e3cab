"""geometry_msgs/WrenchStamped as CDR bytes, packed and read with struct.

Little endian, the encoding of ROS 2's DDS middlewares and of MCAP bags: a player publishes and a
segmenter reads 2.5 kHz streams without building Python message objects (~2 us instead of ~50 us).

Layout after the 4-byte encapsulation header: int32 sec, uint32 nanosec, uint32 length of the
frame id (with its NUL), its bytes and NUL, padding to 8 bytes, then six float64: force x y z,
torque x y z.
"""
from __future__ import annotations

import struct

from grf_modal.errors import CodecError
from grf_modal.stamps import NS

_HEAD = struct.Struct('<4siII')
_BODY = struct.Struct('<6d')
_CDR_LE = b'\x00\x01\x00\x00'


def _vector_offset(frame_len: int) -> int:
    """Offset (in the whole buffer) of force.x for a frame id of frame_len bytes with NUL."""
    end = 12 + frame_len                  # body offset after the string
    return 4 + end + (-end % 8)


def pack(stamp_ns: int, fz: float, frame_id: str, fx: float = 0.0, fy: float = 0.0) -> bytes:
    """CDR bytes of a WrenchStamped (torques zero)."""
    frame = frame_id.encode() + b'\x00'
    sec, nsec = divmod(stamp_ns, NS)
    head = _HEAD.pack(_CDR_LE, sec, nsec, len(frame)) + frame
    return head + bytes(_vector_offset(len(frame)) - len(head)) + _BODY.pack(
        fx, fy, fz, 0.0, 0.0, 0.0)


def unpack_stamp_fz(data: bytes) -> tuple[int, float]:
    """(header stamp in ns, force.z in N) of CDR bytes of a WrenchStamped."""
    if len(data) < 16 or data[1] != 1:
        raise CodecError(f'not a little-endian CDR WrenchStamped ({len(data)} bytes)')
    _, sec, nsec, frame_len = _HEAD.unpack_from(data)
    at = _vector_offset(frame_len) + 16
    if at + 8 > len(data):
        raise CodecError(f'WrenchStamped of {len(data)} bytes ends before force.z')
    return sec * NS + nsec, struct.unpack_from('<d', data, at)[0]
