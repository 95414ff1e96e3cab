"""Measure the latency from a stance's liftoff sample (its arrival on force_plate/wrench) to
its stance/modes message, both as received by this process; prints one line per stance."""
import signal

import rclpy
from geometry_msgs.msg import WrenchStamped
from rclpy.qos import QoSProfile
from rclpy.signals import SignalHandlerOptions
from std_msgs.msg import Float64MultiArray


def main():
    rclpy.init(signal_handler_options=SignalHandlerOptions.NO)
    node = rclpy.create_node('latency_probe')
    arrival = {}
    clock = node.get_clock()

    def on_wrench(msg):
        ns = msg.header.stamp.sec * 1_000_000_000 + msg.header.stamp.nanosec
        arrival[ns] = clock.now().nanoseconds

    def on_modes(msg):
        now = clock.now().nanoseconds
        f = {d.label: msg.data[d.stride] for d in msg.layout.dim if d.size == 1}
        key = int(round(f['liftoff_s'] * 1e9))
        if key in arrival:
            print(f'latency_ms={(now - arrival[key]) * 1e-6:.3f} fit_ms={f["fit_ms"]:.3f}',
                  flush=True)

    node.create_subscription(WrenchStamped, 'force_plate/wrench', on_wrench,
                             QoSProfile(depth=1000))
    node.create_subscription(Float64MultiArray, 'stance/modes', on_modes, 100)
    stop = [False]
    signal.signal(signal.SIGINT, lambda *_: stop.__setitem__(0, True))
    while not stop[0]:
        rclpy.spin_once(node, timeout_sec=0.05)
    node.destroy_node()
    rclpy.try_shutdown()


if __name__ == '__main__':
    main()
