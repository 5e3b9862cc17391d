"""Typed node parameters: a frozen dataclass declares names, defaults, ranges and descriptions once.

The metadata and the checks are pure (picker_core.params), so the algorithm's own config dataclass is the
definition; this module only declares it on a node.

    @dataclass(frozen=True)
    class Params:
        rate_hz: float = field(default=30.0, metadata=param("control rate (Hz)", range=(1.0, 500.0)))
        mode: str = field(default="a", metadata=param("mode", choices=("a", "b")))

    cfg = declare_params(node, Params)        # raises ParameterError naming the bad parameter
    cfg = declare_params(node, Params, on_change=self._apply)   # dynamic fields change at run time

Values come from `--ros-args --params-file` / `-p` like any ROS parameter; ranges are also published in the
descriptors so `ros2 param describe` and `ros2 param set` see and enforce them.

Run-time changes: a field declared `param(..., dynamic=True)` is writable when the node passes `on_change`;
a `ros2 param set` of it is validated against the field's metadata (picker_core.params.replace_checked; a bad
value is refused with the reason) and, once stored, `on_change(new_config)` is called with the whole updated
dataclass. Every other field is declared read-only, so `ros2 param set` refuses it instead of storing a value
that nothing would ever read.
"""

from __future__ import annotations

import dataclasses
import typing
from collections.abc import Callable, Sequence
from typing import Any, Generic, TypeVar

from picker_core.params import ParameterError, check_value, meta_of, param, replace_checked
from rcl_interfaces.msg import (
    FloatingPointRange,
    IntegerRange,
    ParameterDescriptor,
    ParameterType,
    SetParametersResult,
)
from rclpy.exceptions import InvalidParameterTypeException, InvalidParameterValueException, ParameterException
from rclpy.node import Node

T = TypeVar("T")

__all__ = ["ParameterError", "declare_params", "descriptor_for", "param"]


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


def descriptor_for(name: str, tp: Any, meta: dict[str, Any], writable: bool = False) -> ParameterDescriptor:
    """The ROS descriptor of one field; read-only unless `writable` (a dynamic field with a callback)."""
    ptype, elem, is_array = _ros_type(tp)
    # Doubles accept integer literals (`-p rtf:=0`): declared with dynamic typing, checked by check_value.
    d = ParameterDescriptor(name=name, type=ptype, description=meta.get("description", ""),
                            read_only=bool(meta.get("read_only", False)) or not writable,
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


def declare_params(node: Node, cls: type[T], prefix: str = "",
                   on_change: Callable[[T], None] | None = None) -> T:
    """Declare every field of the frozen dataclass `cls` on `node` and return the validated values.

    With `on_change`, the fields declared `dynamic` stay writable and a change is applied through it (see the
    module docstring); without it, or for any other field, the parameter is read-only."""
    if not dataclasses.is_dataclass(cls):
        raise TypeError(f"{cls!r} is not a dataclass")
    hints = typing.get_type_hints(cls)
    values: dict[str, Any] = {}
    for f in dataclasses.fields(cls):
        meta = meta_of(f)
        name = prefix + f.name
        tp = hints[f.name]
        default = f.default if f.default is not dataclasses.MISSING else f.default_factory()  # type: ignore[misc]
        ptype, elem, is_array = _ros_type(tp)
        if is_array:
            default = list(default)
        writable = on_change is not None and bool(meta.get("dynamic"))
        try:
            node.declare_parameter(name, default, descriptor_for(name, tp, meta, writable))
        except (InvalidParameterValueException, InvalidParameterTypeException, ParameterException) as exc:
            raise ParameterError(f"parameter '{name}': {exc}") from exc
        p = node.get_parameter(name)
        int_for_float = elem is float and not is_array and p.type_ == p.Type.INTEGER
        if p.type_ != p.Type.NOT_SET and int(p.type_.value) != int(ptype) and not int_for_float:
            raise ParameterError(f"parameter '{name}': expected type {elem.__name__}"
                                 f"{'[]' if is_array else ''}, got {p.value!r}")
        values[f.name] = check_value(name, p.value, tp, meta)
    cfg = cls(**values)
    if on_change is not None and any(meta_of(f).get("dynamic") for f in dataclasses.fields(cls)):
        _LiveParams(node, cfg, prefix, on_change)
    return cfg


class _LiveParams(Generic[T]):
    """The dynamic fields of one declared dataclass: validated before a set, applied after it.

    Validation runs in the node's on-set callback (a refusal names the parameter and the reason; other
    callbacks' parameters are left alone); the change is applied in the post-set callback, i.e. only once
    every callback accepted and the values are stored, so the node never runs with a value that ROS refused.
    """

    def __init__(self, node: Node, cfg: T, prefix: str, on_change: Callable[[T], None]) -> None:
        self.cfg = cfg
        self._log = node.get_logger()
        self._prefix = prefix
        self._on_change = on_change
        self._fields = {prefix + f.name: f.name for f in dataclasses.fields(cfg)}  # type: ignore[arg-type]
        node.add_on_set_parameters_callback(self._validate)
        node.add_post_set_parameters_callback(self._apply)

    def _changes(self, parameters: Sequence[Any]) -> dict[str, Any]:
        return {self._fields[p.name]: p.value for p in parameters if p.name in self._fields}

    def _validate(self, parameters: list[Any]) -> SetParametersResult:
        changes = self._changes(parameters)
        if changes:
            try:
                replace_checked(self.cfg, changes, self._prefix)
            except ParameterError as exc:
                return SetParametersResult(successful=False, reason=str(exc))
        return SetParametersResult(successful=True)

    def _apply(self, parameters: list[Any]) -> None:
        changes = self._changes(parameters)
        if changes:
            self.cfg = replace_checked(self.cfg, changes, self._prefix)
            self._on_change(self.cfg)
            self._log.info("parameters applied: " + ", ".join(f"{self._prefix}{k}={v!r}" for k, v in changes.items()))
