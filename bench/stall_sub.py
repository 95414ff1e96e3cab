"""A plain rclpy subscriber for bench/stall.py: counts geometry_msgs/WrenchStamped on
force_plate/wrench and prints `count N` once it has `expected` (argv[1]) messages, or after
`quiet_s` (argv[2]) without a message once the first has come (or 20 s without any)."""
import sys
import time

from geometry_msgs.msg import WrenchStamped
import rclpy
from rclpy.qos import QoSProfile


def main():
    expected, quiet_s = int(sys.argv[1]), float(sys.argv[2])
    rclpy.init()
    node = rclpy.create_node('stall_sub')
    seen = {'n': 0, 'last': time.monotonic()}

    def on(_):
        seen['n'] += 1
        seen['last'] = time.monotonic()

    node.create_subscription(WrenchStamped, 'force_plate/wrench', on, QoSProfile(depth=5000))
    print('subscribed', flush=True)
    start = time.monotonic()
    while seen['n'] < expected:
        rclpy.spin_once(node, timeout_sec=0.05)
        idle = time.monotonic() - (seen['last'] if seen['n'] else start)
        if idle > (quiet_s if seen['n'] else 20.0):
            break
    print(f'count {seen["n"]}', flush=True)
    node.destroy_node()
    rclpy.try_shutdown()


if __name__ == '__main__':
    main()
