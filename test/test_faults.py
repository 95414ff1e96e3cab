"""Faults of the graph and bad parameters, with real node processes."""
import re
import signal
import subprocess
import sys
import time

import pytest
from rosbags.highlevel import AnyReader
from rosbags.typesys import get_typestore
from rosbags.typesys import Stores

from grf_modal.io.bag_repair import repair_bag
from grf_modal.ros.procs import Graph
from grf_modal.ros.procs import ROOT
from grf_modal.ros.procs import ros_env
from grf_modal.ros.procs import wait_graph


def run_node(tmp_path, node, *args):
    return subprocess.run([sys.executable, '-m', f'grf_modal.nodes.{node}', '--ros-args',
                           *args], env=ros_env(tmp_path), capture_output=True, text=True,
                          timeout=60)


@pytest.mark.parametrize('node, args, message', [
    ('segmenter', ['--params-file', str(ROOT / 'test' / 'data' / 'bad_segmenter.yaml')],
     'touchdown must be > 0'),
    ('segmenter', ['-p', 'liftoff:=100.0'], 'liftoff must be > 0 and < touchdown'),
    ('player', ['-p', 'rate:=-1.0'], 'rate must be >= 0'),
    ('player', ['-p', 'file:=/no/such.csv'], 'file: /no/such.csv: no such file'),
    ('decomposer', ['-p', 'method:=magic'], 'method must be one of joint, stagewise'),
    ('simulator', ['-p', 'model:=nope'], 'model must be one of'),
    ('simulator', ['-p', 'mode:=runner', '-p', 'step_frequency_hz:=5.0'], 'leaves no flight'),
    ('recorder', ['-p', 'flush_period_s:=0.0'], 'flush_period_s must be in (0, 1]'),
    ('bag_player', ['-p', 'bag:=/no/such/bag'], 'cannot open bag'),
    ('segmenter', ['-p', 'touchdown:=abc'], 'touchdown must be a float'),
    ('decomposer', ['-p', f'profile:={ROOT / "README.md"}'], 'not a readable JSON file'),
    ('decomposer', ['-p', 'profile:=/no/such.json'], 'profile /no/such.json: not a readable'),
])
def test_invalid_parameter_at_start_exits_2_naming_it(tmp_path, node, args, message):
    out = run_node(tmp_path, node, *args)
    assert out.returncode == 2, out.stderr
    assert message in out.stderr
    assert 'Traceback' not in out.stderr


def test_run_time_set_is_validated_and_the_old_value_kept(tmp_path):
    g = Graph(tmp_path)
    try:
        g.start('segmenter')
        g.wait_for_log('segmenter', 'segmenting')

        def set_param(name, value):
            return subprocess.run([sys.executable, '-m', 'grf_modal.ros.param_set', '/segmenter',
                                   name, value], env=g.env, capture_output=True, text=True,
                                  timeout=30)
        bad = set_param('touchdown', '-3.0')              # outside the descriptor's range
        assert bad.returncode == 1 and 'touchdown out of range' in bad.stdout
        zero = set_param('touchdown', '0.0')              # on its edge, refused by the rule
        assert zero.returncode == 1 and 'touchdown must be > 0' in zero.stdout
        ok = set_param('touchdown', '80.0')
        assert ok.returncode == 0, ok.stdout + ok.stderr
        worse = set_param('liftoff', '90.0')          # > the touchdown just set
        assert worse.returncode == 1 and 'liftoff must be > 0 and < touchdown' in worse.stdout
    finally:
        g.close()


def test_parameters_show_their_unit_rule_and_range_as_ros_param_describe_does(tmp_path):
    g = Graph(tmp_path)
    try:
        g.start('segmenter')
        g.wait_for_log('segmenter', 'segmenting')
        out = subprocess.run([sys.executable, '-m', 'grf_modal.ros.param_describe',
                              '/segmenter', 'touchdown', 'noise_window', 'threshold_unit'],
                             env=g.env, capture_output=True, text=True, timeout=30)
    finally:
        g.close()
    assert out.returncode == 0, out.stderr
    blocks = out.stdout.split('Parameter name: ')[1:]
    touchdown, window, unit = blocks
    assert '(N, or BW); > 0' in touchdown and 'Min value: 0.0' in touchdown
    assert 'Max value: inf' in touchdown
    assert 'Constraints: >= 16' in window and 'Min value: 16' in window
    assert 'Constraints: one of N, BW' in unit and 'Min value' not in unit


