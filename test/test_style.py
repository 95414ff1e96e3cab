"""Linters the ROS way (ros2/demos test_flake8): the code passes flake8 at 99 columns, and the
science core imports no rclpy."""
import subprocess
import sys

from grf_modal.ros.procs import ROOT


def test_flake8():
    out = subprocess.run([sys.executable, '-m', 'flake8', 'grf_modal', 'test', 'bench',
                          'examples'], cwd=ROOT, capture_output=True, text=True, timeout=300)
    assert out.returncode == 0, out.stdout


def test_core_modules_import_no_rclpy():
    """The rule is per folder: everything under grf_modal/ but nodes/ and ros/ is science."""
    core = [p for p in (ROOT / 'grf_modal').rglob('*.py')
            if not {'nodes', 'ros'} & set(p.relative_to(ROOT / 'grf_modal').parts[:-1])]
    assert len(core) > 20
    offenders = [str(p.relative_to(ROOT)) for p in core
                 if 'import rclpy' in p.read_text() or 'from rclpy' in p.read_text()]
    assert offenders == []
