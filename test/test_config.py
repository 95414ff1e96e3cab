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


@pytest.mark.parametrize('node', sorted(NODES))
def test_the_schema_and_the_validation_agree(node):
    """Every parameter is described; a bounded one's default keeps its rule, and a value
    just beyond the bound is refused by validate() naming the rule (the descriptor's range and
    the validation come from the same field)."""
    import dataclasses
    import importlib
    import math
    import re
    from grf_modal.errors import ConfigError
    from grf_modal.params import rule_text
    cls = getattr(importlib.import_module(f'grf_modal.nodes.{node}'), NODES[node])
    base = cls(**({'bag': 'x'} if node == 'bag_player' else {}))
    base.validate()
    for f in dataclasses.fields(cls):
        assert f.metadata.get('description'), f.name
        m = f.metadata
        for bound, beyond in (('gt', lambda v: v), ('min', lambda v: v - 1),
                              ('max', lambda v: v + 1)):
            if m.get(bound) is None or not math.isfinite(m[bound]):
                continue
            value = type(getattr(base, f.name))(beyond(m[bound]))
            with pytest.raises(ConfigError, match=re.escape(f'{f.name} must be {rule_text(f)}')):
                dataclasses.replace(base, **{f.name: value}).validate()


def test_the_default_runner_runs_every_catalogue_model():
    """simulator mode:=runner with its default step frequency leaves a flight after each
    catalogue model's stance (2.8 Hz failed with the default model, whose stance is 0.38 s)."""
    from grf_modal.lpm import get_model
    from grf_modal.lpm import MODELS
    from grf_modal.nodes.simulator import SimulatorConfig
    from grf_modal.synthetic import runner_stream
    cfg = SimulatorConfig()
    for name in sorted(MODELS):
        t, f, n = runner_stream(get_model(name), cfg.step_frequency_hz, cfg.sample_rate_hz, 3)
        assert n == 3, name
