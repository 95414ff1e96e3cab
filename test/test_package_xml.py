"""package.xml declares what rosdep can resolve for every third-party module the package
imports, and names the rest (pip-only) where a ROS user reads it."""
import ast
import re
import sys
import xml.etree.ElementTree as ET

from grf_modal.ros.procs import ROOT

# Import name -> rosdep key. The python3-* and pip keys are in ros/rosdistro's
# rosdep/python.yaml, the others are ROS Jazzy packages (jazzy/distribution.yaml), both checked
# at rosdistro 8468e88 (2026-08-22).
ROSDEP_KEYS = {
    'numpy': 'python3-numpy', 'scipy': 'python3-scipy', 'numba': 'python3-numba',
    'yaml': 'python3-yaml', 'matplotlib': 'python3-matplotlib', 'tqdm': 'python3-tqdm',
    'pandas': 'python3-pandas', 'rosbags': 'python3-rosbags-pip', 'mcap': 'mcap-ros2-support',
    'rclpy': 'rclpy', 'rcl_interfaces': 'rcl_interfaces',
    'ament_index_python': 'ament_index_python', 'std_msgs': 'std_msgs',
    'geometry_msgs': 'geometry_msgs', 'diagnostic_msgs': 'diagnostic_msgs',
    'rosgraph_msgs': 'rosgraph_msgs',
}
# Modules with no rosdep key we could find (rosdistro has no python3-pyarrow, python3-dask, c3d
# or foxglove-sdk; threadpoolctl not checked at rosdistro): pip-installed on a ROS install,
# under their PyPI names.
PIP_ONLY = {'c3d': 'c3d', 'pyarrow': 'pyarrow', 'dask': 'dask[distributed]',
            'foxglove': 'foxglove-sdk', 'threadpoolctl': 'threadpoolctl'}


def imported_modules():
    """Top-level names of every module the package imports, lazily imported ones included."""
    names = set()
    for path in (ROOT / 'grf_modal').rglob('*.py'):
        for node in ast.walk(ast.parse(path.read_text())):
            if isinstance(node, ast.Import):
                names |= {a.name.split('.')[0] for a in node.names}
            elif isinstance(node, ast.ImportFrom) and node.level == 0 and node.module:
                names.add(node.module.split('.')[0])
    return names - set(sys.stdlib_module_names) - {'grf_modal', '__future__'}


def test_every_imported_module_is_declared_or_named_as_pip_only():
    text = (ROOT / 'package.xml').read_text()
    declared = {e.text for e in ET.fromstring(text).iter('exec_depend')}
    unknown = imported_modules() - ROSDEP_KEYS.keys() - PIP_ONLY.keys()
    assert unknown == set(), 'map these imports to a rosdep key or to PIP_ONLY'
    assert {ROSDEP_KEYS[m] for m in imported_modules() & ROSDEP_KEYS.keys()} <= declared
    comment = ' '.join(re.findall(r'<!--(.*?)-->', text, re.S))
    assert [p for p in PIP_ONLY.values() if p not in comment] == []


def test_package_xml_declares_only_keys_rosdep_resolves():
    root = ET.fromstring((ROOT / 'package.xml').read_text())
    declared = {e.text for e in root.iter('exec_depend')}
    assert declared <= set(ROSDEP_KEYS.values())


def test_the_readme_pip_installs_what_rosdep_cannot():
    readme = (ROOT / 'README.md').read_text()
    line = next(x for x in readme.splitlines() if x.lstrip().startswith('pip install')
                and 'pyarrow' in x)
    assert [p for p in PIP_ONLY.values() if p not in line] == []
