"""foxglove: a Foxglove WebSocket server for a live view of the graph.

With foxglove-sdk, where a pip install of ROS has no foxglove_bridge.

Each topic is forwarded as a channel with its ros2msg schema and the CDR bytes as received
(raw subscriptions, no decoding: 2.5 kHz costs a copy, not a message object), so Foxglove's ROS
panels read them as from foxglove_bridge. A JSON channel, /stance/values, carries each stance's
named values (index, foot, contact, peaks, f_n, zeta, NRMSE, standard errors, the identified
two-mass LPM) for plot and table panels, and /runner/values each foot's runner poles (of
runner/modes). config/foxglove_layout.json lays them out.
"""
from __future__ import annotations

from dataclasses import dataclass
import math
import sys
import time

from std_msgs.msg import Float64MultiArray

from grf_modal.errors import ConfigError
from grf_modal.errors import GrfModalError
from grf_modal.model.identification import identified_row
from grf_modal.io.bag_writer import ros2msg_schema
from grf_modal.errors import CodecError
from grf_modal.io.codec import decode_runner_modes
from grf_modal.io.codec import status_name
from grf_modal.io.results import finite
from grf_modal.model.modal_model import ModalParams
from grf_modal.model.modal_model import PARAM_NAMES
from grf_modal.nodes.messages import array_dims
from grf_modal.nodes.messages import modes_of
from grf_modal.nodes.parameters import declare_config
from grf_modal.nodes.node import GrfNode
from grf_modal.nodes.messages import message_class
from grf_modal.nodes.qos import queued
from grf_modal.nodes.node import run
from grf_modal.nodes.qos import StanceSubscription
from grf_modal.nodes.qos import stream_qos
from grf_modal.params import check
from grf_modal.params import param
from grf_modal.fit.uncertainty import SE_NAMES

WRENCH = 'geometry_msgs/msg/WrenchStamped'
ARRAY = 'std_msgs/msg/Float64MultiArray'
PIPELINE = {'/force_plate/wrench': WRENCH, '/model/wrench': WRENCH, '/lpm/wrench': WRENCH,
            '/stance/window': ARRAY, '/stance/modes': ARRAY, '/lpm/comparison': ARRAY,
            '/runner/modes': ARRAY, '/diagnostics': 'diagnostic_msgs/msg/DiagnosticArray'}
VALUES_TOPIC = '/stance/values'
RUNNER_TOPIC = '/runner/values'
PER_STANCE = ('/stance/', '/runner/', '/lpm/comparison')
VALUE_NAMES = ('index', 'foot', 'touchdown_s', 'liftoff_s', 't0_s', 't1_s', 'offset_N',
               'nrmse_pct',
               'modes_used',
               'impact_peak_N', 'active_peak_N', 'loading_rate_N_per_s', 'fn1_hz', 'zeta1',
               'fn2_hz', 'zeta2', 'bic_margin', 'fit_ms', 'revised', *SE_NAMES)


@dataclass(frozen=True)
class FoxgloveConfig:
    address: str = param('127.0.0.1', 'interface the WebSocket server listens on (0.0.0.0 = '
                         'every interface)')
    port: int = param(8765, 'TCP port of the WebSocket server (0 = any free port, logged)',
                      min=0, max=65535)
    topics: tuple = param(tuple(PIPELINE), 'topics to forward (absolute names); ones outside '
                          'the pipeline are typed from the graph once they appear')
    qos_depth: int = param(1000, 'history depth of the stream subscriptions', min=1)

    def validate(self) -> FoxgloveConfig:
        check(self)
        if not self.topics or not all(t.startswith('/') for t in self.topics):
            raise ConfigError(f'topics must be absolute topic names, got {list(self.topics)}')
        return self


def stance_values(m: dict) -> dict:
    """Return the named per-stance values of a decoded stance/modes message (NaN as null)."""
    out = {k: m[k] for k in VALUE_NAMES}
    out['contact_ms'] = 1e3 * (m['liftoff_s'] - m['touchdown_s'])
    out['status'] = status_name(m['status'])
    params = ModalParams.from_array([m[k] for k in PARAM_NAMES]) if math.isfinite(m['G1']) \
        else None
    # a message recorded before mode selection existed has no modes_used: all three
    modes = int(m['modes_used']) if math.isfinite(m['modes_used']) else 3
    out.update(identified_row(params, modes))
    for k in ('index', 'foot', 'modes_used'):
        out[k] = int(out[k]) if math.isfinite(out[k]) else out[k]
    return finite(out)


