"""One entry-point shape for every node: init, build, spin, clean shutdown, one readable line on failure."""

from __future__ import annotations

import sys
from collections.abc import Callable

import rclpy
from rclpy.executors import ExternalShutdownException, MultiThreadedExecutor, SingleThreadedExecutor
from rclpy.node import Node

from picker_common.params import ParameterError

# Overrides every node accepts without declaring them itself (rclpy's own, and QoS overrides).
_BUILTIN_PARAMETERS = ("use_sim_time", "start_type_description_service")


def reject_unknown_overrides(node: Node) -> None:
    """A parameter given on the command line or in a params file that the node never declared is a typo
    (ROS would ignore it silently): fail naming it."""
    overrides = set(getattr(node, "_parameter_overrides", {}) or {})
    unknown = sorted(n for n in overrides
                     if not node.has_parameter(n) and n not in _BUILTIN_PARAMETERS
                     and not n.startswith("qos_overrides."))
    if unknown:
        raise ParameterError(f"{', '.join(repr(n) for n in unknown)}: not a parameter of node "
                             f"'{node.get_name()}'")


def run_node(factory: Callable[[], Node], args: list[str] | None = None, *, threads: int = 1) -> int:
    """Run the node built by `factory` until shutdown; returns the process exit code."""
    rclpy.init(args=args)
    node: Node | None = None
    code = 0
    try:
        executor = MultiThreadedExecutor(num_threads=threads) if threads > 1 else SingleThreadedExecutor()
        node = factory()
        reject_unknown_overrides(node)
        executor.add_node(node)
        executor.spin()
    except ParameterError as exc:
        print(f"[FATAL] invalid parameter: {exc}", file=sys.stderr)
        code = 2
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    except Exception:
        # SIGINT/SIGTERM shut the context down while a callback was publishing: that is a clean stop.
        if rclpy.ok():
            raise
    finally:
        if node is not None:
            node.destroy_node()
        rclpy.try_shutdown()
    return code
