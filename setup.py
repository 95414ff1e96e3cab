"""ament_python package grf_modal; the version lives in package.xml only."""
from glob import glob
import os
from pathlib import Path
import re
import subprocess
import sys
import tempfile

from setuptools import Distribution
from setuptools import find_packages
from setuptools import setup
from setuptools.command.build_py import build_py

PACKAGE = 'grf_modal'
VERSION = re.search(r'<version>([^<]+)</version>', open('package.xml').read()).group(1)
NODES = ('player', 'segmenter', 'decomposer', 'simulator', 'recorder', 'bag_player',
         'foxglove')
# colcon (ament_python) runs `setup.py install|develop` with install-scripts = lib/grf_modal, where
# `ros2 run grf_modal player` looks: there the nodes also get their short names. A pip install
# (PEP 517 wheel) gets only the prefixed grf-modal-* scripts, so bin/ is not polluted.
ROS_LAYOUT = bool({'install', 'develop'} & set(sys.argv[1:]))
# The fit kernels built ahead of time for this machine (python -m grf_modal.fit.aot, which
# scripts/setup.sh runs) go into a colcon install, built where it runs; a wheel builds its own
# (BuildPyWithKernels), stamped with the CPU it was built on.
AOT_BUILD = ['fit/_search_aot*'] if ROS_LAYOUT else []


class BuildPyWithKernels(build_py):
    """build_py, then, for a wheel, the fit kernels built ahead of time into it.

    Where numba and a C compiler exist (pyproject.toml asks pip for numba at build time), so
    that a plain `pip install` starts its processes without numba's JIT; the build is stamped
    with this machine's CPU, and another CPU falls back to the JIT (grf_modal.fit.search).
    Without a compiler the wheel has no build and numba compiles the kernels at first use.
    Editable installs and colcon layouts are left to `python -m grf_modal.fit.aot`.
    """

    def run(self):
        super().run()
        if ROS_LAYOUT or getattr(self, 'editable_mode', False):
            return
        build_lib = Path(self.build_lib).resolve()
        target = build_lib / PACKAGE / 'fit'
        for stale in target.glob('_search_aot*'):          # an earlier build's, in build/
            stale.unlink()
        # pip's isolated build environment reaches the interpreter through PYTHONPATH too
        path = os.pathsep.join(filter(None, [str(build_lib), os.environ.get('PYTHONPATH')]))
        with tempfile.TemporaryDirectory() as cache:      # numba's JIT cache stays out of it
            env = {**os.environ, 'PYTHONPATH': path, 'NUMBA_CACHE_DIR': cache}
            done = subprocess.run([sys.executable, '-m', f'{PACKAGE}.fit.aot', '--into',
                                   str(target)], env=env, capture_output=True, text=True)
        if done.returncode != 0:
            print(f'{PACKAGE}: no ahead-of-time fit kernels in this wheel (numba and a C '
                  'compiler are needed); numba compiles them at first use', file=sys.stderr)


class MaybeWithKernels(Distribution):
    """A wheel may carry the kernels built for this machine: it is tagged for its platform."""

    def has_ext_modules(self):
        return not ROS_LAYOUT


setup(
    name=PACKAGE,
    version=VERSION,
    packages=find_packages(exclude=['test', 'test.*', 'bench']),
    package_data={PACKAGE: ['resources/*.json', 'resources/*.xml', *AOT_BUILD]},
    data_files=[
        ('share/ament_index/resource_index/packages', [f'resource/{PACKAGE}']),
        (f'share/{PACKAGE}', ['package.xml']),
        (f'share/{PACKAGE}/config', glob('config/*.yaml') + glob('config/*.json')),
        (f'share/{PACKAGE}/data/dryft_treadmill', glob('data/dryft_treadmill/*')),
    ],
    python_requires='>=3.10',
    install_requires=['numpy', 'scipy', 'numba', 'matplotlib', 'pyyaml', 'rosbags>=0.10', 'mcap',
                      'mcap-ros2-support', 'tqdm', 'c3d', 'pyarrow', 'pandas',
                      'dask[distributed]', 'foxglove-sdk', 'threadpoolctl'],
    extras_require={
        'ros': ['ros-jazzy-rclpy', 'ros-jazzy-common-interfaces',
                'ros-jazzy-rmw-fastrtps-cpp'],
        'test': ['pytest', 'pytest-xdist', 'flake8', 'pydocstyle', 'websockets', 'colcon-core', 'colcon-ros',
                 'colcon-python-setup-py',
                 'ros-jazzy-ament-package'],
    },
    cmdclass={'build_py': BuildPyWithKernels},
    distclass=MaybeWithKernels,
    zip_safe=True,
    maintainer='grf_modal developers',
    maintainer_email='grf-modal@example.org',
    description='Modal decomposition of running vertical GRFs, streamed through ROS 2.',
    license='MIT',
    entry_points={
        'console_scripts': [f'grf-modal = {PACKAGE}.cli:main']
        + [f'grf-modal-{n.replace("_", "-")} = {PACKAGE}.nodes.{n}:main' for n in NODES]
        + ([f'{n} = {PACKAGE}.nodes.{n}:main' for n in NODES] if ROS_LAYOUT else []),
    },
)
