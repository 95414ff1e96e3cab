"""One schema per configuration: descriptors, validation and YAML from one dataclass.

Each dataclass field carries its description, unit, range or choices (``param``). From it come the
ROS parameter descriptors (ranges that `ros2 param describe` lists), the range checks of
``validate()`` and the config/*.yaml files.
"""
from __future__ import annotations

from dataclasses import field
from dataclasses import fields
import math

from grf_modal.errors import ConfigError


def param(default, description: str, unit: str = '', *, gt=None, min=None, max=None,
          choices=None):
    """Declare a config field: default, description, unit and its rule.

    A config field: default, description, unit, and its rule: > gt or >= min, <= max, or one of
    choices.
    """
    return field(default=default, metadata={'description': description, 'unit': unit,
                                            'gt': gt, 'min': min, 'max': max,
                                            'choices': tuple(choices) if choices else None})


def describe(f) -> str:
    """Describe a field with its unit and rule, as the descriptor and the yaml show it."""
    m = f.metadata
    text = m.get('description', '')
    if m.get('unit'):
        text += f' ({m["unit"]})'
    rule = rule_text(f)
    return f'{text}; {rule}' if rule else text


def rule_text(f) -> str:
    """Say the field's rule in words ('> 0', 'in (0, 1]', 'one of joint, stagewise')."""
    m = f.metadata
    if m.get('choices'):
        return 'one of ' + ', '.join(map(str, m['choices']))
    low, low_open = (m['gt'], True) if m.get('gt') is not None else (m.get('min'), False)
    high = m.get('max')
    if low is not None and high is not None:
        return f'in {"(" if low_open else "["}{low:g}, {high:g}]'
    if low is not None:
        return f'{">" if low_open else ">="} {low:g}'
    if high is not None:
        return f'<= {high:g}'
    return ''


def bounds(f) -> tuple[float, float] | None:
    """Return the closed interval a descriptor range can show ((gt, max] as [gt, max])."""
    m = f.metadata
    low = m['gt'] if m.get('gt') is not None else m.get('min')
    high = m.get('max')
    if low is None and high is None:
        return None
    return (-math.inf if low is None else low, math.inf if high is None else high)


def check(cfg) -> None:
    """Raise ConfigError naming the first field of cfg that breaks its rule."""
    for f in fields(cfg):
        m, v = f.metadata, getattr(cfg, f.name)
        if not m:
            continue
        if m.get('choices'):
            ok = v in m['choices']
        elif isinstance(v, (int, float)) and not isinstance(v, bool):
            ok = ((m.get('gt') is None or v > m['gt']) and (m.get('min') is None or v >= m['min'])
                  and (m.get('max') is None or v <= m['max']))
        else:
            ok = True
        if not ok:
            raise ConfigError(f'{f.name} must be {rule_text(f)}, got {v!r}')
