"""The ROS layout: colcon builds the package and `ros2 run grf_modal <node>` finds the node in
install/grf_modal/lib/grf_modal/ (run here directly, as ros2 run would)."""
import os
from pathlib import Path
import shutil
import subprocess
import sys

from grf_modal.ros.procs import ROOT
from grf_modal.ros.procs import ros_env

NODES = ('player', 'segmenter', 'decomposer', 'simulator', 'recorder', 'bag_player')


def test_colcon_build_installs_every_node_where_ros2_run_looks(tmp_path):
    src = tmp_path / 'src' / 'grf_modal'
    shutil.copytree(ROOT, src, ignore=shutil.ignore_patterns(
        '.venv', '.git', 'build', 'install', 'log', 'out', '*.egg-info', '__pycache__'))
    colcon = Path(sys.executable).with_name('colcon')
    env = dict(os.environ, AMENT_PREFIX_PATH=sys.prefix)
    out = subprocess.run([str(colcon), 'build', '--base-paths', str(tmp_path / 'src'),
                          '--build-base', str(tmp_path / 'build'),
                          '--install-base', str(tmp_path / 'install')],
                         cwd=tmp_path, env=env, capture_output=True, text=True, timeout=300)
    assert out.returncode == 0, out.stdout + out.stderr
    lib = tmp_path / 'install' / 'grf_modal' / 'lib' / 'grf_modal'
    for node in NODES:
        assert (lib / node).is_file() and os.access(lib / node, os.X_OK), node
    share = tmp_path / 'install' / 'grf_modal' / 'share'
    assert (share / 'ament_index' / 'resource_index' / 'packages' / 'grf_modal').exists()
    assert (share / 'grf_modal' / 'config' / 'segmenter.yaml').exists()
    # run an installed executable, its package from the install space, as ros2 run does
    site = next((tmp_path / 'install' / 'grf_modal' / 'lib').glob('python3*/site-packages'))
    run_env = ros_env(tmp_path)
    run_env['PYTHONPATH'] = str(site)
    run_env['AMENT_PREFIX_PATH'] = f'{tmp_path / "install" / "grf_modal"}:{sys.prefix}'
    res = subprocess.run([str(lib / 'segmenter'), '--ros-args', '--params-file',
                          str(share / 'grf_modal' / 'config' / 'segmenter.yaml'),
                          '-p', 'touchdown:=-1.0'], env=run_env, capture_output=True,
                         text=True, timeout=60)
    assert res.returncode == 2 and 'touchdown must be > 0' in res.stderr
    probe = subprocess.run([sys.executable, '-c', 'import grf_modal; print(grf_modal.__file__)'],
                           env=run_env, capture_output=True, text=True, timeout=60,
                           cwd=tmp_path)
    assert str(site) in probe.stdout
    if list((ROOT / 'grf_modal' / 'fit').glob('_search_aot*.so')):    # the source tree has a build
        probe = subprocess.run([sys.executable, '-c', 'from grf_modal.fit import search; '
                                'print(search.SOURCE)'], env=run_env, capture_output=True,
                               text=True, timeout=60, cwd=tmp_path)
        assert probe.stdout.strip() == 'aot', probe.stderr     # ros2 run needs no JIT
