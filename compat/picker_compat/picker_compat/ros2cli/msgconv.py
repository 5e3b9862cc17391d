"""ROS message <-> ordered dict / YAML, as the genuine `ros2 topic echo` and `ros2 topic pub` do it.

rosidl_runtime_py is not on PyPI, so this reimplements its conversions on the rosidl-generated Python
classes (duck-typed: `get_fields_and_field_types()`, `SLOT_TYPES`): same field order, same truncation
(`...` after `truncate_length` elements), same YAML (PyYAML block style, unbounded width). No rclpy import.
"""

from __future__ import annotations

import array
import importlib
import sys
from collections import OrderedDict
from typing import Any

import numpy as np
import yaml

DEFAULT_TRUNCATE_LENGTH = 128


class SetFieldError(ValueError):
    """A value could not be assigned to a message field; names the field path."""

    def __init__(self, field: str, reason: str) -> None:
        super().__init__(f"Failed to populate field '{field}': {reason}")
        self.field = field


class _Dumper(yaml.SafeDumper):
    """PyYAML dumper that keeps OrderedDict order (the genuine CLI registers the same representer)."""


def _represent_ordered(dumper: yaml.SafeDumper, data: OrderedDict[str, Any]) -> yaml.Node:
    return dumper.represent_mapping("tag:yaml.org,2002:map", list(data.items()))


_Dumper.add_representer(OrderedDict, _represent_ordered)


def is_message(value: Any) -> bool:
    return hasattr(value, "get_fields_and_field_types") and hasattr(value, "SLOT_TYPES")


def _type_name(slot: Any) -> str:
    value_type = getattr(slot, "value_type", slot)
    if hasattr(value_type, "typename"):
        return str(value_type.typename)
    if hasattr(value_type, "namespaced_name"):
        return "/".join(value_type.namespaced_name())
    cls = type(value_type).__name__
    return "wstring" if "WString" in cls else ("string" if "String" in cls else "unknown")


def _abbreviate(value: Any, slot: Any) -> str:
    cls = type(slot).__name__
    name = _type_name(slot)
    if cls == "Array":
        return f"<array type: {name}[{slot.size}]>"
    if cls == "BoundedSequence":
        return f"<sequence type: {name}[{slot.maximum_size}], length: {len(value)}>"
    return f"<sequence type: {name}, length: {len(value)}>"


def _convert(value: Any, slot: Any, truncate: int | None, no_arr: bool, no_str: bool) -> Any:
    if isinstance(value, bytes):
        text = "".join(chr(c) for c in (value if truncate is None else value[:truncate]))
        return text + "..." if truncate is not None and len(value) > truncate else text
    if isinstance(value, str):
        if no_str:
            return f"<string length: <{len(value)}>>"
        return value[:truncate] + "..." if truncate is not None and len(value) > truncate else value
    if isinstance(value, (list, tuple, array.array, np.ndarray)):
        if no_arr and slot is not None:
            return _abbreviate(value, slot)
        seq = list(value)
        cut = truncate is not None and len(seq) > truncate
        if cut:
            seq = seq[:truncate]
        out = [_convert(v, None, truncate, no_arr, no_str) for v in seq]
        if cut:
            out.append("...")
        return tuple(out) if isinstance(value, tuple) else out
    if isinstance(value, np.generic):
        return value.item()
    if isinstance(value, (bool, int, float)):
        return value
    if is_message(value):
        return to_ordered(value, truncate, no_arr, no_str)
    return value


def to_ordered(
    msg: Any, truncate_length: int | None = None, no_arr: bool = False, no_str: bool = False
) -> OrderedDict[str, Any]:
    """Fields in .msg order, nested messages as nested OrderedDicts, arrays as lists."""
    out: OrderedDict[str, Any] = OrderedDict()
    for name, slot in zip(msg.get_fields_and_field_types().keys(), msg.SLOT_TYPES):
        out[name] = _convert(getattr(msg, name, None), slot, truncate_length, no_arr, no_str)
    return out


