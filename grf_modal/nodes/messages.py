"""Float64MultiArray messages from and to the codec's layouts; message classes by name."""
from __future__ import annotations

import hashlib
import importlib

from std_msgs.msg import Float64MultiArray
from std_msgs.msg import MultiArrayDimension

from grf_modal.errors import CodecError
from grf_modal.io.codec import decode_modes
from grf_modal.io.schema import MODES_FIELDS
from grf_modal.io.codec import unknown_labels


def message_key(data: bytes) -> bytes:
    """Give a message's 16-byte digest (BLAKE2b): what a dedupe of its twin remembers.

    Remembering the bytes of each recent message grew a recorder by ~40 MB over its first
    4096 stance windows; a digest is 16 bytes, and two messages that differ collide with a
    chance of 2**-128.
    """
    return hashlib.blake2b(data, digest_size=16).digest()


def array_msg(dims_data) -> Float64MultiArray:
    dims, data = dims_data
    msg = Float64MultiArray()
    msg.layout.dim = [MultiArrayDimension(label=label, size=size, stride=offset)
                      for label, size, offset in dims]
    msg.data = data
    return msg


def array_dims(msg):
    return [(d.label, d.size, d.stride) for d in msg.layout.dim]


def modes_of(node, msg) -> dict | None:
    """Decode a stance/modes message, or return None for a malformed one.

    The fields of a stance/modes message (grf_modal.io.codec.decode_modes), or None for a
    malformed one, which node's diagnostics reject; a layout with fields this version does not
    know is counted (modes_with_unknown_fields).
    """
    dims = array_dims(msg)
    try:
        fields = decode_modes(dims, msg.data)
    except CodecError as exc:
        node.diagnostics.reject('malformed_modes', str(exc))
        return None
    if unknown_labels(dims, MODES_FIELDS):
        node.diagnostics.count('modes_with_unknown_fields')
    return fields


def message_class(msgtype: str):
    """Return the Python class of 'pkg/msg/Type'; ValueError if it is not installed."""
    try:
        pkg, kind, name = msgtype.split('/')
        return getattr(importlib.import_module(f'{pkg}.{kind}'), name)
    except (ValueError, ImportError, AttributeError):
        raise ValueError(f'message type {msgtype!r} is not installed') from None
