#!/usr/bin/env python3
"""Print one row per stance/modes message: the plain-rclpy script to copy.

    python examples/print_modes.py [--count N] [--raw]

Decodes the self-describing Float64MultiArray by its dim labels (see README, "Message layouts"):
stance, foot, touchdown, contact time, impact and active peaks, mode frequencies, mode 2's
damping ratio and the runner pole it holds (mode2_pole), modes used, NRMSE and fit time; --raw
prints the 12 parameters instead.
"""
import argparse

import rclpy
from rclpy.executors import ExternalShutdownException
from rclpy.node import Node
from std_msgs.msg import Float64MultiArray

PARAMS = ('G1', 'a1', 'w1', 'p1', 'E1', 'G2', 'a2', 'w2', 'p2', 'E2', 'G3', 'a3')
# (header, field, format, scale)
COLUMNS = (('stance', 'index', '{:>6.0f}', 1), ('foot', 'foot', '{:>4.0f}', 1),
           ('touchdown_s', 'touchdown_s', '{:>11.3f}', 1),
           ('contact_ms', 'contact_s', '{:>10.1f}', 1e3),
           ('impact_N', 'impact_peak_N', '{:>8.0f}', 1),
           ('active_N', 'active_peak_N', '{:>8.0f}', 1),
           ('fn1_hz', 'fn1_hz', '{:>6.2f}', 1), ('fn2_hz', 'fn2_hz', '{:>6.1f}', 1),
           ('zeta2', 'zeta2', '{:>5.2f}', 1), ('pole', 'mode2_pole', '{:>4.0f}', 1),
           ('modes', 'modes_used', '{:>5.0f}', 1),
           ('nrmse_pct', 'nrmse_pct', '{:>9.2f}', 1), ('fit_ms', 'fit_ms', '{:>6.1f}', 1),
           ('rev', 'revised', '{:>3.0f}', 1))
HEADER = ' '.join(f'{h:>{len(fmt.format(0))}}' for h, _, fmt, _ in COLUMNS)


class ModesPrinter(Node):
    def __init__(self, count, raw):
        super().__init__('modes_printer')
        self.count, self.raw, self.seen, self.printed = count, raw, set(), 0
        self.create_subscription(Float64MultiArray, 'stance/modes', self.on_modes, 100)

    def on_modes(self, msg):
        # each dim: label = field name, size = number of values, stride = offset in data
        fields = {d.label: msg.data[d.stride] for d in msg.layout.dim if d.size == 1}
        if self.raw:
            values = ' '.join(f'{p}={fields[p]:.4g}' for p in PARAMS)
            print(f"stance {int(fields['index'])} t={fields['touchdown_s']:.3f}s "
                  f"nrmse={fields['nrmse_pct']:.2f}% {values}", flush=True)
        else:
            if self.printed == 0:
                print(HEADER, flush=True)
            print(' '.join(fmt.format(fields.get(key, float('nan')) * scale)
                           for _, key, fmt, scale in COLUMNS), flush=True)
        self.printed += 1
        self.seen.add(int(fields['index']))        # a revised stance (rev 1) comes again


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument('--count', type=int, default=0, help='exit after N stances (0 = never)')
    parser.add_argument('--raw', action='store_true', help='the 12 parameters instead')
    args, ros_args = parser.parse_known_args()
    rclpy.init(args=ros_args)
    node = ModesPrinter(args.count, args.raw)
    try:
        while rclpy.ok() and (args.count == 0 or len(node.seen) < args.count):
            rclpy.spin_once(node, timeout_sec=0.5)
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    finally:
        node.destroy_node()
        rclpy.try_shutdown()


if __name__ == '__main__':
    main()
