"""`ros2 node list|info` of the fallback CLI (genuine Jazzy options and output)."""

from __future__ import annotations

import argparse
from collections.abc import Sequence
from typing import Any

from .graph import CliError, Graph, add_common, is_hidden, split_node


def node_list(args: argparse.Namespace) -> int:
    with Graph(args) as g:
        nodes = g.settle(g.nodes)
    shown = [n for n in nodes if args.all or not is_hidden(n)]
    if args.count_nodes:
        print(len(shown))
        return 0
    for n in shown:
        print(n)
    return 0


def _print_names(items: Sequence[tuple[str, Sequence[str]]], hidden: bool) -> None:
    lines = [f"    {n}: {', '.join(t)}" for n, t in sorted(items) if hidden or not is_hidden(n)]
    print(*lines, sep="\n")


def node_info(args: argparse.Namespace) -> int:
    from rclpy.action.graph import (
        get_action_client_names_and_types_by_node,
        get_action_server_names_and_types_by_node,
    )

    name, ns = split_node(args.node_name)
    full = (ns.rstrip("/") + "/" + name) if ns != "/" else "/" + name
    with Graph(args) as g:
        nodes = g.settle(g.nodes, ready=lambda s: full in s)
        if full not in nodes:
            raise CliError(f"Unable to find node '{args.node_name}'")
        n = g.node
        snap = lambda: (  # noqa: E731
            n.get_subscriber_names_and_types_by_node(name, ns),
            n.get_publisher_names_and_types_by_node(name, ns),
            n.get_service_names_and_types_by_node(name, ns),
        )
        g.settle(snap)
        subs, pubs, srvs = snap()
        clients = n.get_client_names_and_types_by_node(name, ns)
        act_srv = get_action_server_names_and_types_by_node(n, name, ns)
        act_cli = get_action_client_names_and_types_by_node(n, name, ns)
    hidden = args.include_hidden
    print(full)
    print("  Subscribers:")
    _print_names(subs, hidden)
    print("  Publishers:")
    _print_names(pubs, hidden)
    print("  Service Servers:")
    _print_names(srvs, hidden)
    print("  Service Clients:")
    _print_names(clients, hidden)
    print("  Action Servers:")
    _print_names(act_srv, hidden)
    print("  Action Clients:")
    _print_names(act_cli, hidden)
    return 0


def register(cmds: Any) -> None:
    """Add the `node` verbs to the subcommand group `cmds`."""
    node = cmds.add_parser("node", help="node verbs").add_subparsers(dest="verb", metavar="VERB")
    p = node.add_parser("list", help="Output a list of available nodes")
    add_common(p)
    p.add_argument("-a", "--all", action="store_true")
    p.add_argument("-c", "--count-nodes", action="store_true")
    p.set_defaults(func=node_list)
    p = node.add_parser("info", help="Output information about a node")
    add_common(p)
    p.add_argument("node_name")
    p.add_argument("--include-hidden", action="store_true")
    p.set_defaults(func=node_info)
