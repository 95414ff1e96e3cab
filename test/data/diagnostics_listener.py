"""Print every /diagnostics status a plain rclpy subscriber receives, one line each:
`diag <name> level=<level> key=value ...` (used by test_faults.py)."""
import signal

from diagnostic_msgs.msg import DiagnosticArray
import rclpy
from rclpy.signals import SignalHandlerOptions


def main():
    rclpy.init(signal_handler_options=SignalHandlerOptions.NO)
    node = rclpy.create_node('diagnostics_listener')

    def on_diagnostics(msg):
        for status in msg.status:
            values = ' '.join(f'{kv.key}={kv.value}' for kv in status.values)
            print(f'diag {status.name} level={status.level[0]} {values}', flush=True)

    node.create_subscription(DiagnosticArray, '/diagnostics', on_diagnostics, 10)
    stop = [False]
    signal.signal(signal.SIGINT, lambda *_: stop.__setitem__(0, True))
    while not stop[0]:
        rclpy.spin_once(node, timeout_sec=0.05)
    node.destroy_node()
    rclpy.try_shutdown()


if __name__ == '__main__':
    main()