def to_yaml(
    msg: Any,
    truncate_length: int | None = DEFAULT_TRUNCATE_LENGTH,
    no_arr: bool = False,
    no_str: bool = False,
    flow_style: bool = False,
) -> str:
    """YAML text of a message (ends with a newline), as `ros2 topic echo` prints it before `---`."""
    return yaml.dump(
        to_ordered(msg, truncate_length, no_arr, no_str),
        Dumper=_Dumper,
        allow_unicode=True,
        width=sys.maxsize,
        default_flow_style=flow_style,
    )


def to_csv(msg: Any, truncate_length: int | None = DEFAULT_TRUNCATE_LENGTH) -> str:
    def flat(v: Any) -> list[str]:
        if is_message(v):
            return [s for name in v.get_fields_and_field_types() for s in flat(getattr(v, name))]
        if isinstance(v, (list, tuple, array.array, np.ndarray)):
            seq = list(v)
            items = [s for x in seq[:truncate_length] for s in flat(x)]
            return items + (["..."] if truncate_length is not None and len(seq) > truncate_length else [])
        return [str(v.item() if isinstance(v, np.generic) else v)]

    return ",".join(flat(msg))


def import_interface(type_name: str, kind: str) -> Any:
    """`pkg/KIND/Name` (or `pkg/Name`) -> the generated class of a msg, srv or action; LookupError
    when the name is malformed or its package does not import."""
    parts = type_name.split("/")
    if len(parts) == 2:
        parts = [parts[0], kind, parts[1]]
    if len(parts) != 3 or not all(parts):
        raise LookupError(f"'{type_name}' is not PKG/{kind}/NAME")
    try:
        return getattr(importlib.import_module(f"{parts[0]}.{parts[1]}"), parts[2])
    except (ImportError, AttributeError, ValueError):
        raise LookupError(f"'{type_name}' does not import") from None


def message_class(type_name: str) -> Any:
    """`'std_msgs/msg/String'` (or `std_msgs/String`) -> the generated Python class."""
    try:
        return import_interface(type_name, "msg")
    except LookupError:
        raise ValueError(
            f"The message type '{type_name}' is invalid (is its package built and sourced?)"
        ) from None


def _slot_class(slot: Any) -> Any | None:
    value_type = getattr(slot, "value_type", slot)
    if hasattr(value_type, "namespaced_name"):
        ns = value_type.namespaced_name()
        return message_class("/".join(ns))
    return None


def set_fields(msg: Any, values: Any, path: str = "") -> None:
    """Fill `msg` from a dict (YAML-parsed), recursively; SetFieldError names the failing field."""
    if values is None:
        return
    if not isinstance(values, dict):
        raise SetFieldError(path or "<message>", f"expected a mapping, got {values!r}")
    fields = dict(zip(msg.get_fields_and_field_types().keys(), msg.SLOT_TYPES))
    for key, value in values.items():
        fpath = f"{path}.{key}" if path else str(key)
        if key not in fields:
            raise SetFieldError(fpath, f"{type(msg).__name__} has no field '{key}'")
        slot = fields[key]
        current = getattr(msg, key)
        try:
            if is_message(current):
                set_fields(current, value, fpath)
                continue
            cls = _slot_class(slot)
            if cls is not None and isinstance(value, list):
                items = []
                for i, v in enumerate(value):
                    item = cls()
                    set_fields(item, v, f"{fpath}[{i}]")
                    items.append(item)
                setattr(msg, key, items)
            elif isinstance(current, bool):
                setattr(msg, key, bool(value))
            elif isinstance(current, float):
                setattr(msg, key, float(value))
            elif isinstance(current, int):
                setattr(msg, key, int(value))
            elif isinstance(current, str):
                setattr(msg, key, str(value))
            else:
                setattr(msg, key, value)
        except SetFieldError:
            raise
        except (TypeError, ValueError, AssertionError) as exc:
            raise SetFieldError(fpath, str(exc) or type(exc).__name__) from None


def get_field(msg: Any, dotted: str) -> Any:
    """`--field pose.pose.position` of a message; ValueError naming the bad part."""
    value = msg
    for part in [p for p in dotted.split(".") if p]:
        try:
            value = getattr(value, part)
        except AttributeError as exc:
            raise ValueError(f"Invalid field '{dotted}': {exc}") from None
    return value
