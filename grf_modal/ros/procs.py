"""Launch-free process management: isolated ROS environments and node processes.

Used by the demo and the multi-process tests; no rclpy here.
"""
from __future__ import annotations

import fcntl
import itertools
import os
from pathlib import Path
import re
import signal
import subprocess
import sys
import tempfile
import time

_ids = itertools.count()
ROOT = Path(__file__).resolve().parents[2]
LEASES = Path(tempfile.gettempdir()) / 'grf_modal_ros_domains'
_held: dict[int, object] = {}          # domain -> its lease file, held open (locked)


def lease_domain() -> int:
    """Lease a ROS domain (1-100) that no other graph on this machine holds.

    A ROS domain (1-100) no other graph on this machine holds: an exclusive lock on its lease
    file, kept until release_domain() or the process's end (two test suites or a test and a
    demo running at once never share a domain). Raises RuntimeError when all are held.
    """
    LEASES.mkdir(exist_ok=True)
    start = (os.getpid() * 7 + next(_ids)) % 100
    for k in range(100):
        domain = 1 + (start + k) % 100
        if domain in _held:
            continue
        fh = (LEASES / f'{domain}.lock').open('a')
        try:
            fcntl.flock(fh, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except OSError:
            fh.close()
            continue
        _held[domain] = fh
        return domain
    raise RuntimeError(f'all ROS domains 1-100 are leased ({LEASES})')


def release_domain(domain: int) -> None:
    """Give a leased domain back (its processes stopped)."""
    fh = _held.pop(domain, None)
    if fh is not None:
        fh.close()                     # closing the file drops its lock


def ros_env(tmp_path, domain_id: int | None = None) -> dict:
    """Return the environment of one test's graph, isolated from every other.

    Environment of one test's graph: its own domain (given, else leased: see lease_domain),
    localhost discovery, UDP only (no /dev/shm segments left by killed processes), logs under
    tmp_path.
    """
    env = dict(os.environ)
    env.update({
        'ROS_DOMAIN_ID': str(domain_id or lease_domain()),
        'ROS_AUTOMATIC_DISCOVERY_RANGE': 'LOCALHOST',
        'ROS_LOG_DIR': str(tmp_path / 'ros_log'),
        'ROS_HOME': str(tmp_path / 'ros_home'),
        'FASTDDS_BUILTIN_TRANSPORTS': 'UDPv4',
        'AMENT_PREFIX_PATH': sys.prefix,
        'PYTHONUNBUFFERED': '1',
    })
    return env


class Graph:
    """Node processes of one test; stopped (SIGINT, then SIGKILL) at the end."""

    def __init__(self, tmp_path, domain_id: int | None = None):
        self.tmp = Path(tmp_path)
        self.env = ros_env(self.tmp, domain_id)
        self.procs: dict[str, subprocess.Popen] = {}

    def start(self, node: str, *params: str, name: str | None = None, script=None,
              args=(), ns: str = ''):
        """Start a node (or a script, with its args) and return its process.

        Start grf_modal.nodes.<node> (or a script, with its args) with -p params, in
        namespace ns if given; returns the process.
        """
        name = name or node
        cmd = [sys.executable, str(script), *args] if script else [
            sys.executable, '-m', f'grf_modal.nodes.{node}']
        if params or ns:
            cmd += ['--ros-args'] + [x for p in params for x in ('-p', p)]
            cmd += ['-r', f'__ns:={ns}'] if ns else []
        log = (self.tmp / f'{name}.log').open('w')
        proc = subprocess.Popen(cmd, env=self.env, stdout=log, stderr=subprocess.STDOUT,
                                cwd=self.tmp)
        self.procs[name] = proc
        return proc

    def log(self, name: str) -> str:
        return (self.tmp / f'{name}.log').read_text()

    def wait(self, name: str, timeout: float) -> int:
        return self.procs[name].wait(timeout=timeout)

    def stop(self, name: str, sig=signal.SIGINT, timeout: float = 15.0) -> int:
        proc = self.procs[name]
        if proc.poll() is None:
            proc.send_signal(sig)
        try:
            return proc.wait(timeout=timeout)
        except subprocess.TimeoutExpired:
            proc.send_signal(signal.SIGUSR1)       # a node dumps its threads' stacks to its log
            try:
                proc.wait(timeout=2.0)
            except subprocess.TimeoutExpired:
                pass
            proc.kill()
            return proc.wait()

    def wait_for_log(self, name: str, text: str, timeout: float = 15.0) -> None:
        """Wait until process name has logged text."""
        self._wait_for(name, lambda log: text in log, timeout, f'log {text!r}')

    def wait_for_count(self, name: str, key: str, n: int, timeout: float = 15.0) -> None:
        """Wait until process name has logged ``key=<count>`` with a count of at least n.

        As the /diagnostics listener prints a node's counters.
        """
        pattern = re.compile(rf'{re.escape(key)}=(\d+)')
        self._wait_for(name, lambda log: any(int(c) >= n for c in pattern.findall(log)),
                       timeout, f'log {key} >= {n}')

    def wait_for_matched(self, name: str, topic: str, n: int, timeout: float = 20.0) -> None:
        """Wait until node name has logged that its publisher of topic matched n subscriptions.

        GrfNode.matched_publisher logs every change of the count.
        """
        pattern = re.compile(rf'{re.escape(topic)}: (\d+) subscriber\(s\) matched')
        self._wait_for(name, lambda log: any(int(c) >= n for c in pattern.findall(log)),
                       timeout, f'log {topic}: >= {n} subscriber(s) matched')

    def _wait_for(self, name: str, done, timeout: float, what: str) -> None:
        """Poll process name's log until done(log), the process ends or timeout (s) passes."""
        deadline = time.monotonic() + timeout
        while time.monotonic() < deadline:
            if done(self.log(name)):
                return
            if self.procs[name].poll() is not None:
                break
            time.sleep(0.05)
        raise AssertionError(f'{name} did not {what} in {timeout} s:\n{self.log(name)}')

    def close(self):
        for name in list(self.procs):
            self.stop(name, timeout=5.0)
        release_domain(int(self.env['ROS_DOMAIN_ID']))


def wait_graph(env, counts: dict[str, int]) -> None:
    """Block until each topic has the given number of subscriptions (15 s deadline)."""
    args = [f'{t}={n}' for t, n in counts.items()]
    out = subprocess.run([sys.executable, '-m', 'grf_modal.ros.graph_wait', *args],
                         env=env, capture_output=True, text=True, timeout=30)
    assert out.returncode == 0, f'graph not matched: {out.stderr}'
