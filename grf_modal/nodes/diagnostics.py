"""The counters every node publishes on /diagnostics and logs."""
from __future__ import annotations


from diagnostic_msgs.msg import DiagnosticArray
from diagnostic_msgs.msg import DiagnosticStatus
from diagnostic_msgs.msg import KeyValue


LOG_EVERY = 1000        # a rejection reason is logged at its first and every 1000th count


class Diagnostics:
    """Counters published on /diagnostics (DiagnosticArray) every period_s."""

    def __init__(self, node, period_s: float = 1.0):
        self.node = node
        self.counters: dict[str, float] = {}
        self._pub = node.create_publisher(DiagnosticArray, '/diagnostics', 10)
        self._timer = node.create_timer(period_s, self.publish)
        self._logged: dict[str, float] = {}

    def count(self, key: str, n: float = 1) -> None:
        self.counters[key] = self.counters.get(key, 0) + n

    def reject(self, reason: str, detail: str = '') -> None:
        """Count a rejection and log it by the policy of _log."""
        key = f'rejected_{reason}'
        self.count(key)
        self._log(key, self.counters[key], detail)

    def watch(self, counters) -> None:
        """Log the rejections a science-core object counted in its own counters.

        The keys rejected_* and stream_restarts, by the policy of _log; call it after
        feeding the object.
        """
        for key, n in counters.items():
            if key.startswith('rejected') or key == 'stream_restarts':
                self._log(key, n, 'counted in /diagnostics')

    def _log(self, key: str, n: float, detail: str) -> None:
        """Log a rejection: the first of each reason, then once per LOG_EVERY more.

        The logging policy of every rejection: the first of each reason, then once per
        LOG_EVERY more (a line per bad sample would flood the log at 2.5 kHz).
        """
        last = self._logged.get(key, 0)
        if n > last and (last == 0 or n // LOG_EVERY > last // LOG_EVERY):
            self.node.get_logger().warning(f'{key} x{int(n)}: {detail}')
        self._logged[key] = n

    def publish(self) -> None:
        values = dict(self.counters)
        values.update(self.node.diagnostic_values())
        status = DiagnosticStatus(
            level=DiagnosticStatus.WARN if any(k.startswith('rejected') and v
                                               for k, v in values.items())
            else DiagnosticStatus.OK,
            name=f'grf_modal: {self.node.get_fully_qualified_name()}',
            message='running', hardware_id='force_plate',
            values=[KeyValue(key=k, value=f'{v:g}' if isinstance(v, (int, float)) else str(v))
                    for k, v in sorted(values.items())])
        msg = DiagnosticArray(status=[status])
        msg.header.stamp = self.node.get_clock().now().to_msg()
        self._pub.publish(msg)
