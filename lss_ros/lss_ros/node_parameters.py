"""Declaring ROS 2 parameters with descriptors from one table per node.

Each node lists its parameters as :class:`ParameterSpec` rows; this module
declares them with a ParameterDescriptor (description, ranges, read-only)
and checks values on set, so every parameter is documented, typed and
loadable from a YAML parameters file.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass
from typing import Any


@dataclass(frozen=True)
class ParameterSpec:
    """One parameter: name, default (its type fixes the parameter type), description, checks.

    ``choices`` restricts a string; ``low``/``high`` bound a number
    (inclusive); ``check`` returns an error text or None. ``dynamic``: the
    parameter takes a value of any type (``-p d:=5`` for a float, a string
    for a list), which ``check`` then judges. Parameters are
    read-only by default: a node reads them once, so ``ros2 param set``
    must refuse a change rather than report a success that has no effect
    (laws change through ``switch_law``, the run through its plan).
    """

    name: str
    default: Any
    description: str
    choices: Sequence[str] | None = None
    low: float | None = None
    high: float | None = None
    read_only: bool = True
    check: Callable[[Any], str | None] | None = None
    dynamic: bool = False

    def problem(self, value) -> str | None:
        if self.choices is not None and value not in self.choices:
            return f"{self.name} = {value!r}: must be one of {list(self.choices)}"
        if isinstance(value, (int, float)) and not isinstance(value, bool):
            if value != value or value in (float("inf"), float("-inf")):
                return f"{self.name} = {value!r}: must be finite"
            if self.low is not None and value < self.low:
                return f"{self.name} = {value!r}: must be >= {self.low}"
            if self.high is not None and value > self.high:
                return f"{self.name} = {value!r}: must be <= {self.high}"
        return self.check(value) if self.check else None


def parse_check(parse: Callable[[Any], Any]) -> Callable[[Any], str | None]:
    """A :attr:`ParameterSpec.check` from a parser: the text of the ValueError ``parse(value)`` raises, or None."""

    def check(value) -> str | None:
        try:
            parse(value)
        except ValueError as exc:
            return str(exc)
        return None

    check.__doc__ = f"The error of {getattr(parse, '__name__', 'the parser')} for a value, or None."
    return check


def declare_parameters(node, specs: Sequence[ParameterSpec]) -> dict:
    """Declare ``specs`` on ``node``; return {name: value}; raise ValueError on a bad value."""
    from rcl_interfaces.msg import FloatingPointRange, IntegerRange, ParameterDescriptor, SetParametersResult
    from rclpy.exceptions import InvalidParameterTypeException, InvalidParameterValueException

    by_name = {s.name: s for s in specs}
    for s in specs:
        desc = ParameterDescriptor(description=s.description, read_only=s.read_only, dynamic_typing=s.dynamic)
        if s.choices is not None:
            desc.additional_constraints = "one of: " + ", ".join(s.choices)
        if isinstance(s.default, float) and (s.low is not None or s.high is not None):
            desc.floating_point_range = [
                FloatingPointRange(
                    from_value=float(s.low if s.low is not None else -1e308),
                    to_value=float(s.high if s.high is not None else 1e308),
                )
            ]
        elif (
            isinstance(s.default, int) and not isinstance(s.default, bool) and (s.low is not None or s.high is not None)
        ):
            desc.integer_range = [
                IntegerRange(
                    from_value=int(s.low if s.low is not None else -(2**62)),
                    to_value=int(s.high if s.high is not None else 2**62),
                )
            ]
        try:
            node.declare_parameter(s.name, s.default, desc)
        except (InvalidParameterValueException, InvalidParameterTypeException) as exc:
            # rclpy refuses an override outside the descriptor's range before our check runs:
            # report it the same way (one line naming node, parameter and value), not as a traceback.
            override = getattr(node, "_parameter_overrides", {}).get(s.name)
            value = override.value if override is not None else None
            problem = s.problem(value) if value is not None else None
            raise ValueError(f"node {node.get_fully_qualified_name()}: parameter {problem or exc}") from None

    def on_set(params):
        for p in params:
            spec = by_name.get(p.name)
            if spec is None:
                continue
            problem = spec.problem(p.value)
            if problem:
                return SetParametersResult(successful=False, reason=problem)
        return SetParametersResult(successful=True)

    values = {s.name: node.get_parameter(s.name).value for s in specs}
    for s in specs:
        problem = s.problem(values[s.name])
        if problem:
            raise ValueError(f"node {node.get_fully_qualified_name()}: parameter {problem}")
    node.add_on_set_parameters_callback(on_set)
    return values
