"""The Foxglove live view, checked with a plain WebSocket client speaking the Foxglove protocol
(subprotocol foxglove.sdk.v1: JSON serverInfo/advertise, subscribe, binary message frames)."""
import json
import re
import struct
import threading
import time

import pytest
from rosbags.typesys import get_typestore
from rosbags.typesys import Stores

from grf_modal.ros.procs import Graph
from grf_modal.ros.procs import ROOT
from grf_modal.ros.procs import wait_graph

websockets = pytest.importorskip('websockets.sync.client')
SHORT = ROOT / 'test' / 'data' / 'treadmill_3s.csv'          # 3200 samples, 9 stances


class Client:
    """A Foxglove WebSocket client: channels advertised, then every message of the ones
    subscribed, per topic, in a background thread."""

    def __init__(self, url, topics):
        self._connection = websockets.connect(url, subprotocols=['foxglove.sdk.v1'],
                                              open_timeout=10)
        self.ws = self._connection.__enter__()
        self.channels, self.messages = {}, {t: [] for t in topics}
        deadline = time.monotonic() + 15
        while not set(topics) <= {c['topic'] for c in self.channels.values()}:
            assert time.monotonic() < deadline, f'advertised: {self.channels}'
            msg = json.loads(self.ws.recv(timeout=10))
            if msg['op'] == 'advertise':
                self.channels.update({c['id']: c for c in msg['channels']})
        self.by_sub = {}
        subs = []
        for k, (cid, c) in enumerate(sorted(self.channels.items()), start=1):
            if c['topic'] in topics:
                subs.append({'id': k, 'channelId': cid})
                self.by_sub[k] = c['topic']
        self.ws.send(json.dumps({'op': 'subscribe', 'subscriptions': subs}))
        self.stop = False
        self.thread = threading.Thread(target=self._run, daemon=True)
        self.thread.start()

    def _run(self):
        while not self.stop:
            try:
                frame = self.ws.recv(timeout=0.5)
            except TimeoutError:
                continue
            except Exception:
                return
            if isinstance(frame, bytes) and frame[0] == 0x01:
                sub, _ = struct.unpack_from('<IQ', frame, 1)
                self.messages[self.by_sub[sub]].append(frame[13:])

    def close(self):
        self.stop = True
        self.thread.join(timeout=5)
        self._connection.__exit__(None, None, None)


def test_a_foxglove_client_sees_the_live_graph(tmp_path):
    """Channels advertised with ros2msg schemas and CDR encoding; >= 95 % of the wrench
    samples arrive at real time; stance/modes decode as Float64MultiArray (with an independent
    deserializer), /stance/values carries the same stances as named JSON values and
    /runner/values each foot's runner model after every stance."""
    g = Graph(tmp_path)
    topics = ['/force_plate/wrench', '/stance/modes', '/stance/values', '/runner/values']
    client = None
    try:
        g.start('foxglove', 'port:=0')
        g.wait_for_log('foxglove', 'Foxglove WebSocket server on', timeout=30)
        port = int(re.search(r'ws://127\.0\.0\.1:(\d+)', g.log('foxglove')).group(1))
        client = Client(f'ws://127.0.0.1:{port}', topics)
        c = {ch['topic']: ch for ch in client.channels.values()}
        assert c['/force_plate/wrench']['encoding'] == 'cdr'
        assert c['/force_plate/wrench']['schemaName'] == 'geometry_msgs/msg/WrenchStamped'
        assert c['/force_plate/wrench']['schemaEncoding'] == 'ros2msg'
        assert 'float64 z' in c['/force_plate/wrench']['schema']
        assert c['/stance/values']['encoding'] == 'json'
        g.start('decomposer')
        g.start('segmenter')
        wait_graph(g.env, {'/force_plate/wrench': 2, '/stance/window': 1,
                           '/stance/modes': 1})
        g.start('player', f'file:={SHORT}', 'wait_for_subscribers:=2')
        assert g.wait('player', timeout=60) == 0, g.log('player')
        g.wait_for_log('decomposer', 'stance 9:', timeout=30)      # the last; its revisions
        log = g.log('decomposer')                                   # are published with it
        published = log.count(': NRMSE') + log.count(' revised toward ')
        deadline = time.monotonic() + 30
        while time.monotonic() < deadline and not (
                len(client.messages['/stance/values']) == len(client.messages['/stance/modes'])
                == published and len(client.messages['/runner/values']) == 9):
            time.sleep(0.2)
    finally:
        if client is not None:
            client.close()
        g.close()
    wrench = client.messages['/force_plate/wrench']
    assert len(wrench) >= 0.95 * 3200
    store = get_typestore(Stores.ROS2_JAZZY)
    modes = [store.deserialize_cdr(m, 'std_msgs/msg/Float64MultiArray')
             for m in client.messages['/stance/modes']]
    values = [json.loads(v) for v in client.messages['/stance/values']]
    assert len(modes) == len(values) == published
    assert sorted({v['index'] for v in values}) == list(range(1, 10))
    for m, v in zip(modes, values):
        field = {d.label: m.data[d.stride] for d in m.layout.dim}
        assert v['index'] == int(field['index']) and v['revised'] == field['revised']
        assert v['fn2_hz'] == pytest.approx(field['fn2_hz'])
        assert v['nrmse_pct'] == pytest.approx(field['nrmse_pct']) and v['status'] == 'ok'
        assert v['contact_ms'] == pytest.approx(1e3 * (field['liftoff_s'] - field['touchdown_s']))
    runner = [json.loads(v) for v in client.messages['/runner/values']]
    assert [r['index'] for r in runner] == list(range(1, 10))
    feet = {v['index']: v['foot'] for v in values}
    for r in runner:
        assert r['foot'] == feet[r['index']]
        first = r['index'] == min(i for i, f in feet.items() if f == r['foot'])
        assert (r['order'] == 0) == first
        assert first or r['fn1_hz'] < r['fn2_hz']


def test_the_shipped_layout_shows_only_what_the_node_serves():
    """config/foxglove_layout.json: the measured, model and LPM force z on one plot, per-stance
    values and the runner's poles by name, diagnostics; every topic it names is one the node
    forwards or makes."""
    from grf_modal.nodes.foxglove import PIPELINE
    from grf_modal.nodes.foxglove import stance_values
    from grf_modal.nodes.foxglove import VALUES_TOPIC
    layout = json.loads((ROOT / 'config' / 'foxglove_layout.json').read_text())
    paths = [p['value'] for cfg in layout['configById'].values() for p in cfg.get('paths', [])]
    assert {'/force_plate/wrench.wrench.force.z', '/model/wrench.wrench.force.z',
            '/lpm/wrench.wrench.force.z'} <= set(paths)
    from grf_modal.io.schema import MODES_FIELDS
    from grf_modal.io.schema import RUNNER_MODES_FIELDS
    from grf_modal.nodes.foxglove import RUNNER_TOPIC
    names = set(stance_values({k: 1.0 for k in MODES_FIELDS} | {'status': 0.0}))
    for path in paths:
        topic, _, field = path.partition('.')
        topic = topic.split('{')[0]                  # a message path filter: {foot==1}
        assert topic in PIPELINE or topic in (VALUES_TOPIC, RUNNER_TOPIC)
        if topic == VALUES_TOPIC:
            assert field in names
        if topic == RUNNER_TOPIC:
            assert field in RUNNER_MODES_FIELDS
    assert any(k.startswith('DiagnosticSummary') for k in layout['configById'])
