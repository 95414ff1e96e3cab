"""A user's script (test helper): publishes the complete stances of a recording on
stance/window from a *volatile* publisher, once argv[2] subscriptions have matched it, and
prints as JSON the stance indices that come back on stance/modes and lpm/comparison.

The last stance is the end marker: reliable delivery keeps one writer's order, and each node
answers its windows in order, so once the marker has come back on both topics every answer to
the stances before it (a duplicate included) has come too. The marker is not reported.

    python test/volatile_windows.py RECORDING N_SUBSCRIPTIONS
"""
import json
import sys
import time

import rclpy
from rclpy.qos import DurabilityPolicy
from rclpy.qos import QoSProfile
from rclpy.qos import ReliabilityPolicy
from std_msgs.msg import Float64MultiArray

from grf_modal.io.schema import COMPARISON_FIELDS
from grf_modal.io.codec import decode
from grf_modal.io.codec import encode
from grf_modal.io.schema import MODES_FIELDS
from grf_modal.io.codec import window_fields
from grf_modal.io.recording import read_recording
from grf_modal.nodes.messages import array_dims
from grf_modal.nodes.messages import array_msg
from grf_modal.segment import segment


def main():
    rclpy.init()
    node = rclpy.create_node('user_script')
    qos = QoSProfile(depth=100, reliability=ReliabilityPolicy.RELIABLE,
                     durability=DurabilityPolicy.VOLATILE)
    got = {'stance/modes': [], 'lpm/comparison': []}
    revised = []                           # stance/modes again, toward a later consensus

    def on_message(m, topic, names):
        fields = decode(array_dims(m), m.data, names)
        (revised if fields.get('revised') == 1.0 else got[topic]).append(int(fields['index']))

    for topic, names in (('stance/modes', MODES_FIELDS), ('lpm/comparison', COMPARISON_FIELDS)):
        node.create_subscription(Float64MultiArray, topic,
                                 lambda m, t=topic, n=names: on_message(m, t, n), qos)
    pub = node.create_publisher(Float64MultiArray, 'stance/window', qos)
    rec = read_recording(sys.argv[1])
    stances = [s for s in segment(rec.t, rec.fz) if s.complete]
    deadline = time.monotonic() + 20
    while pub.get_subscription_count() < int(sys.argv[2]) and time.monotonic() < deadline:
        rclpy.spin_once(node, timeout_sec=0.05)
    for s in stances:
        pub.publish(array_msg(encode(window_fields(s, 7))))
    marker = stances[-1].index
    deadline = time.monotonic() + 60
    while any(marker not in g for g in got.values()) and time.monotonic() < deadline:
        rclpy.spin_once(node, timeout_sec=0.05)
    got = {topic: [i for i in g if i != marker] for topic, g in got.items()}
    print(json.dumps({'published': [s.index for s in stances[:-1]], **got,
                      'revised': [i for i in revised if i != marker]}), flush=True)
    node.destroy_node()
    rclpy.try_shutdown()


if __name__ == '__main__':
    main()
