"""Parameter metadata on plain dataclasses: one definition per parameter, no rclpy.

A core config dataclass carries each field's description, range and choices; a node declares the same
dataclass as ROS parameters (picker_common.params.declare_params, optionally under a prefix) and passes
the validated instance on to the algorithm, so a default is written once, beside its meaning.

    @dataclass(frozen=True)
    class LoopConfig:
        rate_hz: float = field(default=30.0, metadata=param("control rate (Hz)", range=(1.0, 500.0),
                                                            dynamic=True))

`validate(cls, values)` applies the same checks without a ROS graph (tests, offline tools).
"""

from __future__ import annotations

import dataclasses
import math
import typing
from collections.abc import Mapping, Sequence
from typing import Any, TypeVar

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
    dynamic: bool = False,
) -> dict[str, Any]:
    """Metadata for a dataclass field that is a ROS parameter.

    `dynamic`: the node applies a new value at run time (through its set-parameters callback); every
    other parameter is read once at start-up and is declared read-only on the node.
    """
    return {"description": description, "range": range, "choices": tuple(choices) if choices else None,
            "read_only": read_only, "allow_nan": allow_nan, "dynamic": dynamic}


def meta_of(f: dataclasses.Field[Any]) -> dict[str, Any]:
    """The field's parameter metadata (a bare description when it has none)."""
    return dict(f.metadata) if f.metadata else param(f.name)


def element_type(tp: Any) -> tuple[type, bool]:
    """(element python type, is_array) of a field annotation: bool, int, float, str or a tuple/list of one."""
    origin = typing.get_origin(tp)
    if origin in (list, tuple, Sequence):
        (elem, *_) = typing.get_args(tp) or (float,)
        return elem, True
    if tp not in (bool, int, float, str):
        raise TypeError(f"unsupported parameter type {tp!r}")
    return tp, False


def check_value(name: str, value: Any, tp: Any, meta: Mapping[str, Any]) -> Any:
    """The value converted to the field's type, or ParameterError naming `name`."""
    elem, is_array = element_type(tp)
    if is_array and isinstance(value, (str, bytes)):
        raise ParameterError(f"parameter '{name}': expected a list of {elem.__name__}, got {value!r}")
    values: list[Any] = list(value) if is_array else [value]
    out = []
    for raw in values:
        v: Any = raw
        if elem is float and isinstance(v, int) and not isinstance(v, bool):
            v = float(v)
        if not isinstance(v, elem) or (elem is int and isinstance(v, bool)):
            raise ParameterError(f"parameter '{name}': expected {elem.__name__}, got {v!r}")
        if elem is float and not math.isfinite(typing.cast(float, v)) and not meta.get("allow_nan"):
            raise ParameterError(f"parameter '{name}': must be finite, got {v!r}")
        rng = meta.get("range")
        num = typing.cast(float, v)
        if rng is not None and elem in (int, float) and math.isfinite(num) and not (rng[0] <= num <= rng[1]):
            raise ParameterError(f"parameter '{name}': {v!r} is outside [{rng[0]}, {rng[1]}]")
        choices = meta.get("choices")
        if choices and v not in choices:
            raise ParameterError(f"parameter '{name}': {v!r} is not one of {', '.join(map(str, choices))}")
        out.append(v)
    return tuple(out) if is_array else out[0]


def default_of(f: dataclasses.Field[Any]) -> Any:
    if f.default is not dataclasses.MISSING:
        return f.default
    if f.default_factory is not dataclasses.MISSING:
        return f.default_factory()
    raise TypeError(f"parameter field '{f.name}' has no default")


def validate(cls: type[T], values: Mapping[str, Any] | None = None, prefix: str = "") -> T:
    """An instance of the dataclass `cls` from `values` (missing fields take their defaults), every field
    checked against its metadata; unknown keys are an error."""
    if not dataclasses.is_dataclass(cls):
        raise TypeError(f"{cls!r} is not a dataclass")
    values = dict(values or {})
    hints = typing.get_type_hints(cls)
    known = {f.name for f in dataclasses.fields(cls)}
    unknown = sorted(set(values) - known)
    if unknown:
        raise ParameterError(f"parameter '{prefix}{unknown[0]}': not a field of {cls.__name__}")
    kwargs = {}
    for f in dataclasses.fields(cls):
        v = values.get(f.name, default_of(f))
        kwargs[f.name] = check_value(prefix + f.name, v, hints[f.name], meta_of(f))
    return cls(**kwargs)  # type: ignore[return-value]


def dynamic_names(cls: type, prefix: str = "") -> tuple[str, ...]:
    """The prefixed names of the fields declared `dynamic`."""
    return tuple(prefix + f.name for f in dataclasses.fields(cls) if meta_of(f).get("dynamic"))


def replace_checked(cfg: T, changes: Mapping[str, Any], prefix: str = "") -> T:
    """A copy of the dataclass instance `cfg` with `changes` (field names without prefix) applied and
    checked; ParameterError when a value is invalid, breaks a cross-field rule of the dataclass (its
    __post_init__ raising ValueError) or the field is not dynamic."""
    cls = type(cfg)
    hints = typing.get_type_hints(cls)
    by_name = {f.name: f for f in dataclasses.fields(cls)}  # type: ignore[arg-type]
    checked = {}
    for name, v in changes.items():
        f = by_name.get(name)
        if f is None:
            raise ParameterError(f"parameter '{prefix}{name}': not a field of {cls.__name__}")
        meta = meta_of(f)
        if not meta.get("dynamic"):
            raise ParameterError(f"parameter '{prefix}{name}': read-only after start-up")
        checked[name] = check_value(prefix + name, v, hints[name], meta)
    try:
        return dataclasses.replace(cfg, **checked)  # type: ignore[type-var]
    except ParameterError:
        raise
    except ValueError as exc:  # the dataclass's own cross-field rules (__post_init__)
        names = ", ".join(prefix + n for n in checked)
        raise ParameterError(f"parameter '{names}': {exc}") from exc
