"""What the perception nodes share: the segmentation parameters declared on a node, node defaults for a
core parameter dataclass, and the FruitArray they publish.

Every parameter is defined once, on the core dataclass (picker_core.segmentation / stereo / mono_depth);
the nodes declare those dataclasses under the same names. The colour bands are flat parallel lists (one
entry per band) so that they fit ROS parameter types: band_stages[i], band_hue_lo[i], band_hue_hi[i],
band_sat_min[i], band_val_min[i] (picker_core.segmentation.HueBandLists).
"""

from __future__ import annotations

import dataclasses
import functools
import typing
from collections.abc import Callable, Sequence
from typing import Any, TypeVar

import numpy as np
from picker_common.params import declare_params
from picker_core.segmentation import PARAM_GROUPS, SegmentationParams, from_groups
from picker_interfaces.msg import Fruit, FruitArray
from rclpy.node import Node
from std_msgs.msg import Header

T = TypeVar("T")


def declare_segmentation(node: Node, prefix: str = "",
                         on_change: Callable[[SegmentationParams], None] | None = None,
                         **defaults: Any) -> SegmentationParams:
    """Declare every segmentation parameter on `node` (each group of picker_core.segmentation.PARAM_GROUPS,
    the named fields with the node's own `defaults`) and return them validated; ParameterError names a bad
    parameter. With `on_change`, the groups' dynamic thresholds stay writable: a change (validated within
    its group) is handed on as the whole new SegmentationParams."""
    groups: list[Any] = []
    for i, group in enumerate(PARAM_GROUPS):
        names = {f.name for f in dataclasses.fields(group)}
        own = {k: v for k, v in defaults.items() if k in names}
        live = None if on_change is None else functools.partial(_group_changed, groups, i, on_change)
        groups.append(declare_params(node, with_defaults(group, **own) if own else group, prefix, on_change=live))
    unknown = set(defaults) - {f.name for g in PARAM_GROUPS for f in dataclasses.fields(g)}
    if unknown:
        raise TypeError(f"no segmentation parameter {sorted(unknown)[0]!r}")
    return from_groups(groups)


def _group_changed(groups: list[Any], index: int, on_change: Callable[[SegmentationParams], None],
                   group: Any) -> None:
    groups[index] = group
    on_change(from_groups(groups))


def with_defaults(cls: type[T], **defaults: Any) -> type[T]:
    """A subclass of the frozen dataclass `cls` in which the named fields default to other values, with
    the same type, description, range and checks: a node whose defaults differ from the algorithm's."""
    fields = {f.name: f for f in dataclasses.fields(cls)}  # type: ignore[arg-type]
    unknown = sorted(set(defaults) - set(fields))
    if unknown:
        raise TypeError(f"{cls.__name__} has no field {unknown[0]!r}")
    hints = typing.get_type_hints(cls)
    spec = [(name, hints[name], dataclasses.field(default=value, metadata=fields[name].metadata))
            for name, value in defaults.items()]
    sub = dataclasses.make_dataclass(cls.__name__, spec, bases=(cls,), frozen=True)
    sub.__doc__ = cls.__doc__
    return typing.cast(type[T], sub)


def fruit_array(
    header: Header,
    source: str,
    positions: Sequence[np.ndarray],
    diameters: Sequence[float],
    stages: Sequence[int],
    ripeness: Sequence[float],
    confidence: Sequence[float],
) -> FruitArray:
    """A FruitArray with ids `<source>_<k>` (k in the order given; no tracking across frames)."""
    msg = FruitArray(header=header)
    for k, (p, d, s, r, c) in enumerate(zip(positions, diameters, stages, ripeness, confidence)):
        f = Fruit()
        f.id = f"{source}_{k}"
        f.position.x, f.position.y, f.position.z = (float(v) for v in p)
        f.diameter = float(d)
        f.stage = int(s)
        f.ripeness = float(np.clip(r, 0.0, 1.0))
        f.confidence = float(np.clip(c, 0.0, 1.0))
        f.source = source
        f.state = Fruit.STATE_UNKNOWN
        msg.fruits.append(f)
    return msg
