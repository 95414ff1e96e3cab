"""ament_python package grf_modal; the version lives in package.xml only."""
from glob import glob
import re
import sys

from setuptools import find_packages
from setuptools import setup

PACKAGE = 'grf_modal'
VERSION = re.search(r'<version>([^<]+)</version>', open('package.xml').read()).group(1)
NODES = ('player', 'segmenter', 'decomposer', 'simulator', 'recorder', 'bag_player',
         'foxglove')
# colcon (ament_python) runs `setup.py install|develop` with install-scripts = lib/grf_modal, where
# `ros2 run grf_modal player` looks: there the nodes also get their short names. A pip install
# (PEP 517 wheel) gets only the prefixed grf-modal-* scripts, so bin/ is not polluted.
ROS_LAYOUT = bool({'install', 'develop'} & set(sys.argv[1:]))
# The fit kernels built ahead of time for this machine (python -m grf_modal.fit.aot, which
# scripts/setup.sh runs) go into a colcon install, built where it runs; never into a wheel,
# which another CPU may install (grf_modal.fit.search falls back to numba's JIT without them).
AOT_BUILD = ['fit/_search_aot*'] if ROS_LAYOUT else []

setup(
    name=PACKAGE,
    version=VERSION,
    packages=find_packages(exclude=['test', 'test.*', 'bench']),
    package_data={PACKAGE: ['resources/*.json', *AOT_BUILD]},
    data_files=[
        ('share/ament_index/resource_index/packages', [f'resource/{PACKAGE}']),
        (f'share/{PACKAGE}', ['package.xml']),
        (f'share/{PACKAGE}/config', glob('config/*.yaml') + glob('config/*.json')),
        (f'share/{PACKAGE}/data/dryft_treadmill', glob('data/dryft_treadmill/*')),
    ],
    python_requires='>=3.10',
    install_requires=['numpy', 'scipy', 'numba', 'matplotlib', 'pyyaml', 'rosbags>=0.10', 'mcap',
                      'mcap-ros2-support', 'tqdm', 'c3d', 'pyarrow', 'pandas',
                      'dask[distributed]', 'foxglove-sdk'],
    extras_require={
        'ros': ['ros-jazzy-rclpy', 'ros-jazzy-common-interfaces',
                'ros-jazzy-rmw-fastrtps-cpp'],
        'test': ['pytest', 'flake8', 'pydocstyle', 'websockets', 'colcon-core', 'colcon-ros',
                 'colcon-python-setup-py',
                 'ros-jazzy-ament-package'],
    },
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
