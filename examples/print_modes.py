#!/usr/bin/env python3
"""Print the modal parameters of every stance/modes message: the plain-rclpy script to copy.

    python examples/print_modes.py [--count N]

Decodes the self-describing Float64MultiArray by its dim labels (see README, "Message layouts").
"""
import argparse

import rclpy
from rclpy.executors import ExternalShutdownException
from rclpy.node import Node
from std_msgs.msg import Float64MultiArray

PARAMS = ('G1', 'a1', 'w1', 'p1', 'E1', 'G2', 'a2', 'w2', 'p2', 'E2', 'G3', 'a3')


class ModesPrinter(Node):
    def __init__(self, count):
        super().__init__('modes_printer')
        self.count, self.seen = count, 0
        self.create_subscription(Float64MultiArray, 'stance/modes', self.on_modes, 100)

    def on_modes(self, msg):
        # each dim: label = field name, size = number of values, stride = offset in data
        fields = {d.label: msg.data[d.stride] for d in msg.layout.dim if d.size == 1}
        values = ' '.join(f'{p}={fields[p]:.4g}' for p in PARAMS)
        print(f"stance {int(fields['index'])} t={fields['touchdown_s']:.3f}s "
              f"nrmse={fields['nrmse_pct']:.2f}% {values}", flush=True)
        self.seen += 1


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument('--count', type=int, default=0, help='exit after N stances (0 = never)')
    args, ros_args = parser.parse_known_args()
    rclpy.init(args=ros_args)
    node = ModesPrinter(args.count)
    try:
        while rclpy.ok() and (args.count == 0 or node.seen < args.count):
            rclpy.spin_once(node, timeout_sec=0.5)
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    finally:
        node.destroy_node()
        rclpy.try_shutdown()


if __name__ == '__main__':
    main()
