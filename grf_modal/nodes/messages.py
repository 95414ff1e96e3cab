"""Float64MultiArray messages from and to the codec's (label, size, offset) layouts; message
classes by type name."""
from __future__ import annotations

import importlib

from std_msgs.msg import Float64MultiArray
from std_msgs.msg import MultiArrayDimension


def array_msg(dims_data) -> Float64MultiArray:
    dims, data = dims_data
    msg = Float64MultiArray()
    msg.layout.dim = [MultiArrayDimension(label=label, size=size, stride=offset)
                      for label, size, offset in dims]
    msg.data = data
    return msg


def array_dims(msg):
    return [(d.label, d.size, d.stride) for d in msg.layout.dim]


def message_class(msgtype: str):
    """The Python class of 'pkg/msg/Type'; ValueError if it is not installed."""
    try:
        pkg, kind, name = msgtype.split('/')
        return getattr(importlib.import_module(f'{pkg}.{kind}'), name)
    except (ValueError, ImportError, AttributeError):
        raise ValueError(f'message type {msgtype!r} is not installed') from None
