"""Bags without ROS: our writer read back by mcap and rosbags, rosbag2's own bags, truncation,
garbage and repair."""
import shutil
import threading
import time

from mcap.reader import make_reader
from mcap_ros2.decoder import DecoderFactory
import pytest
from rosbags.highlevel import AnyReader
from rosbags.typesys import get_typestore
from rosbags.typesys import Stores
import yaml

from grf_modal.errors import BagError
from grf_modal.io.bag_reader import iter_raw
from grf_modal.io.bag_reader import RawBag
from grf_modal.io.bag_reader import read_wrench_bag
from grf_modal.io.bag_repair import repair_bag
from grf_modal.io.bag_writer import BagWriter
from grf_modal.io.bag_writer import BagWriterThread
from grf_modal.ros.procs import ROOT

STORE = get_typestore(Stores.ROS2_JAZZY)
ROSBAG2 = ROOT / 'test' / 'data' / 'rosbag2'
Wrench = STORE.types['geometry_msgs/msg/WrenchStamped']
Header = STORE.types['std_msgs/msg/Header']
Time = STORE.types['builtin_interfaces/msg/Time']
Vec = STORE.types['geometry_msgs/msg/Vector3']
WrenchT = STORE.types['geometry_msgs/msg/Wrench']


def read_raw(path):
    """(every record of the bag, its warnings)."""
    bag = RawBag(path)
    return list(bag), bag.warnings


