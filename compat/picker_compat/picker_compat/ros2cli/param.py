"""`ros2 param list|get|set` of the fallback CLI, through rclpy's parameter client (genuine Jazzy output and
value typing)."""

from __future__ import annotations

import argparse
import sys
import time
from typing import Any

import yaml

from .graph import CliError, Graph, add_common, expand, is_hidden, split_node


def _param_client(g: Graph, node_name: str) -> Any:
    from rclpy.parameter_client import AsyncParameterClient

    name, ns = split_node(node_name)
    full = (ns.rstrip("/") + "/" + name) if ns != "/" else "/" + name
    client = AsyncParameterClient(g.node, full)
    if not client.wait_for_services(timeout_sec=max(g.spin_time, 10.0)):
        raise CliError("Node not found")
    return client


def _wait(future: Any, timeout: float = 10.0) -> Any:
    deadline = time.monotonic() + timeout
    while not future.done():
        if time.monotonic() > deadline:
            raise CliError("Exception while calling service of node: timed out")
        time.sleep(0.01)
    return future.result()


def param_list(args: argparse.Namespace) -> int:
    with Graph(args) as g:
        if args.node_name:
            targets = [expand(args.node_name)]
        else:
            targets = [n for n in g.settle(g.nodes) if not is_hidden(n)]
        for full in targets:
            try:
                client = _param_client(g, full)
            except CliError:
                if args.node_name:
                    raise
                continue
            res = _wait(client.list_parameters([], 0))
            names = sorted(res.result.names)
            if args.param_prefix:
                names = [n for n in names if n.startswith(args.param_prefix)]
            if not args.node_name:
                print(f"{full}:")
            for n in names:
                print(f"  {n}")
    return 0


_LABELS = {
    1: ("Boolean value is:", "bool_value"),
    2: ("Integer value is:", "integer_value"),
    3: ("Double value is:", "double_value"),
    4: ("String value is:", "string_value"),
    5: ("Byte values are:", "byte_array_value"),
    6: ("Boolean values are:", "bool_array_value"),
    7: ("Integer values are:", "integer_array_value"),
    8: ("Double values are:", "double_array_value"),
    9: ("String values are:", "string_array_value"),
}


def param_get(args: argparse.Namespace) -> int:
    with Graph(args) as g:
        client = _param_client(g, args.node_name)
        res = _wait(client.get_parameters([args.parameter_name]))
    if not res.values:
        raise CliError("Parameter not set")
    value = res.values[0]
    if value.type not in _LABELS:
        print("Parameter not set.")
        return 0
    label, attr = _LABELS[value.type]
    v = getattr(value, attr)
    if args.hide_type:
        print(v)
    else:
        print(label, v)
    return 0


def parameter_from_text(name: str, text: str) -> Any:
    """`ros2 param set` value semantics: YAML-typed (bool, int, float, homogeneous list), else a string."""
    from rclpy.parameter import Parameter

    try:
        v = yaml.safe_load(text)
    except yaml.YAMLError:
        v = text
    if isinstance(v, list) and v and all(isinstance(x, (int, float)) and not isinstance(x, bool) for x in v):
        if not all(isinstance(x, int) for x in v):
            v = [float(x) for x in v]
    ok_list = (
        isinstance(v, list)
        and v
        and len({type(x) for x in v}) == 1
        and isinstance(v[0], (bool, int, float, str))
    )
    if not (isinstance(v, (bool, int, float, str)) or ok_list):
        v = text
    return Parameter(name, value=v)


def param_set(args: argparse.Namespace) -> int:
    with Graph(args) as g:
        client = _param_client(g, args.node_name)
        res = _wait(client.set_parameters([parameter_from_text(args.parameter_name, args.value)]))
    r = res.results[0]
    if r.successful:
        print("Set parameter successful" + (": " + r.reason if r.reason else ""))
        return 0
    print("Set parameter failed" + (": " + r.reason if r.reason else ""), file=sys.stderr)
    return 1


def register(cmds: Any) -> None:
    """Add the `param` verbs to the subcommand group `cmds`."""
    prm = cmds.add_parser("param", help="param verbs").add_subparsers(dest="verb", metavar="VERB")
    p = prm.add_parser("list", help="Output a list of available parameters")
    add_common(p)
    p.add_argument("node_name", nargs="?")
    p.add_argument("--param-prefix", default="")
    p.set_defaults(func=param_list)
    p = prm.add_parser("get", help="Get parameter")
    add_common(p)
    p.add_argument("node_name")
    p.add_argument("parameter_name")
    p.add_argument("--hide-type", action="store_true")
    p.set_defaults(func=param_get)
    p = prm.add_parser("set", help="Set parameter")
    add_common(p)
    p.add_argument("node_name")
    p.add_argument("parameter_name")
    p.add_argument("value")
    p.set_defaults(func=param_set)
