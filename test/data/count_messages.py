"""A plain rclpy subscriber of std_msgs/String topics (argv: topic names) that prints
`subscribed` once every subscription exists, then, on SIGINT, `count <topic> <n>` for every
topic once it has taken every message delivered (used by test_faults.py to count a replay)."""
import signal
import sys

import rclpy
from rclpy.qos import QoSProfile
from rclpy.signals import SignalHandlerOptions
from std_msgs.msg import String


def main():
    rclpy.init(signal_handler_options=SignalHandlerOptions.NO)
    node = rclpy.create_node('count_messages')
    counts = dict.fromkeys(sys.argv[1:], 0)
    for topic in counts:
        node.create_subscription(String, topic,
                                 lambda _, t=topic: counts.__setitem__(t, counts[t] + 1),
                                 QoSProfile(depth=1000))
    print('subscribed', flush=True)
    stop = [False]
    signal.signal(signal.SIGINT, lambda *_: stop.__setitem__(0, True))
    while not stop[0]:
        rclpy.spin_once(node, timeout_sec=0.05)
    while True:      # what DDS has delivered (a publisher's acknowledged messages) is counted
        before = sum(counts.values())
        rclpy.spin_once(node, timeout_sec=0.1)
        if sum(counts.values()) == before:
            break
    for topic, n in counts.items():
        print(f'count {topic} {n}', flush=True)
    node.destroy_node()
    rclpy.try_shutdown()


if __name__ == '__main__':
    main()