def cdr_wrench(i: int) -> bytes:
    msg = Wrench(header=Header(stamp=Time(sec=i // 1000, nanosec=(i % 1000) * 1_000_000),
                               frame_id='force_plate'),
                 wrench=WrenchT(force=Vec(x=0.0, y=0.0, z=float(i)),
                                torque=Vec(x=0.0, y=0.0, z=0.0)))
    return bytes(STORE.serialize_cdr(msg, 'geometry_msgs/msg/WrenchStamped'))


def write(path, n, close=True):
    w = BagWriter(path, flush_period_s=1e9)
    w.add_topic('/force_plate/wrench', 'geometry_msgs/msg/WrenchStamped')
    for i in range(n):
        w.write('/force_plate/wrench', cdr_wrench(i), 1_000_000 * i + 1)
    if close:
        w.close()
    return w


def test_written_bag_is_read_by_mcap_and_by_rosbags(tmp_path):
    write(tmp_path / 'b', 500)
    with (tmp_path / 'b' / 'b_0.mcap').open('rb') as fh:
        msgs = [m for _, _, _, m in make_reader(
            fh, decoder_factories=[DecoderFactory()]).iter_decoded_messages()]
    assert [m.wrench.force.z for m in msgs] == [float(i) for i in range(500)]
    rec = read_wrench_bag(tmp_path / 'b')
    assert rec.fz.tolist() == [float(i) for i in range(500)]
    meta = yaml.safe_load((tmp_path / 'b' / 'metadata.yaml').read_text())
    assert meta['rosbag2_bagfile_information']['message_count'] == 500


def test_existing_output_is_refused(tmp_path):
    (tmp_path / 'b').mkdir()
    with pytest.raises(BagError, match='exists'):
        BagWriter(tmp_path / 'b')


def test_unflushed_killed_bag_is_repaired_up_to_the_last_flush(tmp_path):
    """A writer that dies after flush() keeps everything flushed; repair rebuilds the index."""
    w = write(tmp_path / 'k', 300, close=False)
    w.flush()
    for i in range(300, 350):                    # written but never flushed: lost
        w.write('/force_plate/wrench', cdr_wrench(i), 1_000_000 * i + 1)
    shutil.copy(tmp_path / 'k' / 'k_0.mcap', tmp_path / 'copy.mcap')   # the file as killed
    (tmp_path / 'k2').mkdir()
    shutil.move(tmp_path / 'copy.mcap', tmp_path / 'k2' / 'k2_0.mcap')
    with pytest.raises(BagError, match='bag-repair'):
        list(iter_raw(tmp_path / 'k2'))
    report = repair_bag(tmp_path / 'k2')
    assert report.truncated and report.messages == 300
    with AnyReader([tmp_path / 'k2'], default_typestore=STORE) as reader:
        assert reader.message_count == 300


def test_truncated_mid_chunk_and_garbage_after_footer(tmp_path):
    write(tmp_path / 't', 20000)                 # several 256 KiB chunks
    path = tmp_path / 't' / 't_0.mcap'
    data = path.read_bytes()
    path.write_bytes(data[: len(data) // 2])
    rep = repair_bag(tmp_path / 't')
    assert rep.truncated and 5000 < rep.messages < 15000
    write(tmp_path / 'g', 100)
    gpath = tmp_path / 'g' / 'g_0.mcap'
    gpath.write_bytes(gpath.read_bytes() + b'garbage after the footer')
    assert repair_bag(tmp_path / 'g').messages == 100


def test_bag_without_metadata_is_repaired(tmp_path):
    write(tmp_path / 'm', 50)
    (tmp_path / 'm' / 'metadata.yaml').unlink()
    with pytest.raises(BagError):
        list(iter_raw(tmp_path / 'm'))
    assert repair_bag(tmp_path / 'm').messages == 50
    assert len(list(iter_raw(tmp_path / 'm'))) == 50


def test_rosbag2_split_bag_is_read_in_full():
    """rosbag2's own 5-file split bag: 6074 std_msgs/String in 8 topics."""
    msgs = list(iter_raw(ROSBAG2 / 'wbag'))
    assert len(msgs) == 6074
    assert len({m[0] for m in msgs}) == 8
    assert [m[2] for m in msgs] == sorted(m[2] for m in msgs)


def test_rosbag2_bag_with_foreign_types_lists_them():
    msgs = list(iter_raw(ROSBAG2 / 'convert_b'))
    assert {m[1] for m in msgs} == {'test_msgs/msg/Strings', 'test_msgs/msg/Empty'}
    assert len(msgs) == 75


class StalledDisk(BagWriter):
    """A BagWriter whose first write blocks until released (a disk that stalls)."""

    def __post_init__(self):
        super().__post_init__()
        self.release = threading.Event()
        self.stalled = threading.Event()

    def write(self, topic, data, log_time_ns):
        self.stalled.set()
        assert self.release.wait(30), 'the test never released the disk'
        super().write(topic, data, log_time_ns)


def stalled_thread(path, max_queued=100_000):
    bag = StalledDisk(path, flush_period_s=1e9)
    writer = BagWriterThread(bag, max_queued=max_queued)
    writer.add_topic('/force_plate/wrench', 'geometry_msgs/msg/WrenchStamped')
    errors = []
    writer.start(errors.append)
    return bag, writer, errors


def test_a_stalled_disk_holds_the_writer_thread_and_loses_nothing(tmp_path):
    """While the disk stalls, put() returns at once (the caller is the thread that takes the
    messages from the middleware); once released, every message is in the bag, in order."""
    bag, writer, errors = stalled_thread(tmp_path / 's')
    assert writer.put('/force_plate/wrench', [(cdr_wrench(0), 1)])
    assert bag.stalled.wait(10)
    for i in range(1, 5000, 10):            # batches of 10, as the stream thread hands them
        assert writer.put('/force_plate/wrench',
                          [(cdr_wrench(j), 1_000_000 * j + 1) for j in range(i, i + 10)])
    assert not bag.release.is_set()         # every put returned while the disk stalled
    bag.release.set()
    assert writer.close(10) and errors == []
    assert read_wrench_bag(tmp_path / 's').fz.tolist() == [float(i) for i in range(5001)]


def test_more_than_max_queued_waiting_for_the_disk_are_dropped_and_counted(tmp_path):
    bag, writer, errors = stalled_thread(tmp_path / 'q', max_queued=100)
    assert writer.put('/force_plate/wrench', [(cdr_wrench(0), 1)])
    assert bag.stalled.wait(10)             # the first message is being written
    batches = [[(cdr_wrench(j), 1_000_000 * j + 1) for j in range(i, i + 30)]
               for i in range(1, 151, 30)]
    assert [writer.put('/force_plate/wrench', b) for b in batches] == [True] * 3 + [False] * 2
    assert writer.dropped == 60
    bag.release.set()
    assert writer.close(10) and errors == []
    assert writer.counts() == {'/force_plate/wrench': 91}


def test_an_error_while_writing_is_reported_and_the_bag_still_closes(tmp_path):
    bag, writer, errors = stalled_thread(tmp_path / 'e')
    bag.release.set()
    assert writer.put('/force_plate/wrench', [(cdr_wrench(0), 1)])
    assert writer.put('/unregistered', [(b'x', 2)])
    assert writer.close(10)
    assert len(errors) == 1 and 'in its bag writer: KeyError' in errors[0]
    assert read_wrench_bag(tmp_path / 'e').fz.tolist() == [0.0]


def test_an_idle_writer_thread_flushes_what_it_wrote(tmp_path):
    """No further message comes: the thread still flushes within flush_period_s, so a kill
    loses at most that."""
    writer = BagWriterThread(BagWriter(tmp_path / 'i', flush_period_s=0.05))
    writer.add_topic('/force_plate/wrench', 'geometry_msgs/msg/WrenchStamped')
    errors = []
    writer.start(errors.append)
    writer.put('/force_plate/wrench', [(cdr_wrench(i), 1_000_000 * i + 1) for i in range(20)])
    deadline = time.monotonic() + 10
    while len(read_raw(tmp_path / 'i')[0]) < 20 and time.monotonic() < deadline:
        time.sleep(0.02)
    assert len(read_raw(tmp_path / 'i')[0]) == 20
    assert writer.close(10) and errors == []


def test_empty_bag(tmp_path):
    write(tmp_path / 'e', 0)
    assert list(iter_raw(tmp_path / 'e')) == []


def test_bag_still_being_written_is_read_up_to_its_last_flush(tmp_path):
    w = write(tmp_path / 'live', 400, close=False)
    w.flush()
    records, warnings = read_raw(tmp_path / 'live')
    assert len(records) == 400
    assert 'read 400 messages from the MCAP records directly' in warnings[0]
    w.close()
    assert read_raw(tmp_path / 'live') == (list(iter_raw(tmp_path / 'live')), [])


def test_metadata_that_disagrees_with_the_mcap_gives_a_warning_not_silence(tmp_path):
    write(tmp_path / 'q', 120)
    meta = tmp_path / 'q' / 'metadata.yaml'
    meta.write_text(meta.read_text().replace('/force_plate/wrench', '/something/else'))
    assert list(iter_raw(tmp_path / 'q')) == []          # what rosbags alone does
    records, warnings = read_raw(tmp_path / 'q')
    assert len(records) == 120 and 'disagree' in warnings[0]


def test_a_reader_error_holding_a_schema_becomes_a_one_line_warning():
    from grf_modal.io.bag_reader import one_line
    schema = 'could not parse msgdef\n' + '\n'.join(f'float64 field_{i}' for i in range(300))
    text = one_line(schema)
    assert '\n' not in text and len(text) <= 160
    assert text.startswith('could not parse msgdef') and '(+300 more lines)' in text
    assert one_line('x' * 500).endswith('...') and len(one_line('x' * 500)) == 160


def test_bag_info_lists_topics_whose_schema_no_reader_parses(tmp_path):
    """A bag with a message definition rosbags cannot parse (a service-event type with a
    garbled, 300-line definition): bag-info lists every topic and count, warnings one line."""
    import subprocess
    import sys
    from mcap.writer import Writer
    bag = tmp_path / 'odd'
    bag.mkdir()
    with (bag / 'odd_0.mcap').open('wb') as fh:
        w = Writer(fh)
        w.start(profile='ros2', library='test')
        odd = w.register_schema('weird_msgs/srv/Odd_Event', 'ros2msg', b'not ::: a definition\n'
                                + b'\n'.join(b'float64 f%d' % i for i in range(300)))
        text = w.register_schema('std_msgs/msg/String', 'ros2msg', b'string data')
        channels = (w.register_channel('/odd/_service_event', 'cdr', odd),
                    w.register_channel('/chatter', 'cdr', text))
        for i in range(10):
            for c in channels:
                w.add_message(c, i * 1000 + c, b'\x00\x01\x00\x00\x01\x00\x00\x00\x00', i)
        w.finish()
    for step in ('bag-repair', 'bag-info'):        # without, then with a metadata.yaml
        out = subprocess.run([sys.executable, '-m', 'grf_modal.cli', 'bag-info', str(bag)],
                             capture_output=True, text=True, timeout=120)
        assert out.returncode == 0, out.stderr
        assert '/odd/_service_event' in out.stdout and '/chatter' in out.stdout
        assert out.stdout.count(' 10\n') == 2 and len(out.stderr.splitlines()) <= 1
        subprocess.run([sys.executable, '-m', 'grf_modal.cli', step, str(bag)],
                       capture_output=True, timeout=120, check=True)
