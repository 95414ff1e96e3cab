"""Baseline of bench/stream.py: a plain rclpy subscriber with a trivial callback that counts
force_plate/wrench messages and prints the count at SIGINT."""
import signal
import sys

import rclpy
from geometry_msgs.msg import WrenchStamped
from rclpy.qos import QoSProfile
from rclpy.signals import SignalHandlerOptions


def main():
    rclpy.init(signal_handler_options=SignalHandlerOptions.NO)
    node = rclpy.create_node('trivial_sub')
    count = [0]
    node.create_subscription(WrenchStamped, 'force_plate/wrench',
                             lambda _: count.__setitem__(0, count[0] + 1), QoSProfile(depth=1000))
    stop = [False]
    signal.signal(signal.SIGINT, lambda *_: stop.__setitem__(0, True))
    while not stop[0]:
        rclpy.spin_once(node, timeout_sec=0.05)
    print(f'counters: samples={count[0]}', flush=True)
    node.destroy_node()
    rclpy.try_shutdown()
    sys.exit(0)


if __name__ == '__main__':
    main()
