"""Typed node parameters: a frozen dataclass declares names, defaults, ranges and descriptions once.

    @dataclass(frozen=True)
    class Params:
        rate_hz: float = field(default=30.0, metadata=param("control rate (Hz)", range=(1.0, 500.0)))
        mode: str = field(default="a", metadata=param("mode", choices=("a", "b")))

    cfg = declare_params(node, Params)        # raises ParameterError naming the bad parameter

Values come from `--ros-args --params-file` / `-p` like any ROS parameter; ranges are also published in the
descriptors so `ros2 param describe` and `ros2 param set` see and enforce them.
"""

from __future__ import annotations

import dataclasses
import math
import typing
from collections.abc import Sequence
from typing import Any, TypeVar

from rcl_interfaces.msg import FloatingPointRange, IntegerRange, ParameterDescriptor, ParameterType
from rclpy.exceptions import InvalidParameterTypeException, InvalidParameterValueException, ParameterException
from rclpy.node import Node

T = TypeVar("T")


class ParameterError(ValueError):
    """An invalid parameter value; the message names the parameter."""


def param(
    description: str,
    *,
    range: tuple[float, float] | None = None,  # noqa: A002 - mirrors the ROS descriptor field
    choices: Sequence[str] | None = None,
    read_only: bool = False,
    allow_nan: bool = False,
) -> dict[str, Any]:
    """Metadata for a dataclass field that is a ROS parameter."""
    return {"description": description, "range": range, "choices": tuple(choices) if choices else None,
            "read_only": read_only, "allow_nan": allow_nan}


_TYPES = {
    bool: ParameterType.PARAMETER_BOOL,
    int: ParameterType.PARAMETER_INTEGER,
    float: ParameterType.PARAMETER_DOUBLE,
    str: ParameterType.PARAMETER_STRING,
}
_ARRAY_TYPES = {
    bool: ParameterType.PARAMETER_BOOL_ARRAY,
    int: ParameterType.PARAMETER_INTEGER_ARRAY,
    float: ParameterType.PARAMETER_DOUBLE_ARRAY,
    str: ParameterType.PARAMETER_STRING_ARRAY,
}


def _ros_type(tp: Any) -> tuple[int, type, bool]:
    """(ParameterType, element python type, is_array) for a field annotation."""
    origin = typing.get_origin(tp)
    if origin in (list, tuple, Sequence):
        (elem, *_) = typing.get_args(tp) or (float,)
        return _ARRAY_TYPES[elem], elem, True
    return _TYPES[tp], tp, False


def descriptor_for(name: str, tp: Any, meta: dict[str, Any]) -> ParameterDescriptor:
    ptype, elem, is_array = _ros_type(tp)
    # Doubles accept integer literals (`-p rtf:=0`): declared with dynamic typing, checked by _check.
    d = ParameterDescriptor(name=name, type=ptype, description=meta.get("description", ""),
                            read_only=bool(meta.get("read_only", False)),
                            dynamic_typing=(elem is float and not is_array))
    rng = meta.get("range")
    if rng is not None and not is_array:
        if elem is int:
            d.integer_range = [IntegerRange(from_value=int(rng[0]), to_value=int(rng[1]), step=1)]
        elif elem is float:
            d.floating_point_range = [FloatingPointRange(from_value=float(rng[0]), to_value=float(rng[1]),
                                                         step=0.0)]
    if meta.get("choices"):
        d.additional_constraints = "one of: " + ", ".join(meta["choices"])
    elif rng is not None:
        d.additional_constraints = f"in [{rng[0]}, {rng[1]}]"
    return d


def _check(name: str, value: Any, elem: type, is_array: bool, meta: dict[str, Any]) -> Any:
    values = list(value) if is_array else [value]
    out = []
    for v in values:
        if elem is float and isinstance(v, int) and not isinstance(v, bool):
            v = float(v)
        if not isinstance(v, elem) or (elem is int and isinstance(v, bool)):
            raise ParameterError(f"parameter '{name}': expected {elem.__name__}, got {v!r}")
        if elem is float and not math.isfinite(v) and not meta.get("allow_nan"):
            raise ParameterError(f"parameter '{name}': must be finite, got {v!r}")
        rng = meta.get("range")
        if rng is not None and elem in (int, float) and math.isfinite(v) and not (rng[0] <= v <= rng[1]):
            raise ParameterError(f"parameter '{name}': {v!r} is outside [{rng[0]}, {rng[1]}]")
        choices = meta.get("choices")
        if choices and v not in choices:
            raise ParameterError(f"parameter '{name}': {v!r} is not one of {', '.join(map(str, choices))}")
        out.append(v)
    return tuple(out) if is_array else out[0]


def declare_params(node: Node, cls: type[T], prefix: str = "") -> T:
    """Declare every field of the frozen dataclass `cls` on `node` and return the validated values."""
    if not dataclasses.is_dataclass(cls):
        raise TypeError(f"{cls!r} is not a dataclass")
    hints = typing.get_type_hints(cls)
    values: dict[str, Any] = {}
    for f in dataclasses.fields(cls):
        meta = dict(f.metadata) if f.metadata else param(f.name)
        name = prefix + f.name
        tp = hints[f.name]
        default = f.default if f.default is not dataclasses.MISSING else f.default_factory()  # type: ignore[misc]
        ptype, elem, is_array = _ros_type(tp)
        if is_array:
            default = list(default)
        try:
            node.declare_parameter(name, default, descriptor_for(name, tp, meta))
        except (InvalidParameterValueException, InvalidParameterTypeException, ParameterException) as exc:
            raise ParameterError(f"parameter '{name}': {exc}") from exc
        p = node.get_parameter(name)
        int_for_float = elem is float and not is_array and p.type_ == p.Type.INTEGER
        if p.type_ != p.Type.NOT_SET and int(p.type_.value) != int(ptype) and not int_for_float:
            raise ParameterError(f"parameter '{name}': expected type {elem.__name__}"
                                 f"{'[]' if is_array else ''}, got {p.value!r}")
        values[f.name] = _check(name, p.value, elem, is_array, meta)
    return cls(**values)