BROKEN_NODE = """
import sys
from grf_modal.nodes.node import GrfNode
from grf_modal.nodes.node import run


class Broken(GrfNode):
    NAME = 'broken'

    def __init__(self):
        super().__init__('broken')
        self.create_timer(0.2, self._tick)

    def _tick(self):
        raise RuntimeError('a bug in a callback')


sys.exit(run(Broken))
"""


BROKEN_STREAM_NODE = """
import sys
from std_msgs.msg import Float64
from grf_modal.nodes.node import GrfNode
from grf_modal.nodes.node import run
from grf_modal.nodes.qos import stream_qos


class BrokenStream(GrfNode):
    NAME = 'broken_stream'

    def __init__(self):
        super().__init__('broken_stream')
        self.stream_subscription(Float64, 'numbers', self._on_batch, stream_qos(10))
        self.pub = self.create_publisher(Float64, 'numbers', stream_qos(10))
        self.create_timer(0.2, lambda: self.pub.publish(Float64(data=1.0)))

    def _on_batch(self, batch):
        raise RuntimeError(f'a bug in a stream callback ({len(batch)} message(s))')


sys.exit(run(BrokenStream))
"""


BROKEN_PACER_NODE = """
import sys
from geometry_msgs.msg import WrenchStamped
from grf_modal.nodes.node import GrfNode
from grf_modal.nodes.node import run
from grf_modal.nodes.players import SamplePlayer
from grf_modal.nodes.qos import stream_qos


class BrokenPacer(GrfNode):
    NAME = 'broken_pacer'

    def __init__(self):
        super().__init__('broken_pacer')
        self.pub = self.create_publisher(WrenchStamped, 'force_plate/wrench', stream_qos(10))
        self.samples = None
        self.create_timer(0.05, self._tick)

    def _tick(self):
        if self.samples is None:        # as the player makes it: from its timer
            self.samples = SamplePlayer(self, self.pub, self._samples, 1.0, 'force_plate')

    def _samples(self):
        yield 0.0, 1.0
        yield 0.001, 1.0
        raise RuntimeError('a bug in a recording reader')


sys.exit(run(BrokenPacer))
"""


@pytest.mark.parametrize('code,error,where', [
    (BROKEN_NODE, 'in a callback: RuntimeError: a bug in a callback', 'in _tick'),
    (BROKEN_STREAM_NODE, 'in its stream thread: RuntimeError: a bug in a stream callback',
     'in _on_batch'),
    (BROKEN_PACER_NODE, 'in its pacing thread: RuntimeError: a bug in a recording reader',
     'in _samples')], ids=['executor', 'stream_thread', 'pacing_thread'])
def test_an_exception_in_a_callback_ends_the_node_with_exit_code_1(tmp_path, code, error,
                                                                   where):
    """A callback of the executor, of the stream thread (grf_modal.nodes.stream: a
    high-rate subscription outside the executor) or of a player's pacing thread raises: the
    node logs the error with its traceback, closes in order (final counters) and exits 1,
    instead of sitting idle until stopped."""
    script = tmp_path / 'broken.py'
    script.write_text(code)
    g = Graph(tmp_path)
    try:
        g.start('broken', script=script)
        assert g.wait('broken', timeout=30) == 1, g.log('broken')
    finally:
        g.close()
    log = g.log('broken')
    assert f'stopped by an error {error}' in log
    assert where in log and 'counters:' in log


