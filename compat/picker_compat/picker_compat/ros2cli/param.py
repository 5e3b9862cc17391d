"""`ros2 param list|get|set|describe|dump|load` of the fallback CLI, through rclpy's parameter client (genuine
Jazzy output and value typing; tests/fixtures/ros2cli/README.md names the source of each format)."""

from __future__ import annotations

import argparse
import os
import sys
import time
from pathlib import Path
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
    # The genuine verb reports a refusal on stderr and still exits 0.
    print("Setting parameter failed" + (": " + r.reason if r.reason else ""), file=sys.stderr)
    return 0


_TYPE_NAMES = {
    0: "not set", 1: "boolean", 2: "integer", 3: "double", 4: "string", 5: "byte array", 6: "boolean array",
    7: "integer array", 8: "double array", 9: "string array",
}  # fmt: skip


def _full_name(node_name: str) -> str:
    name, ns = split_node(node_name)
    return (ns.rstrip("/") + "/" + name) if ns != "/" else "/" + name


def _require_node(g: Graph, full: str, hidden: bool) -> None:
    nodes = g.settle(g.nodes, ready=lambda s: full in s)
    if full not in nodes or (is_hidden(full) and not hidden):
        raise CliError("Node not found")


def param_describe(args: argparse.Namespace) -> int:
    full = _full_name(args.node_name)
    with Graph(args) as g:
        _require_node(g, full, args.include_hidden_nodes)
        res = _wait(_param_client(g, full).describe_parameters(args.parameter_names))
    for d in res.descriptors:
        print("Parameter name:", d.name)
        print("  Type:", _TYPE_NAMES.get(int(d.type), "not set"))
        if d.description:
            print("  Description:", d.description)
        print("  Constraints:")
        if d.read_only:
            print("    Read only: true")
        ranges = list(d.floating_point_range) + list(d.integer_range)
        if ranges:
            print("    Min value:", ranges[0].from_value)
            print("    Max value:", ranges[0].to_value)
            if ranges[0].step:
                print("    Step:", ranges[0].step)
        if d.additional_constraints:
            print("    Additional constraints:", d.additional_constraints)
    return 0


def _insert(tree: dict[str, Any], name: str, value: Any) -> None:
    head, dot, rest = name.partition(".")
    if dot:
        _insert(tree.setdefault(head, {}), rest, value)
    else:
        tree[name] = value


def param_dump(args: argparse.Namespace) -> int:
    from rclpy.parameter import parameter_value_to_python

    full = _full_name(args.node_name)
    if not os.path.isdir(args.output_dir):
        raise CliError(f"'{args.output_dir}' is not a valid directory.")
    with Graph(args) as g:
        _require_node(g, full, args.include_hidden_nodes)
        client = _param_client(g, full)
        names = sorted(_wait(client.list_parameters([], 0)).result.names)
        values = _wait(client.get_parameters(names)).values
    tree: dict[str, Any] = {}
    for name, value in zip(names, values):
        _insert(tree, name, parameter_value_to_python(value))
    text = yaml.dump({full: {"ros__parameters": tree}}, default_flow_style=False)
    if args.print:
        print("WARNING: '--print' is deprecated; this utility prints to stdout by default", file=sys.stderr)
    if args.output_dir == ".":
        print(text)
        return 0
    print("WARNING: '--output-dir' is deprecated; use redirection to save to a file", file=sys.stderr)
    path = Path(args.output_dir) / (full.lstrip("/").replace("/", "__") + ".yaml")
    print("Saving to: ", path)
    path.write_text(text, encoding="utf-8")
    return 0


def param_load(args: argparse.Namespace) -> int:
    from rclpy.parameter import parameter_dict_from_yaml_file

    full = _full_name(args.node_name)
    try:
        params = list(parameter_dict_from_yaml_file(args.parameter_file, args.use_wildcard,
                                                    target_nodes=[full]).values())
    except (OSError, RuntimeError, ValueError, yaml.YAMLError) as exc:
        raise CliError(str(exc)) from None
    with Graph(args) as g:
        _require_node(g, full, args.include_hidden_nodes)
        res = _wait(_param_client(g, full).set_parameters(params))
    for p, r in zip(params, res.results):  # the genuine verb exits 0 whatever each result says
        if r.successful:
            print(f"Set parameter {p.name} successful" + (": " + r.reason if r.reason else ""))
        else:
            print(f"Set parameter {p.name} failed" + (": " + r.reason if r.reason else ""), file=sys.stderr)
    return 0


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
    p = prm.add_parser("describe", help="Show descriptive information about declared parameters")
    add_common(p)
    p.add_argument("node_name", help="Name of the ROS node")
    p.add_argument("--include-hidden-nodes", action="store_true", help="Consider hidden nodes as well")
    p.add_argument("parameter_names", nargs="+", help="Names of the parameters")
    p.set_defaults(func=param_describe)
    p = prm.add_parser("dump", help="Show all of the parameters of a node in a YAML file format")
    add_common(p)
    p.add_argument("node_name", help="Name of the ROS node")
    p.add_argument("--include-hidden-nodes", action="store_true", help="Consider hidden nodes as well")
    p.add_argument("--output-dir", default=".", help="DEPRECATED: the directory to save the file in")
    p.add_argument("--print", action="store_true", help="DEPRECATED: does nothing")
    p.set_defaults(func=param_dump)
    p = prm.add_parser("load", help="Load parameter file for a node")
    add_common(p)
    p.add_argument("node_name", help="Name of the ROS node")
    p.add_argument("--include-hidden-nodes", action="store_true", help="Consider hidden nodes as well")
    p.add_argument("parameter_file", help="Parameter file")
    p.add_argument("--use-wildcard", action="store_true",
                   help="Load parameters in the '/**' namespace into the node")
    p.set_defaults(func=param_load)
