"""`ros2 service list|type|find|call` of the fallback CLI (options and output of ros2service's Jazzy verbs:
tests/fixtures/ros2cli/README.md names the source of each format)."""

from __future__ import annotations

import argparse
import sys
import time
from typing import Any

import yaml

from .graph import CliError, Graph, add_common, is_hidden
from .msgconv import SetFieldError, import_interface, set_fields


def _services(g: Graph, hidden: bool) -> list[tuple[str, list[str]]]:
    found = g.settle(lambda: sorted((n, list(t)) for n, t in g.node.get_service_names_and_types()))
    return [(n, t) for n, t in found if hidden or not is_hidden(n)]


def service_list(args: argparse.Namespace) -> int:
    with Graph(args) as g:
        services = _services(g, args.include_hidden_services)
    if args.count_services:
        print(len(services))
        return 0
    for name, types in services:
        print(f"{name} [{', '.join(types)}]" if args.show_types else name)
    return 0


def service_type(args: argparse.Namespace) -> int:
    with Graph(args) as g:
        found = g.settle(lambda: dict(g.node.get_service_names_and_types()),
                         ready=lambda s: args.service_name in s)
    types = found.get(args.service_name)
    if not types:
        return 1  # as the genuine verb: nothing printed
    print(types[0])
    return 0


def service_find(args: argparse.Namespace) -> int:
    with Graph(args) as g:
        services = _services(g, args.include_hidden_services)
    names = [n for n, types in services if args.service_type in types]
    if args.count_services:
        print(len(names))
        return 0
    for n in names:
        print(n)
    return 0


def service_class(type_name: str) -> Any:
    try:
        srv = import_interface(type_name, "srv")
    except LookupError:
        raise CliError("The passed service type is invalid") from None
    if not (hasattr(srv, "Request") and hasattr(srv, "Response")):
        raise CliError("The passed type is not a service")
    return srv


def service_call(args: argparse.Namespace) -> int:
    if args.rate is not None and args.rate <= 0:
        raise CliError("rate must be greater than zero")
    period = 1.0 / args.rate if args.rate else None
    srv = service_class(args.service_type)
    text = sys.stdin.read() if args.stdin else args.values
    try:
        values = yaml.safe_load(text)
    except yaml.YAMLError as exc:
        raise CliError(f"Failed to populate field: {exc}") from None
    request = srv.Request()
    try:
        set_fields(request, values)
    except SetFieldError as exc:
        raise CliError(f"Failed to populate field: {exc}") from None
    with Graph(args) as g:
        client = g.node.create_client(srv, args.service_name)
        if not client.service_is_ready():
            print("waiting for service to become available...", flush=True)
            while not client.wait_for_service(timeout_sec=1.0):  # as the genuine verb: until Ctrl-C
                if not g.ok():
                    return 0
        while True:
            print(f"requester: making request: {request!r}\n", flush=True)
            last = time.monotonic()
            future = client.call_async(request)
            while not future.done() and g.ok():
                time.sleep(0.01)
            if future.result() is None:
                raise CliError(f"Exception while calling service: {future.exception()!r}")
            print(f"response:\n{future.result()!r}\n", flush=True)
            if period is None or not g.ok():
                break
            time.sleep(max(0.0, last + period - time.monotonic()))
    return 0


def register(cmds: Any) -> None:
    """Add the `service` verbs to the subcommand group `cmds`."""
    srv = cmds.add_parser("service", help="service verbs").add_subparsers(dest="verb", metavar="VERB")
    p = srv.add_parser("list", help="Output a list of available services")
    add_common(p)
    p.add_argument("-t", "--show-types", action="store_true", help="Additionally show the service type")
    p.add_argument("-c", "--count-services", "--count", action="store_true",
                   help="Only display the number of services discovered")
    p.add_argument("--include-hidden-services", "-a", "--all", action="store_true",
                   help="Consider hidden services as well")
    p.set_defaults(func=service_list)
    p = srv.add_parser("type", help="Output a service's type")
    add_common(p)
    p.add_argument("service_name", help="Name of the ROS service to get type (e.g. '/talker/list_parameters')")
    p.set_defaults(func=service_type)
    p = srv.add_parser("find", help="Output a list of available services of a given type")
    add_common(p)
    p.add_argument("service_type", help="Name of the ROS service type to filter for")
    p.add_argument("-c", "--count-services", action="store_true", help="Only display the number of services")
    p.add_argument("--include-hidden-services", action="store_true", help="Consider hidden services as well")
    p.set_defaults(func=service_find)
    p = srv.add_parser("call", help="Call a service")
    add_common(p)
    p.add_argument("service_name", help="Name of the ROS service to call to (e.g. '/add_two_ints')")
    p.add_argument("service_type", help="Type of the ROS service (e.g. 'std_srvs/srv/Empty')")
    group = p.add_mutually_exclusive_group()
    group.add_argument("values", nargs="?", default="{}", help="Values to fill the service request with (YAML)")
    group.add_argument("--stdin", action="store_true", help="Read values from standard input")
    p.add_argument("-r", "--rate", metavar="N", type=float, help="Repeat the call at a specific rate in Hz")
    p.set_defaults(func=service_call)