@pytest.mark.parametrize('node', ['player', 'simulator', 'bag_player'])
def test_ctrl_c_while_waiting_for_subscribers_ends_at_once(tmp_path, node):
    """A node told to wait for a subscriber that never comes logs what it waits for and keeps
    spinning: SIGINT ends it with exit code 0 well before its 15 s wait is over."""
    g = Graph(tmp_path)
    extra = {'bag_player': [f'bag:={ROOT / "bags" / "sample_treadmill_3s"}'],
             'simulator': ['mode:=runner']}.get(node, [])
    try:
        g.start(node, 'wait_for_subscribers:=1', *extra)
        g.wait_for_log(node, 'waiting for 1 subscriber(s)', timeout=20)
        start = time.monotonic()
        assert g.stop(node) == 0, g.log(node)
        assert time.monotonic() - start < 5.0
    finally:
        g.close()
    assert 'publishing' not in g.log(node)


HANGING_NODE = """
import sys
import time
from grf_modal.nodes.node import GrfNode
from grf_modal.nodes.node import run


class Hanging(GrfNode):
    NAME = 'hanging'

    def __init__(self):
        super().__init__('hanging')
        self.get_logger().info('up')

    def close(self):
        time.sleep(60)              # a close that never ends


sys.exit(run(Hanging))
"""


def test_a_node_that_does_not_stop_in_time_leaves_its_threads_stacks_in_its_log(tmp_path):
    """Graph.stop sends SIGUSR1 before it kills a node that outlived its SIGINT timeout: the
    node (faulthandler) writes every thread's stack to its log, so the hang can be read."""
    script = tmp_path / 'hanging.py'
    script.write_text(HANGING_NODE)
    g = Graph(tmp_path)
    try:
        g.start('hanging', script=script)
        g.wait_for_log('hanging', 'up', timeout=20)
        assert g.stop('hanging', timeout=2.0) == -signal.SIGKILL
    finally:
        g.close()
    log = g.log('hanging')
    assert 'Current thread' in log and 'in close' in log, log


def test_recorder_killed_loses_at_most_a_second_and_repair_opens_it(tmp_path):
    """SIGKILL once the segmenter has seen 12 stances (>= 3.9 s of 1 kHz data): after
    bag-repair the bag opens in rosbags and holds every sample from the first up to at most
    1 s before the kill, without a hole."""
    g = Graph(tmp_path)
    bag = tmp_path / 'killed'
    try:
        g.start('recorder', f'output:={bag}', 'topics:=["force_plate/wrench"]')
        g.start('segmenter')
        wait_graph(g.env, {'/force_plate/wrench': 2})
        g.start('player', 'wait_for_subscribers:=2')
        g.wait_for_log('segmenter', 'stance 12:', timeout=30)
        g.procs['recorder'].send_signal(signal.SIGKILL)
        g.procs['recorder'].wait(timeout=10)
        last = [x for x in g.log('segmenter').splitlines() if '[segmenter]: stance ' in x][-1]
        kill_data_s = float(re.search(r'stance \d+: [\d.]+-([\d.]+) s,', last).group(1))
        g.stop('player')
    finally:
        g.close()
    report = repair_bag(bag)
    store = get_typestore(Stores.ROS2_JAZZY)
    with AnyReader([bag], default_typestore=store) as reader:
        assert reader.message_count == report.messages
        data_t = [m.header.stamp.sec + m.header.stamp.nanosec * 1e-9
                  for m in (reader.deserialize(d, c.msgtype) for c, _, d in reader.messages())]
    assert data_t[0] == 0.0
    assert data_t[-1] >= kill_data_s - 1.0
    assert len(data_t) == round(data_t[-1] * 1000) + 1          # no hole


