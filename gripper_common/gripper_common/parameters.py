"""Declare a node's ROS parameters from ParameterSpec lists, with descriptors, ranges and checks.

Every node declares the gripper description (config/gripper.yaml, read-only after start-up)
plus its own parameters. A bad value at start-up raises :class:`ParameterError` naming the
parameter and the bound (the node's ``main`` logs it and exits non-zero); at run time the same
check refuses the change with that reason (STYLE: generate_parameter_library habits).
"""
from __future__ import annotations

from collections.abc import Callable, Iterable
from typing import Any

from rcl_interfaces.msg import (
    FloatingPointRange,
    IntegerRange,
    ParameterDescriptor,
    SetParametersResult,
)
from rclpy.node import Node
from rclpy.parameter import Parameter

from gripper_description.description import GripperDescription, ParameterSpec, load_specs


class ParameterError(ValueError):
    """A parameter value that is out of its range or of the wrong type."""


def _descriptor(spec: ParameterSpec, read_only: bool) -> ParameterDescriptor:
    descriptor = ParameterDescriptor(description=spec.description, read_only=read_only)
    numeric = isinstance(spec.default, (int, float)) and not isinstance(spec.default, bool)
    if numeric and spec.min is not None and spec.max is not None:
        if isinstance(spec.default, int):
            descriptor.integer_range = [IntegerRange(
                from_value=int(spec.min), to_value=int(spec.max), step=1)]
        else:
            descriptor.floating_point_range = [FloatingPointRange(
                from_value=float(spec.min), to_value=float(spec.max), step=0.0)]
    return descriptor


def _coerce(spec: ParameterSpec, value: Any) -> Any:
    """An integer given for a float parameter (``-p rate_hz:=500``) is that float."""
    if isinstance(spec.default, float) and isinstance(value, int) and not isinstance(value, bool):
        return float(value)
    return value


class DeclaredParameters:
    """The parameters of one node: declared once, checked at start-up and on every change.

    ``values`` always holds the accepted value of every declared parameter by name.
    ``on_change`` callbacks receive the names that changed, after they were accepted.
    """

    def __init__(self, node: Node, node_specs: Iterable[ParameterSpec] = (),
                 include_description: bool = True) -> None:
        self._node = node
        self._specs: dict[str, ParameterSpec] = {}
        self._read_only: set[str] = set()
        self.values: dict[str, Any] = {}
        self._listeners: list[Callable[[set[str]], None]] = []
        if include_description:
            description_specs = load_specs()
            self._read_only.update(description_specs)
            self._specs.update(description_specs)
        for spec in node_specs:
            self._specs[spec.name] = spec
            if spec.read_only:
                self._read_only.add(spec.name)
        self._description_names = set(load_specs()) if include_description else set()
        self._declare()
        node.add_on_set_parameters_callback(self._check_change)
        node.add_post_set_parameters_callback(self._accept_change)

    def _declare(self) -> None:
        problems = []
        for name, spec in self._specs.items():
            try:
                parameter = self._node.declare_parameter(
                    name, spec.default, _descriptor(spec, name in self._read_only))
            except Exception as error:  # rclpy's range and type exceptions differ per case
                problems.append(f'{name}: {error}')
                continue
            value = _coerce(spec, parameter.value)
            reason = spec.check(value)
            if reason:
                problems.append(f'{reason} (allowed {self._allowed(spec)})')
            self.values[name] = value
        if problems:
            raise ParameterError('invalid parameters: ' + '; '.join(problems))

    @staticmethod
    def _allowed(spec: ParameterSpec) -> str:
        if spec.min is None or spec.max is None:
            return f'a {type(spec.default).__name__}'
        return f'{spec.min} to {spec.max}'

    def _check_change(self, parameters: list[Parameter]) -> SetParametersResult:
        for parameter in parameters:
            spec = self._specs.get(parameter.name)
            if spec is None:
                continue
            if parameter.name in self._read_only:
                what = 'part of the gripper description' if parameter.name in \
                    self._description_names else 'fixed after start-up'
                return SetParametersResult(
                    successful=False,
                    reason=f'{parameter.name} is {what} and read-only at run time; set it in a '
                           'params file at start-up')
            value = _coerce(spec, parameter.value)
            reason = spec.check(value)
            if reason:
                return SetParametersResult(
                    successful=False, reason=f'{reason} (allowed {self._allowed(spec)})')
        return SetParametersResult(successful=True)

    def _accept_change(self, parameters: list[Parameter]) -> None:
        changed = set()
        for parameter in parameters:
            if parameter.name in self._specs:
                self.values[parameter.name] = _coerce(self._specs[parameter.name],
                                                      parameter.value)
                changed.add(parameter.name)
        for listener in self._listeners:
            listener(changed)

    def on_change(self, listener: Callable[[set[str]], None]) -> None:
        self._listeners.append(listener)

    def __getitem__(self, name: str) -> Any:
        return self.values[name]

    def description(self) -> GripperDescription:
        """The gripper description with this node's parameter overrides applied."""
        return GripperDescription.from_values(
            {name: self.values[name] for name in self._description_names})
