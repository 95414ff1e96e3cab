"""Write config/<node>.yaml from each node's config dataclass.

config/<node>.yaml from each node's config dataclass (its fields' schema: description, unit, rule),
so that the two never disagree (test_config.py checks the files; `python -m
grf_modal.ros.config_yaml` rewrites them).
"""
from __future__ import annotations

from dataclasses import fields
import importlib
from pathlib import Path
import sys

from grf_modal.params import describe

NODES = {'player': 'PlayerConfig', 'segmenter': 'SegmenterNodeConfig',
         'decomposer': 'DecomposerConfig', 'simulator': 'SimulatorConfig',
         'recorder': 'RecorderConfig', 'bag_player': 'BagPlayerConfig',
         'foxglove': 'FoxgloveConfig'}
CONFIG_DIR = Path(__file__).resolve().parents[2] / 'config'


def _value(v) -> str:
    if isinstance(v, bool):
        return 'true' if v else 'false'
    if isinstance(v, (list, tuple)):
        return repr(list(v))
    return repr(v)


def render(node: str) -> str:
    """Render the parameter file of node: every field, its default and its description."""
    module = importlib.import_module(f'grf_modal.nodes.{node}')
    cls = getattr(module, NODES[node])
    defaults = cls()
    lines = [f'# Parameters of the {node} node (ros2 run grf_modal {node} --ros-args '
             f'--params-file config/{node}.yaml)', f'{node}:', '  ros__parameters:']
    lines += [f'    {f.name}: {_value(getattr(defaults, f.name))}  # {describe(f)}'
              for f in fields(cls)]
    return '\n'.join(lines) + '\n'


def main() -> int:
    for node in NODES:
        (CONFIG_DIR / f'{node}.yaml').write_text(render(node))
        print(CONFIG_DIR / f'{node}.yaml')
    return 0


if __name__ == '__main__':
    sys.exit(main())