def test_recorder_stopped_with_sigterm_writes_a_complete_indexed_bag(tmp_path):
    g = Graph(tmp_path)
    bag = tmp_path / 'termed'
    try:
        g.start('recorder', f'output:={bag}', 'topics:=["force_plate/wrench"]')
        g.start('listener', script=ROOT / 'test' / 'data' / 'diagnostics_listener.py')
        wait_graph(g.env, {'/force_plate/wrench': 1, '/diagnostics': 1})
        g.start('simulator', 'mode:=runner', 'n_steps:=4', 'rate:=2.0', 'step_frequency_hz:=2.0',
                'wait_for_subscribers:=1')
        assert g.wait('simulator', timeout=60) == 0
        g.wait_for_count('listener', 'messages[/force_plate/wrench]', 2400)   # all recorded
        assert g.stop('recorder', sig=signal.SIGTERM) == 0
    finally:
        g.close()
    with AnyReader([bag], default_typestore=get_typestore(Stores.ROS2_JAZZY)) as reader:
        assert reader.message_count == 2400       # 0.2 s lead + 4 x 0.5 s + 0.2 s at 1 kHz
    assert repair_bag(bag).truncated is False


def test_bag_player_skips_foreign_types_and_replays_rosbag2_split_bags(tmp_path):
    g = Graph(tmp_path)
    try:
        g.start('bag_player', f'bag:={ROOT / "test/data/rosbag2/convert_b"}', 'rate:=0.0')
        assert g.wait('bag_player', timeout=30) == 0
        assert 'not installed' in g.log('bag_player')
        g.start('bag_player', f'bag:={ROOT / "test/data/rosbag2/wbag"}', 'rate:=0.0',
                name='split')
        assert g.wait('split', timeout=60) == 0
        assert 'finished: 6074 messages' in g.log('split')
    finally:
        g.close()


def faulty_csv(path):
    """The 3.2 s treadmill excerpt with NaN samples, a 5 MN glitch, and 3 lost samples, inside
    stances 3, 4 and 5 (of 9 full ones)."""
    lines = (ROOT / 'test' / 'data' / 'treadmill_3s.csv').read_text().splitlines()
    head, rows = lines[0], lines[1:]
    rows[1000] = rows[1000].split(',')[0] + ',nan,0,0'          # in stance 3
    rows[1001] = rows[1001].split(',')[0] + ',inf,0,0'
    rows[1380] = rows[1380].split(',')[0] + ',5e6,0,0'         # in stance 4
    del rows[1700:1703]                                        # a 3-sample gap in stance 5
    path.write_text('\n'.join([head] + rows) + '\n')
    return path


def test_nan_and_gaps_through_the_nodes_are_counted_and_nothing_valid_is_lost(tmp_path):
    g = Graph(tmp_path)
    try:
        g.start('segmenter', 'rate_hz:=1000.0')
        g.start('decomposer')
        g.start('listener', script=ROOT / 'test' / 'data' / 'diagnostics_listener.py')
        wait_graph(g.env, {'/force_plate/wrench': 1, '/stance/window': 1, '/diagnostics': 1})
        g.wait_for_matched('segmenter', 'stance/window', 1, timeout=20)
        g.start('player', f'file:={faulty_csv(tmp_path / "faulty.csv")}', 'rate:=2.0',
                'wait_for_subscribers:=1')
        assert g.wait('player', timeout=60) == 0, g.log('player')
        g.wait_for_log('decomposer', 'stance 9:', timeout=60)
        # /diagnostics itself (published every second) carries the counts, at level WARN
        g.wait_for_log('listener', 'rejected_out_of_range=1', timeout=15)
        diag = [x for x in g.log('listener').splitlines() if '/segmenter level=' in x][-1]
        assert 'level=1 ' in diag and 'rejected_non_finite=2' in diag
        assert g.stop('segmenter') == 0 and g.stop('decomposer') == 0
        seg = g.log('segmenter')
        assert 'rejected_non_finite=2' in seg and 'rejected_out_of_range=1' in seg
        assert seg.count('rejected_non_finite x') == 1             # logged once, counted twice
        assert 'gap_repaired' in seg and 'nan_dropped' in seg
        assert g.log('decomposer').count(': NRMSE') == 9        # every full stance fitted
    finally:
        g.close()


def recorded_modes(bag):
    """Stance indices of the stance/modes messages of a bag, in arrival order."""
    store = get_typestore(Stores.ROS2_JAZZY)
    with AnyReader([bag], default_typestore=store) as reader:
        conns = [c for c in reader.connections if c.topic == '/stance/modes']
        return [int(reader.deserialize(d, c.msgtype).data[0])
                for c, _, d in reader.messages(connections=conns)]


