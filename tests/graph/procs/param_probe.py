"""Test process: a node whose parameters come from a ranged dataclass (the toolkit's declare_params)."""

from dataclasses import dataclass, field

from picker_common.node_main import run_node
from picker_common.params import declare_params, param
from rclpy.node import Node


@dataclass(frozen=True)
class ProbeParams:
    rate_hz: float = field(default=10.0, metadata=param("loop rate (Hz)", range=(1.0, 100.0)))
    retries: int = field(default=2, metadata=param("retries", range=(0, 5)))
    mode: str = field(default="stereo", metadata=param("source", choices=("stereo", "fixed", "both")))
    heights: list[float] = field(default_factory=lambda: [0.5, 1.0], metadata=param("survey heights (m)"))


class ParamProbe(Node):
    def __init__(self) -> None:
        super().__init__("param_probe")
        self.cfg = declare_params(self, ProbeParams)
        self.get_logger().info(f"configured {self.cfg}")


if __name__ == "__main__":
    raise SystemExit(run_node(ParamProbe))