def runner_values(m: dict) -> dict:
    """Return the named values of a decoded runner/modes message (NaN as null)."""
    return finite({k: int(v) if k in ('foot', 'index', 'order', 'n_stances') else v
                   for k, v in m.items()})


class Foxglove(GrfNode):
    NAME = 'foxglove'

    def __init__(self):
        super().__init__('foxglove')
        import foxglove
        self.fg = foxglove
        self.config = cfg = declare_config(self, FoxgloveConfig)
        try:
            self.server = foxglove.start_server(name='grf_modal', host=cfg.address,
                                                port=cfg.port)
        except Exception as exc:       # the SDK's own error for a busy or refused port
            raise ConfigError(f'port: cannot serve on {cfg.address}:{cfg.port} ({exc})') \
                from None
        self.channels, self.subs = {}, {}
        self.values = foxglove.Channel(VALUES_TOPIC, message_encoding='json')
        self.runner_values = foxglove.Channel(RUNNER_TOPIC, message_encoding='json')
        for topic in cfg.topics:
            if topic in PIPELINE:
                self._forward(topic, PIPELINE[topic])
        self.create_timer(1.0, self._discover)
        self.get_logger().info(
            f'Foxglove WebSocket server on ws://{cfg.address}:{self.server.port} forwarding '
            f'{sorted(self.channels)}, {VALUES_TOPIC} and {RUNNER_TOPIC}; open it in Foxglove '
            f'(Open connection > Foxglove WebSocket) with config/foxglove_layout.json')

    def _discover(self):
        """Type the configured topics outside the pipeline from the graph, once they appear."""
        wanted = set(self.config.topics) - set(self.channels)
        for topic, types in self.get_topic_names_and_types():
            if topic in wanted and types:
                self._forward(topic, types[0])

    def _forward(self, topic: str, msgtype: str):
        try:
            schema = self.fg.Schema(name=msgtype, encoding='ros2msg',
                                    data=ros2msg_schema(msgtype))
            cls = message_class(msgtype)
        except (ValueError, GrfModalError) as exc:     # an unknown or uninstalled type
            self.diagnostics.reject('unknown_type', f'{topic}: {exc}')
            self.channels[topic] = None
            return
        channel = self.fg.Channel(topic, message_encoding='cdr', schema=schema)
        self.channels[topic] = channel

        def forward(msg: bytes, now: int):
            channel.log(msg, log_time=now)
            self.diagnostics.count(f'forwarded[{topic}]')
            if topic == '/stance/modes':
                self._values(msg, now)
            elif topic == '/runner/modes':
                self._runner_values(msg, now)

        def on_sample(data: bytes):       # a stream: what is queued too, in one callback
            now = time.time_ns()
            for msg in (data, *queued(self.subs[topic])):
                forward(msg, now)
        if topic.startswith(PER_STANCE):
            self.subs[topic] = StanceSubscription(self, cls, topic,
                                                  lambda data: forward(data, time.time_ns()),
                                                  raw=True)
        else:
            self.subs[topic] = self.create_subscription(
                cls, topic, on_sample, stream_qos(self.config.qos_depth), raw=True)

    def _values(self, data: bytes, now: int):
        from rclpy.serialization import deserialize_message
        msg = deserialize_message(data, Float64MultiArray)
        m = modes_of(self, msg)
        if m is not None:
            self.values.log(stance_values(m), log_time=now)

    def _runner_values(self, data: bytes, now: int):
        from rclpy.serialization import deserialize_message
        msg = deserialize_message(data, Float64MultiArray)
        try:
            m = decode_runner_modes(array_dims(msg), msg.data)
        except CodecError as exc:
            self.diagnostics.reject('malformed_runner_modes', str(exc))
            return
        self.runner_values.log(runner_values(m), log_time=now)

    def close(self):
        self.server.stop()


def main(args=None):
    sys.exit(run(Foxglove, args))


if __name__ == '__main__':
    main()