def test_decomposer_killed_and_restarted_fits_every_stance_once(tmp_path):
    """SIGKILL after 3 stances, 2 s down, restarted: the new decomposer fits what the
    segmenter's transient_local history holds, skips what its ledger says was published,
    and the recorded stance/modes hold every stance exactly once."""
    g = Graph(tmp_path)
    bag = tmp_path / 'modes'
    try:
        g.start('recorder', f'output:={bag}', 'topics:=["stance/modes"]')
        g.start('segmenter')
        g.start('decomposer')
        wait_graph(g.env, {'/force_plate/wrench': 1, '/stance/window': 1, '/stance/modes': 1})
        g.start('simulator', 'mode:=runner', 'n_steps:=24', 'step_frequency_hz:=2.0',
                'wait_for_subscribers:=1')
        g.wait_for_log('decomposer', 'stance 2:', timeout=30)
        g.procs['decomposer'].send_signal(signal.SIGKILL)
        g.procs['decomposer'].wait(timeout=10)
        g.wait_for_log('segmenter', 'stance 6:', timeout=30)   # stances go by with no decomposer
        g.start('decomposer', name='decomposer2')
        assert g.wait('simulator', timeout=60) == 0
        g.wait_for_log('decomposer2', 'stance 23:', timeout=60)
        assert 'stances already published' in g.log('decomposer2')
        assert g.stop('recorder', sig=signal.SIGTERM) == 0
    finally:
        g.close()
    assert sorted(recorded_modes(bag)) == list(range(24))


def test_decomposer_started_after_the_recording_fits_every_stance(tmp_path):
    """The whole trial played (at 3x) before a decomposer exists: it receives the 95 windows
    so far (the partial last one waits for the end of the stream) from the segmenter's
    history (depth 100) and fits all 94 whole stances."""
    g = Graph(tmp_path)
    try:
        g.start('segmenter')
        wait_graph(g.env, {'/force_plate/wrench': 1})
        g.start('player', 'wait_for_subscribers:=1', 'rate:=3.0')
        assert g.wait('player', timeout=60) == 0
        g.wait_for_log('segmenter', 'stance 94:', timeout=30)
        g.start('decomposer')
        g.wait_for_log('decomposer', 'stance 94:', timeout=120)
        assert g.stop('decomposer') == 0
        assert g.log('decomposer').count(': NRMSE') == 94
    finally:
        g.close()


def test_bag_player_delivers_a_burst_at_one_log_time_whole(tmp_path):
    """rosbag2's split bag: 6074 messages on 8 topics, 1728 log times, replayed at full speed
    to a subscriber of all 8 topics: every message arrives (acknowledged bursts)."""
    topics = [f'/{x * 3}' for x in 'ABCDEFGH']
    expected = {'/AAA': 804, '/BBB': 742, '/CCC': 742, '/DDD': 753, '/EEE': 804, '/FFF': 772,
                '/GGG': 731, '/HHH': 726}
    g = Graph(tmp_path)
    try:
        g.start('counter', script=ROOT / 'test' / 'data' / 'count_messages.py', args=topics)
        g.wait_for_log('counter', 'subscribed')
        g.start('bag_player', f'bag:={ROOT / "test/data/rosbag2/wbag"}', 'rate:=0.0',
                'wait_for_subscribers:=1')
        assert g.wait('bag_player', timeout=60) == 0, g.log('bag_player')
        assert g.stop('counter') == 0
        counts = {line.split()[1]: int(line.split()[2])
                  for line in g.log('counter').splitlines() if line.startswith('count ')}
    finally:
        g.close()
    assert counts == expected and sum(counts.values()) == 6074


