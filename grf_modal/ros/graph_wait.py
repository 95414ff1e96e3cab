"""Exit 0 once every topic=N pair has at least N subscriptions in the graph.

The pairs are given on the command line; exit 1 after the deadline. This is how a test waits for
discovery instead of sleeping.
"""
import sys
import time

import rclpy


def main():
    wanted = dict((t, int(n)) for t, n in (a.split('=') for a in sys.argv[1:]))
    rclpy.init()
    node = rclpy.create_node('wait_graph')
    deadline = time.monotonic() + 15.0
    ok = False
    while time.monotonic() < deadline:
        rclpy.spin_once(node, timeout_sec=0.05)
        if all(node.count_subscribers(t) >= n for t, n in wanted.items()):
            ok = True
            break
    if not ok:
        print({t: node.count_subscribers(t) for t in wanted}, file=sys.stderr)
    node.destroy_node()
    rclpy.try_shutdown()
    sys.exit(0 if ok else 1)


if __name__ == '__main__':
    main()
