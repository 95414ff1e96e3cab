"""config/<node>.yaml is what the node declares: every parameter, its default, its
description; and every file parses as the node's YAML parameters."""
import pytest
import yaml

from grf_modal.ros.config_yaml import CONFIG_DIR
from grf_modal.ros.config_yaml import NODES
from grf_modal.ros.config_yaml import render


@pytest.mark.parametrize('node', sorted(NODES))
def test_config_file_is_generated_from_the_node_dataclass(node):
    text = (CONFIG_DIR / f'{node}.yaml').read_text()
    assert text == render(node), 'run: python -m grf_modal.ros.config_yaml'
    params = yaml.safe_load(text)[node]['ros__parameters']
    assert params                                   # parses as ROS parameters
