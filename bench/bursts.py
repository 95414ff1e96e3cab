"""A bag with bursts replayed in real time: its replay time against its duration.

A bag of --bursts bursts (1000 wrench samples at one log time, then 2 s at 1 kHz) is replayed
by the bag player to a segmenter over DDS in an isolated domain, with the shipped Fast DDS
profile (grf_modal/resources/fastdds_bag_player.xml: a 50 ms heartbeat) and, as the
baseline in the same run, with Fast DDS's defaults (a 3 s heartbeat): a burst waits for every
subscriber's acknowledgement past half the history. Printed: each replay's time over the
bag's duration, and the samples the segmenter counted.

    python bench/bursts.py [--bursts 3]
"""
import argparse
from pathlib import Path
import re
import sys
import tempfile

from grf_modal.io.bag_writer import BagWriter
from grf_modal.io.wrench_cdr import pack
from grf_modal.ros.procs import Graph
from grf_modal.ros.procs import wait_graph

BURST, AFTER = 1000, 2000      # samples at one log time, then samples at 1 kHz


def write_bag(path: Path, bursts: int) -> float:
    """Write the bag; give its duration (s, first to last log time)."""
    bag = BagWriter(path)
    bag.add_topic('/force_plate/wrench', 'geometry_msgs/msg/WrenchStamped')
    n = BURST + AFTER
    for b in range(bursts):
        for i in range(n):
            log_ms = b * AFTER + max(0, i - (BURST - 1))
            bag.write('/force_plate/wrench', pack((b * n + i) * 1_000_000, 0.0, 'force_plate'),
                      1_000_000_000 + log_ms * 1_000_000)
    bag.close()
    return (bursts * AFTER - 1) / 1000.0


def replay(tmp: Path, bag: Path, profile: bool) -> tuple[float, int]:
    """(the replay's seconds as the bag player logs them, samples the segmenter counted)."""
    g = Graph(tmp)
    try:
        g.start('segmenter')
        wait_graph(g.env, {'/force_plate/wrench': 1})
        if not profile:       # Fast DDS's defaults: an empty profiles file of the user's
            empty = tmp / 'empty.xml'
            empty.write_text('<?xml version="1.0" encoding="UTF-8" ?>\n<profiles xmlns='
                             '"http://www.eprosima.com/XMLSchemas/fastRTPS_Profiles"/>\n')
            g.env['FASTRTPS_DEFAULT_PROFILES_FILE'] = str(empty)
        g.start('bag_player', f'bag:={bag}', 'wait_for_subscribers:=1')
        g.wait('bag_player', timeout=300)
        g.stop('segmenter')
        seconds = float(re.search(r'finished: \d+ messages in ([\d.]+) s',
                                  g.log('bag_player')).group(1))
        samples = int(re.findall(r'samples=(\d+)', g.log('segmenter'))[-1])
        return seconds, samples
    finally:
        g.close()


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument('--bursts', type=int, default=3)
    args = ap.parse_args()
    with tempfile.TemporaryDirectory(prefix='grf_bench_bursts_') as tmp:
        tmp = Path(tmp)
        duration = write_bag(tmp / 'bursts', args.bursts)
        total = args.bursts * (BURST + AFTER)
        print(f'{args.bursts} bursts of {BURST} samples, {total} samples, {duration:.2f} s of '
              'log time')
        for name, profile in (('Fast DDS defaults (baseline)', False),
                              ('shipped profile', True)):
            seconds, samples = replay(tmp, tmp / 'bursts', profile)
            print(f'{name:30} replay {seconds:6.2f} s = {seconds / duration:.2f}x the '
                  f'duration; segmenter counted {samples} of {total} samples')
    return 0


if __name__ == '__main__':
    sys.exit(main())
