"""The struct codec of WrenchStamped against rclpy's own serialization (no DDS)."""
from geometry_msgs.msg import WrenchStamped
import pytest
from rclpy.serialization import deserialize_message
from rclpy.serialization import serialize_message

from grf_modal.errors import CodecError
from grf_modal.io.wrench_cdr import pack
from grf_modal.io.wrench_cdr import unpack_stamp_fz


@pytest.mark.parametrize('frame_id', ['force_plate', '', 'ab', 'x' * 8, 'plate1/fp'])
def test_packed_bytes_are_what_rclpy_serializes_and_read_back(frame_id):
    msg = WrenchStamped()
    msg.header.stamp.sec, msg.header.stamp.nanosec = 1797, 500_000
    msg.header.frame_id = frame_id
    msg.wrench.force.x, msg.wrench.force.y, msg.wrench.force.z = 1.5, -2.0, 1234.5678
    assert deserialize_message(pack(1797_000_500_000, 1234.5678, frame_id, 1.5, -2.0),
                               WrenchStamped) == msg
    assert unpack_stamp_fz(serialize_message(msg)) == (1797_000_500_000, 1234.5678)


def test_truncated_bytes_are_a_codec_error():
    with pytest.raises(CodecError, match='ends before force.z'):
        unpack_stamp_fz(pack(1, 2.0, 'force_plate')[:40])
