"""`ros2 action list|info|send_goal` of the fallback CLI (options and output of ros2action's Jazzy verbs:
tests/fixtures/ros2cli/README.md names the source of each format)."""

from __future__ import annotations

import argparse
import sys
import threading
import time
from typing import Any

import yaml

from .graph import CliError, Graph, add_common, expand
from .msgconv import SetFieldError, import_interface, set_fields, to_yaml

_STATUS = {1: "ACCEPTED", 2: "EXECUTING", 3: "CANCELING", 4: "SUCCEEDED", 5: "CANCELED", 6: "ABORTED"}


def _action_names(g: Graph) -> list[tuple[str, list[str]]]:
    from rclpy.action import get_action_names_and_types

    return sorted((n, list(t)) for n, t in get_action_names_and_types(g.node))


def action_list(args: argparse.Namespace) -> int:
    with Graph(args) as g:
        actions = g.settle(lambda: _action_names(g))
    if args.count_actions:
        print(len(actions))
        return 0
    for name, types in actions:
        print(f"{name} [{', '.join(types)}]" if args.show_types else name)
    return 0


def _clients_and_servers(g: Graph, action: str) -> tuple[list[tuple[str, list[str]]], list[tuple[str, list[str]]]]:
    from rclpy.action.graph import (
        get_action_client_names_and_types_by_node,
        get_action_server_names_and_types_by_node,
    )

    clients: list[tuple[str, list[str]]] = []
    servers: list[tuple[str, list[str]]] = []
    for name, ns in g.node.get_node_names_and_namespaces():
        fq = (ns.rstrip("/") + "/" + name) if ns != "/" else "/" + name
        for got, out in ((get_action_client_names_and_types_by_node(g.node, name, ns), clients),
                         (get_action_server_names_and_types_by_node(g.node, name, ns), servers)):
            out.extend((fq, list(types)) for n, types in got if n == action)
    return sorted(clients), sorted(servers)


def action_info(args: argparse.Namespace) -> int:
    action = expand(args.action_name)
    with Graph(args) as g:
        clients, servers = g.settle(lambda: _clients_and_servers(g, action))
    print(f"Action: {args.action_name}")
    for label, items in (("Action clients", clients), ("Action servers", servers)):
        print(f"{label}: {len(items)}")
        if not args.count:
            for name, types in items:
                print(f"    {name} [{', '.join(types)}]" if args.show_types else f"    {name}")
    return 0


def action_class(type_name: str) -> Any:
    try:
        action = import_interface(type_name, "action")
    except LookupError:
        raise CliError("The passed action type is invalid") from None
    if not (hasattr(action, "Goal") and hasattr(action, "Result") and hasattr(action, "Feedback")):
        raise CliError("The passed action type is invalid")
    return action


def _wait(future: Any, g: Graph) -> Any:
    while not future.done() and g.ok():
        time.sleep(0.01)
    return future.result() if future.done() else None


def action_send_goal(args: argparse.Namespace) -> int:
    from rclpy.action import ActionClient

    action = action_class(args.action_type)
    text = sys.stdin.read() if args.stdin else args.goal
    try:
        values = yaml.safe_load(text)
    except yaml.YAMLError as exc:
        raise CliError(f"Failed to populate message fields: {exc!r}") from None
    goal = action.Goal()
    try:
        set_fields(goal, values)
    except SetFieldError as exc:
        raise CliError(f"Failed to populate message fields: {exc!r}") from None
    lock = threading.Lock()

    def on_feedback(fb: Any) -> None:
        with lock:
            print(f"Feedback:\n    {to_yaml(fb.feedback)}", flush=True)

    with Graph(args) as g:
        client = ActionClient(g.node, action, args.action_name)
        handle = None
        try:
            print("Waiting for an action server to become available...", flush=True)
            while not client.wait_for_server(timeout_sec=1.0):  # as the genuine verb: until Ctrl-C
                if not g.ok():
                    return 0
            print(f"Sending goal:\n     {to_yaml(goal)}", flush=True)
            handle = _wait(client.send_goal_async(goal, on_feedback if args.feedback else None), g)
            if handle is None:
                raise CliError("Exception while sending goal: no response")
            if not handle.accepted:
                print("Goal was rejected.")
                handle = None
                return 0
            print(f"Goal accepted with ID: {bytes(handle.goal_id.uuid).hex()}\n", flush=True)
            result = _wait(handle.get_result_async(), g)
            if result is None:
                raise CliError("Exception while getting result: no response")
            handle = None
            with lock:
                print(f"Result:\n    {to_yaml(result.result)}")
                print(f"Goal finished with status: {_STATUS.get(int(result.status), 'UNKNOWN')}", flush=True)
        finally:
            if handle is not None and int(handle.status) in (1, 2) and g.ok():
                print("Canceling goal...")
                _wait(handle.cancel_goal_async(), g)
                print("Goal canceled.")
            client.destroy()
    return 0


def register(cmds: Any) -> None:
    """Add the `action` verbs to the subcommand group `cmds`."""
    act = cmds.add_parser("action", help="action verbs").add_subparsers(dest="verb", metavar="VERB")
    p = act.add_parser("list", help="Output a list of action names")
    add_common(p)
    p.add_argument("-t", "--show-types", action="store_true", help="Additionally show the action type")
    p.add_argument("-c", "--count-actions", action="store_true", help="Only display the number of actions")
    p.set_defaults(func=action_list)
    p = act.add_parser("info", help="Print information about an action")
    add_common(p)
    p.add_argument("action_name", help="Name of the ROS action to get info (e.g. '/fibonacci')")
    p.add_argument("-t", "--show-types", action="store_true", help="Additionally show the action type")
    p.add_argument("-c", "--count", action="store_true",
                   help="Only display the number of action clients and action servers")
    p.set_defaults(func=action_info)
    p = act.add_parser("send_goal", help="Send an action goal")
    add_common(p)
    p.add_argument("action_name", help="Name of the ROS action (e.g. '/fibonacci')")
    p.add_argument("action_type", help="Type of the ROS action (e.g. 'example_interfaces/action/Fibonacci')")
    group = p.add_mutually_exclusive_group()
    group.add_argument("goal", nargs="?", default="{}", help="Goal request values in YAML format")
    group.add_argument("--stdin", action="store_true", help="Read goal from standard input")
    p.add_argument("-f", "--feedback", action="store_true", help="Echo feedback messages for the goal")
    p.set_defaults(func=action_send_goal)
