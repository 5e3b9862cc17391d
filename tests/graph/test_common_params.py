"""picker_common.params on a real rclpy node: a dynamic field changes at run time through the set-parameters
callbacks (validated by its metadata, refused with the reason), every other field is read-only."""

from __future__ import annotations

from dataclasses import dataclass, field

from picker_common.params import declare_params, param
from rclpy.parameter import Parameter


@dataclass(frozen=True)
class _Cfg:
    rate_hz: float = field(default=5.0, metadata=param("rate (Hz)", range=(0.5, 50.0), dynamic=True))
    mode: str = field(default="a", metadata=param("mode", choices=("a", "b"), dynamic=True))
    frame: str = field(default="map", metadata=param("frame (read once)"))


def test_dynamic_fields_apply_and_static_ones_refuse(node) -> None:  # noqa: ANN001
    seen: list[_Cfg] = []
    cfg = declare_params(node, _Cfg, prefix="x.", on_change=seen.append)
    assert cfg == _Cfg()
    assert not node.describe_parameter("x.rate_hz").read_only
    assert node.describe_parameter("x.frame").read_only

    ok = node.set_parameters([Parameter("x.rate_hz", value=12)])[0]  # an integer literal for a double
    assert ok.successful, ok.reason
    assert seen[-1].rate_hz == 12.0 and isinstance(seen[-1].rate_hz, float) and seen[-1].frame == "map"

    bad = node.set_parameters([Parameter("x.mode", value="c")])[0]
    assert not bad.successful and "x.mode" in bad.reason and "not one of a, b" in bad.reason
    assert node.get_parameter("x.mode").value == "a" and len(seen) == 1

    out_of_range = node.set_parameters([Parameter("x.rate_hz", value=99.0)])[0]
    assert not out_of_range.successful and node.get_parameter("x.rate_hz").value == 12

    ro = node.set_parameters([Parameter("x.frame", value="odom")])[0]
    assert not ro.successful and "read-only" in ro.reason and len(seen) == 1

    # Two changes at once arrive as one new configuration.
    both = node.set_parameters_atomically([Parameter("x.rate_hz", value=2.5), Parameter("x.mode", value="b")])
    assert both.successful and seen[-1] == _Cfg(rate_hz=2.5, mode="b")


def test_without_callback_every_field_is_read_only(node) -> None:  # noqa: ANN001
    declare_params(node, _Cfg)
    res = node.set_parameters([Parameter("rate_hz", value=7.0)])[0]
    assert not res.successful and "read-only" in res.reason