def test_a_burst_does_not_slow_down_the_rest_of_the_replay(tmp_path):
    """1000 samples at one log time, then 3 s at 1 kHz, replayed in real time: the burst waits
    once for acknowledgements (Fast DDS acknowledges at the writer's heartbeat) and the
    replay's clock stands still meanwhile. Were the samples after it due at once to catch up, every
    500 of them would wait again (7 waits here, 63 s for 10 s of data)."""
    from grf_modal.io.bag_writer import BagWriter
    from grf_modal.io.wrench_cdr import pack
    bag = BagWriter(tmp_path / 'burst')
    bag.add_topic('/force_plate/wrench', 'geometry_msgs/msg/WrenchStamped')
    for i in range(4000):
        bag.write('/force_plate/wrench', pack(i * 1_000_000, 0.0, 'force_plate'),
                  1_000_000_000 + max(0, i - 999) * 1_000_000)
    bag.close()
    g = Graph(tmp_path)
    try:
        g.start('segmenter')
        wait_graph(g.env, {'/force_plate/wrench': 1})
        g.start('bag_player', f'bag:={tmp_path / "burst"}', 'wait_for_subscribers:=1')
        assert g.wait('bag_player', timeout=120) == 0, g.log('bag_player')
        assert g.stop('segmenter') == 0
        assert 'samples=4000' in g.log('segmenter')
    finally:
        g.close()
    waits = int(re.search(r'burst_ack_waits=(\d+)', g.log('bag_player')).group(1))
    assert 1 <= waits <= 3


def test_segmenter_started_mid_stream_resynchronises(tmp_path):
    """A segmenter that joins a running stream (the runner's 1 kHz stances, touchdown at
    0.2 + k x 0.5 s) finds every stance after it joined whole: 385 samples, its 20 N crossings
    on the runner's schedule to within half a sample. The stream runs until the segmenter has
    logged four stances, however long its start takes."""
    g = Graph(tmp_path)
    try:
        g.start('listener', script=ROOT / 'test' / 'data' / 'diagnostics_listener.py')
        wait_graph(g.env, {'/diagnostics': 1})
        g.start('simulator', 'mode:=runner', 'n_steps:=120', 'step_frequency_hz:=2.0')
        g.wait_for_count('listener', 'samples_out', 1000)     # join a running stream late
        g.start('segmenter')
        g.wait_for_log('segmenter', '[segmenter]: stance 3:', timeout=50)
        assert g.stop('simulator') == 0
        assert g.stop('segmenter') == 0
        lines = [x for x in g.log('segmenter').splitlines() if '[segmenter]: stance ' in x]
    finally:
        g.close()
    full = [x for x in lines if 'partial' not in x]
    assert len(full) >= 3
    assert all('385 samples' in x for x in full)
    for line in full:
        t0, t1 = map(float, re.search(r'stance \d+: ([\d.]+)-([\d.]+) s,', line).groups())
        k = round((t0 - 0.2001) / 0.5)
        assert k >= 2 and abs(t0 - (0.2001 + 0.5 * k)) < 5e-4 and abs(t1 - t0 - 0.3838) < 5e-4


def test_bag_player_replays_a_bag_the_recorder_is_still_writing(tmp_path):
    g = Graph(tmp_path)
    bag = tmp_path / 'live'
    try:
        g.start('recorder', f'output:={bag}', 'topics:=["force_plate/wrench"]',
                'flush_period_s:=0.2')
        g.start('listener', script=ROOT / 'test' / 'data' / 'diagnostics_listener.py')
        wait_graph(g.env, {'/force_plate/wrench': 1, '/diagnostics': 1})
        g.start('simulator', 'mode:=runner', 'n_steps:=20', 'step_frequency_hz:=2.0',
                'wait_for_subscribers:=1')
        g.wait_for_count('listener', 'messages[/force_plate/wrench]', 1500, timeout=30)
        g.start('bag_player', f'bag:={bag}', 'rate:=0.0', 'topics:=["/force_plate/wrench"]')
        assert g.wait('bag_player', timeout=60) == 0, g.log('bag_player')
        log = g.log('bag_player')
        assert 'from the MCAP records directly' in log
        replayed = int(log.split('finished: ')[1].split(' messages')[0])
        assert replayed > 500
        assert g.procs['recorder'].poll() is None                  # the recorder goes on
    finally:
        g.close()
