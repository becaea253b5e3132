"""Configuration fields that carry their own range and description (STYLE: declared parameters).

ROS-free. Each field of the controller's configuration dataclasses (:class:`ControllerConfig
<gripper_control.modes.ControllerConfig>`, :class:`~gripper_control.time_optimal.PositioningConfig`,
:class:`~gripper_control.force_control.ForceControlConfig`) is written once, with its default,
its inclusive range and a one-line description::

    max_force_n: float = param(40.0, 0.1, 400.0, 'largest holding force an intent may ask for, N')

:func:`parameter_specs` turns the scalar fields of such a dataclass into the ROS parameters the
controller node declares. Why the defaults are what they are: docs/controller-parameters.md.
"""
from __future__ import annotations

import dataclasses
from typing import Any

from gripper_description.description import ParameterSpec


def param(default: float | int, low: float, high: float, description: str) -> Any:
    """A numeric configuration field: ``default`` within the inclusive range [low, high]."""
    if not low <= default <= high:
        raise ValueError(f'default {default} outside its range [{low}, {high}]: {description}')
    return dataclasses.field(default=default,
                             metadata={'range': (low, high), 'description': description})


def flag(default: bool, description: str) -> Any:
    """A boolean configuration field."""
    return dataclasses.field(default=default, metadata={'description': description})


def parameter_specs(config_class: type, prefix: str = '') -> list[ParameterSpec]:
    """Read-only ParameterSpecs for the scalar fields of a configuration dataclass, named
    ``prefix + field`` with the field's default, range and description. Fields without a plain
    default (nested sections, built by a factory) are skipped: they are declared with their own
    prefix, or not at all."""
    specs = []
    for field in dataclasses.fields(config_class):
        if field.default is dataclasses.MISSING:
            continue
        name = f'{prefix}{field.name}'
        if 'description' not in field.metadata:
            raise TypeError(f'{config_class.__name__}.{field.name} is not declared with '
                            'param() or flag(): it has no description')
        description = field.metadata['description']
        if isinstance(field.default, bool):
            specs.append(ParameterSpec(name, field.default, description, read_only=True))
            continue
        low, high = field.metadata['range']
        # Declared as a double, integers too (max_regrasps): ``-p x:=2`` and ``x:=2.0`` both work.
        specs.append(ParameterSpec(name, float(field.default), description, low, high,
                                   read_only=True))
    return specs
