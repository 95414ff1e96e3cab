"""A node's parameters from its config dataclass: descriptors, validation, run-time sets."""
from __future__ import annotations

from dataclasses import fields
from dataclasses import replace
import math

from rcl_interfaces.msg import FloatingPointRange
from rcl_interfaces.msg import IntegerRange
from rcl_interfaces.msg import ParameterDescriptor
from rcl_interfaces.msg import SetParametersResult
from rclpy.exceptions import InvalidParameterValueException

from grf_modal.errors import ConfigError
from grf_modal.params import bounds
from grf_modal.params import describe
from grf_modal.params import rule_text


def declare_config(node, cls):
    """Declare every field of config dataclass cls as a parameter.

    Each descriptor comes from the field's schema (grf_modal.params: description, unit, rule; a
    FloatingPointRange or IntegerRange where it has bounds, so that `ros2 param describe` lists
    them); the config is built and validated, and run-time sets are validated the same way and
    refused (old value kept) with the rule in the reason.
    """
    defaults = cls()
    for f in fields(cls):
        # dynamic typing so that `-p rate:=2` (an integer) is accepted for a double;
        # types are checked by _check_types with a message naming the parameter
        try:
            node.declare_parameter(f.name, getattr(defaults, f.name),
                                   descriptor(f, getattr(defaults, f.name)))
        except InvalidParameterValueException as exc:
            # rclpy's own exception names neither the parameter's rule nor its value
            raise ConfigError(f'{f.name} must be {rule_text(f)} ({exc})') from None

    def current():
        return cls(**{f.name: _coerce(cls, f.name, node.get_parameter(f.name).value)
                      for f in fields(cls)})

    cfg = _validated(cls, current)

    def on_set(params):
        try:
            names = {f.name for f in fields(cls)}
            changes = {p.name: _coerce(cls, p.name, p.value) for p in params if p.name in names}
            new = replace(node.config, **changes)
            _check_types(cls, new)
            new.validate()
        except (ConfigError, TypeError) as exc:
            return SetParametersResult(successful=False, reason=str(exc))
        node.config = new
        node.on_config(new)
        return SetParametersResult(successful=True)

    node.add_on_set_parameters_callback(on_set)
    return cfg


INT64 = (-2 ** 63, 2 ** 63 - 1)       # an integer range's open ends


def descriptor(f, default) -> ParameterDescriptor:
    """Make the ROS descriptor of a config field: description with unit and rule, the range."""
    d = ParameterDescriptor(description=describe(f), dynamic_typing=True,
                            additional_constraints=rule_text(f))
    limits = bounds(f)
    if limits is not None and isinstance(default, float):
        d.floating_point_range = [FloatingPointRange(from_value=float(limits[0]),
                                                     to_value=float(limits[1]), step=0.0)]
    elif limits is not None and isinstance(default, int) and not isinstance(default, bool):
        low, high = (int(v) if math.isfinite(v) else INT64[v > 0] for v in limits)
        d.integer_range = [IntegerRange(from_value=low, to_value=high, step=1)]
    return d


def _coerce(cls, name, value):
    """Turn an integer given for a double parameter into a float."""
    default = getattr(cls(), name)
    if isinstance(default, float) and isinstance(value, int) and not isinstance(value, bool):
        return float(value)
    return value


def _check_types(cls, cfg):
    defaults = cls()
    for f in fields(cls):
        want, got = type(getattr(defaults, f.name)), getattr(cfg, f.name)
        if want in (list, tuple) and isinstance(got, (list, tuple)):
            continue
        if not isinstance(got, want):
            raise ConfigError(f'{f.name} must be a {want.__name__}, got {got!r}')


def _validated(cls, current):
    cfg = current()
    _check_types(cls, cfg)
    return cfg.validate()
