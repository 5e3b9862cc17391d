"""The fallback `ros2` CLI: topic list/echo/hz/info/pub/type, node list/info, param list/get/set,
interface show, bag info/record/play, run. Syntax and output follow the genuine Jazzy verbs.

Differences, all stated in `ros2 --help`: no daemon (each call discovers the graph itself, waiting up to
`--spin-time` seconds: listings take the whole wait, lookups of one name return once it is found), and only
the verbs listed.
"""

from __future__ import annotations

import argparse
import math
import os
import re
import sys
import threading
import time
from collections.abc import Callable, Sequence
from pathlib import Path
from typing import Any, TypeVar

import yaml

from picker_tools.ros2cli.msgconv import (
    DEFAULT_TRUNCATE_LENGTH,
    SetFieldError,
    get_field,
    is_message,
    message_class,
    set_fields,
    to_csv,
    to_yaml,
)

PRIMITIVES = {
    "bool", "byte", "char", "float32", "float64", "int8", "uint8", "int16", "uint16", "int32", "uint32",
    "int64", "uint64", "string", "wstring",
}  # fmt: skip
SUPPORTED = (
    "topic list|echo|hz|info|pub|type, node list|info, param list|get|set, interface show, "
    "bag info|record|play, run"
)


S = TypeVar("S")
# The graph counts as discovered once it has not changed for this long, and not before the minimum:
# DDS discovery on one machine takes 0.4-0.5 s typically but 1.2-3 s in ~30 % of runs.


class CliError(RuntimeError):
    """A user-facing error: printed as one line, exit code 1."""


# ---------------------------------------------------------------------------------------------- graph


class _Graph:
    """An rclpy node for one CLI call (hidden name, like the genuine CLI's), spun in a thread."""

    def __init__(self, args: argparse.Namespace) -> None:
        import rclpy
        from rclpy.executors import SingleThreadedExecutor

        self._rclpy = rclpy
        sim = "true" if getattr(args, "use_sim_time", False) else "false"
        rclpy.init(args=["--ros-args", "-p", f"use_sim_time:={sim}"])
        self.node = rclpy.create_node(f"_ros2cli_{os.getpid()}")
        self.spin_time = float(getattr(args, "spin_time", 3.0))
        self._executor = SingleThreadedExecutor()
        self._executor.add_node(self.node)
        self._thread = threading.Thread(target=self._spin, daemon=True)
        self._thread.start()

    def _spin(self) -> None:
        from rclpy.executors import ExternalShutdownException

        try:
            self._executor.spin()
        except (ExternalShutdownException, Exception):  # noqa: BLE001 - shutting down
            pass

    def close(self) -> None:
        """Shut the context down first (wakes the spinning executor), join it, then destroy the node: any
        other order leaves a C++ thread running at exit ("terminate called without an active exception")."""
        self._rclpy.try_shutdown()
        self._thread.join(timeout=3.0)
        self._executor.shutdown(timeout_sec=1.0)
        self.node.destroy_node()

    def ok(self) -> bool:
        return bool(self._rclpy.ok())

    def __enter__(self) -> _Graph:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()

    def settle(self, snapshot: Callable[[], S], ready: Callable[[S], bool] | None = None) -> S:
        """Poll `snapshot()` until `ready(snapshot)` holds, at most `spin_time` seconds. Without `ready` (a
        listing) it spins the whole `spin_time`, as the genuine CLI does without a daemon: a graph that has
        looked stable for a second can still be missing a participant on a loaded machine."""
        deadline = time.monotonic() + self.spin_time
        last = snapshot()
        while time.monotonic() < deadline:
            if ready is not None and ready(last):
                return last
            time.sleep(0.1)
            last = snapshot()
        return last

    def topics(self) -> list[tuple[str, list[str]]]:
        return sorted((n, list(t)) for n, t in self.node.get_topic_names_and_types())

    def topic_types(self, topic: str, wait: bool = True) -> list[str]:
        def snap() -> list[str]:
            return next((t for n, t in self.topics() if n == topic), [])

        types = self.settle(snap, ready=lambda s: bool(s)) if wait else snap()
        return list(types)

    def nodes(self) -> list[str]:
        out = []
        for name, ns in self.node.get_node_names_and_namespaces():
            out.append((ns.rstrip("/") + "/" + name) if ns != "/" else "/" + name)
        return sorted(set(out))


def _expand(topic: str) -> str:
    return topic if topic.startswith("/") else "/" + topic


def _hidden(name: str) -> bool:
    return any(part.startswith("_") for part in name.split("/") if part)


# ---------------------------------------------------------------------------------------------- topic


def topic_list(args: argparse.Namespace) -> int:
    with _Graph(args) as g:
        topics = g.settle(g.topics)
    shown = [(n, t) for n, t in topics if args.include_hidden_topics or not _hidden(n)]
    if args.count_topics:
        print(len(shown))
        return 0
    for name, types in shown:
        print(f"{name} [{', '.join(types)}]" if args.show_types else name)
    return 0


def _qos_for(g: _Graph, topic: str, args: argparse.Namespace) -> Any:
    from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy, qos_profile_sensor_data

    q = QoSProfile(
        history=qos_profile_sensor_data.history,
        depth=args.qos_depth or qos_profile_sensor_data.depth,
        reliability=qos_profile_sensor_data.reliability,
        durability=qos_profile_sensor_data.durability,
    )
    pubs = g.node.get_publishers_info_by_topic(topic)
    if args.qos_reliability:
        q.reliability = ReliabilityPolicy[args.qos_reliability.upper()]
    elif pubs:
        rel = sum(p.qos_profile.reliability == ReliabilityPolicy.RELIABLE for p in pubs)
        if rel == len(pubs):
            q.reliability = ReliabilityPolicy.RELIABLE
        else:
            if rel:
                print(
                    "Some, but not all, publishers are offering QoSReliabilityPolicy.RELIABLE. Falling back "
                    "to QoSReliabilityPolicy.BEST_EFFORT as it will connect to all publishers"
                )
            q.reliability = ReliabilityPolicy.BEST_EFFORT
    if args.qos_durability:
        q.durability = DurabilityPolicy[args.qos_durability.upper()]
    elif pubs:
        tl = sum(p.qos_profile.durability == DurabilityPolicy.TRANSIENT_LOCAL for p in pubs)
        if tl == len(pubs):
            q.durability = DurabilityPolicy.TRANSIENT_LOCAL
        else:
            if tl:
                print(
                    "Some, but not all, publishers are offering QoSDurabilityPolicy.TRANSIENT_LOCAL. Falling "
                    "back to QoSDurabilityPolicy.VOLATILE as it will connect to all publishers"
                )
            q.durability = DurabilityPolicy.VOLATILE
    return q


def _resolve_type(g: _Graph, topic: str, given: str | None) -> Any:
    if given:
        return message_class(given)
    types = g.topic_types(topic)
    if not types:
        raise CliError("Could not determine the type for the passed topic")
    if len(types) > 1:
        raise CliError(
            f"Cannot echo topic '{topic}', as it contains more than one type: [{', '.join(types)}]"
        )
    return message_class(types[0])


def topic_echo(args: argparse.Namespace) -> int:
    topic = _expand(args.topic_name)
    field = args.field
    if field is not None and not [p for p in field.split(".") if p]:
        raise CliError(f"Invalid field value '{field}'")
    truncate = None if args.full_length else args.truncate_length
    done = threading.Event()
    with _Graph(args) as g:
        cls = _resolve_type(g, topic, args.message_type)
        g.settle(lambda: len(g.node.get_publishers_info_by_topic(topic)), ready=lambda n: bool(n))
        qos = _qos_for(g, topic, args)
        lock = threading.Lock()

        def on_msg(msg: Any) -> None:
            with lock:
                if done.is_set():
                    return
                sub = get_field(msg, field) if field else msg
                if args.once:
                    done.set()
                if not is_message(sub):
                    print(sub, end="\n---\n", flush=True)
                elif args.csv:
                    print(to_csv(sub, truncate), flush=True)
                else:
                    text = to_yaml(sub, truncate, args.no_arr, args.no_str, args.flow_style)
                    print(text, end="---\n", flush=True)

        g.node.create_subscription(cls, topic, on_msg, qos)
        deadline = None if args.timeout is None else time.monotonic() + args.timeout
        while not done.is_set() and g.ok():
            if deadline is not None and time.monotonic() > deadline:
                break
            done.wait(0.1)
    return 0


class _HzStats:
    """Rate over a window of inter-arrival times (ns), printed about once per second of message time."""

    def __init__(self, window: int) -> None:
        self.window = window
        self.times: list[int] = []
        self.t0 = -1
        self.tn = 0
        self.last_printed = 0
        self.lock = threading.Lock()

    def tick(self, now_ns: int) -> None:
        with self.lock:
            if now_ns == 0:
                if self.times:
                    print("time has reset, resetting counters")
                    self.times = []
                return
            if self.t0 < 0 or self.t0 > now_ns:
                self.t0 = self.tn = now_ns
                self.times = []
            else:
                self.times.append(now_ns - self.tn)
                self.tn = now_ns
            if len(self.times) > self.window:
                self.times.pop(0)

    def report(self) -> str | None:
        with self.lock:
            if not self.times:
                return None
            if self.last_printed == 0:
                self.last_printed = self.tn
                return None
            if self.tn < self.last_printed + 1_000_000_000:
                return None
            n = len(self.times)
            mean = sum(self.times) / n
            rate = 1.0 / mean if mean > 0 else 0.0
            std = math.sqrt(sum((x - mean) ** 2 for x in self.times) / n)
            self.last_printed = self.tn
            return (
                f"average rate: {rate * 1e9:.3f}\n\tmin: {min(self.times) * 1e-9:.3f}s max: "
                f"{max(self.times) * 1e-9:.3f}s std dev: {std * 1e-9:.5f}s window: {n}"
            )


def topic_hz(args: argparse.Namespace) -> int:
    from rclpy.clock import Clock, ClockType
    from rclpy.qos import qos_profile_sensor_data

    topic = _expand(args.topic_name)
    with _Graph(args) as g:
        types: list[str] = []
        warned = False
        while not types and g.ok():  # as the genuine verb: wait for a publisher until Ctrl-C
            types = g.topic_types(topic)
            if not types and not warned:
                print(f"WARNING: topic [{topic}] does not appear to be published yet")
                warned = True
        if not types:
            return 0
        cls = message_class(types[0])
        stats = _HzStats(args.window_size)
        clock = Clock(clock_type=ClockType.SYSTEM_TIME) if args.use_wtime else g.node.get_clock()
        g.node.create_subscription(cls, topic, lambda _m: stats.tick(clock.now().nanoseconds),
                                   qos_profile_sensor_data, raw=True)  # fmt: skip
        while g.ok():
            time.sleep(0.05)
            line = stats.report()
            if line:
                print(line, flush=True)
    return 0


def topic_info(args: argparse.Namespace) -> int:
    topic = _expand(args.topic_name)
    with _Graph(args) as g:
        types = g.topic_types(topic)
        if not types:
            raise CliError(f"Unknown topic '{topic}'")
        g.settle(lambda: (g.node.count_publishers(topic), g.node.count_subscribers(topic)))
        end = "\n\n" if args.verbose else "\n"
        print(f"Type: {types[0] if len(types) == 1 else types}", end=end)
        print(f"Publisher count: {g.node.count_publishers(topic)}", end=end)
        if args.verbose:
            for info in g.node.get_publishers_info_by_topic(topic):
                print(info, end="\n\n")
        print(f"Subscription count: {g.node.count_subscribers(topic)}", end=end if args.verbose else "\n")
        if args.verbose:
            for info in g.node.get_subscriptions_info_by_topic(topic):
                print(info, end="\n\n")
    return 0


def topic_type(args: argparse.Namespace) -> int:
    topic = _expand(args.topic_name)
    with _Graph(args) as g:
        types = g.topic_types(topic)
    if not types:
        raise CliError("Unknown topic")
    for t in types:
        print(t)
    return 0


def topic_pub(args: argparse.Namespace) -> int:
    from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy

    if args.rate <= 0:
        raise CliError("rate must be greater than zero")
    cls = message_class(args.message_type)
    try:
        values = yaml.safe_load(args.values) if args.values else {}
    except yaml.YAMLError as exc:
        raise CliError(f"The passed value needs to be a dictionary in YAML format ({exc})") from None
    if values is None:
        values = {}
    if not isinstance(values, dict):
        raise CliError("The passed value needs to be a dictionary in YAML format")
    msg = cls()
    try:
        set_fields(msg, values)
    except SetFieldError as exc:
        raise CliError(str(exc)) from None
    times = 1 if args.once else args.times
    wait_subs = args.wait_matching_subscriptions
    if wait_subs is None:
        wait_subs = 1 if times else 0
    qos = QoSProfile(
        depth=args.qos_depth or 7,
        reliability=ReliabilityPolicy[(args.qos_reliability or "reliable").upper()],
        durability=DurabilityPolicy[(args.qos_durability or "volatile").upper()],
    )
    topic = _expand(args.topic_name)
    with _Graph(args) as g:
        pub = g.node.create_publisher(cls, topic, qos)
        if wait_subs:
            print(f"Waiting for at least {wait_subs} matching subscription(s)...")
            deadline = time.monotonic() + args.max_wait_time_secs if args.max_wait_time_secs else math.inf
            while pub.get_subscription_count() < wait_subs and time.monotonic() < deadline and g.ok():
                time.sleep(0.05)
        print("publisher: beginning loop")
        count = 0
        period = 1.0 / args.rate
        next_t = time.monotonic()
        while g.ok():
            count += 1
            pub.publish(msg)
            if args.print_nth and (count - 1) % args.print_nth == 0:
                print(f"publishing #{count}: {msg!r}\n", flush=True)
            if times and count >= times:
                time.sleep(args.keep_alive)
                break
            next_t += period
            time.sleep(max(0.0, next_t - time.monotonic()))
    return 0


# ----------------------------------------------------------------------------------------------- node


def _split_node(full: str) -> tuple[str, str]:
    full = full if full.startswith("/") else "/" + full
    ns, _, name = full.rpartition("/")
    return name, ns or "/"


def node_list(args: argparse.Namespace) -> int:
    with _Graph(args) as g:
        nodes = g.settle(g.nodes)
    shown = [n for n in nodes if args.all or not _hidden(n)]
    if args.count_nodes:
        print(len(shown))
        return 0
    for n in shown:
        print(n)
    return 0


def _print_names(items: Sequence[tuple[str, Sequence[str]]], hidden: bool) -> None:
    lines = [f"    {n}: {', '.join(t)}" for n, t in sorted(items) if hidden or not _hidden(n)]
    print(*lines, sep="\n")


def node_info(args: argparse.Namespace) -> int:
    from rclpy.action.graph import (
        get_action_client_names_and_types_by_node,
        get_action_server_names_and_types_by_node,
    )

    name, ns = _split_node(args.node_name)
    full = (ns.rstrip("/") + "/" + name) if ns != "/" else "/" + name
    with _Graph(args) as g:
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


# ---------------------------------------------------------------------------------------------- param


def _param_client(g: _Graph, node_name: str) -> Any:
    from rclpy.parameter_client import AsyncParameterClient

    name, ns = _split_node(node_name)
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
    with _Graph(args) as g:
        if args.node_name:
            targets = [_expand(args.node_name)]
        else:
            targets = [n for n in g.settle(g.nodes) if not _hidden(n)]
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
    with _Graph(args) as g:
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
    with _Graph(args) as g:
        client = _param_client(g, args.node_name)
        res = _wait(client.set_parameters([parameter_from_text(args.parameter_name, args.value)]))
    r = res.results[0]
    if r.successful:
        print("Set parameter successful" + (": " + r.reason if r.reason else ""))
        return 0
    print("Set parameter failed" + (": " + r.reason if r.reason else ""), file=sys.stderr)
    return 1


# ------------------------------------------------------------------------------------------ interface

_COMMENT_RE = re.compile(r"\s*#.*$")


def _interface_path(type_name: str) -> Path:
    from ament_index_python.packages import PackageNotFoundError, get_package_share_directory

    parts = type_name.split("/")
    if len(parts) == 2:
        kinds, (pkg, name) = ["msg", "srv", "action"], parts
    elif len(parts) == 3:
        pkg, kind, name = parts
        kinds = [kind]
    else:
        raise CliError(f"Unknown interface '{type_name}'")
    try:
        share = Path(get_package_share_directory(pkg))
    except (PackageNotFoundError, ValueError):
        raise CliError(f"Unknown package '{pkg}'") from None
    for kind in kinds:
        p = share / kind / f"{name}.{kind}"
        if p.is_file():
            return p
    raise CliError(f"Could not find the interface '{share / kinds[0] / name}.{kinds[0]}'")


def _field_type(line: str) -> str | None:
    code = _COMMENT_RE.sub("", line).strip()
    if not code or code == "---":
        return None
    tokens = code.split()
    if len(tokens) < 2 or "=" in tokens[1]:
        return None
    base = re.sub(r"\[.*\]$", "", tokens[0])
    base = re.sub(r"<=\d+$", "", base)
    return None if base in PRIMITIVES else base


def _expand_interface(path: Path, pkg: str, depth: int, all_comments: bool, no_comments: bool) -> list[str]:
    out: list[str] = []
    for raw in path.read_text(encoding="utf-8").rstrip().splitlines():
        line = raw.rstrip()
        if depth > 0 and not all_comments or no_comments:
            line = _COMMENT_RE.sub("", line).rstrip()
            if not line:
                continue
        out.append("\t" * depth + line)
        nested = _field_type(raw)
        if nested is not None and depth < 16:
            npkg, _, nname = nested.rpartition("/")
            npkg = npkg or pkg
            try:
                npath = _interface_path(f"{npkg}/msg/{nname}")
            except CliError:
                continue
            out += _expand_interface(npath, npkg, depth + 1, all_comments, no_comments)
    return out


def interface_show(args: argparse.Namespace) -> int:
    type_name = sys.stdin.readline().strip() if args.type == "-" else args.type
    path = _interface_path(type_name)
    pkg = type_name.split("/")[0]
    print("\n".join(_expand_interface(path, pkg, 0, args.all_comments, args.no_comments)))
    return 0


# ------------------------------------------------------------------------------------------- bag, run


def bag_info(args: argparse.Namespace) -> int:
    from picker_tools.bag.info import format_bag_info
    from picker_tools.bag.reader import BagReadError, read_info

    try:
        print(format_bag_info(read_info(Path(args.bag_path))), end="")
    except BagReadError as exc:
        raise CliError(str(exc)) from None
    return 0


def bag_record(argv: list[str]) -> int:
    from picker_tools import recorder_node

    return recorder_node.main(["recorder", *argv])


def bag_play(argv: list[str]) -> int:
    from picker_tools import player_node

    return player_node.main(["player", *argv])


def run(argv: list[str]) -> int:
    from ament_index_python.packages import PackageNotFoundError, get_package_prefix

    if len(argv) < 2:
        raise CliError("usage: ros2 run PACKAGE EXECUTABLE [args ...]")
    pkg, exe, rest = argv[0], argv[1], argv[2:]
    try:
        prefix = Path(get_package_prefix(pkg))
    except PackageNotFoundError:
        raise CliError("Package not found") from None
    path = prefix / "lib" / pkg / exe
    if not (path.is_file() and os.access(path, os.X_OK)):
        raise CliError("No executable found")
    sys.stdout.flush()
    os.execv(str(path), [str(path), *rest])
    return 0  # pragma: no cover - execv does not return


# ------------------------------------------------------------------------------------------- argparse


def _qos_args(p: argparse.ArgumentParser) -> None:
    p.add_argument("--qos-reliability", choices=["reliable", "best_effort"])
    p.add_argument("--qos-durability", choices=["volatile", "transient_local"])
    p.add_argument("--qos-depth", type=int)


def _common(p: argparse.ArgumentParser) -> None:
    p.add_argument("--spin-time", type=float, default=3.0, help="longest graph discovery wait (s)")
    p.add_argument("--use-sim-time", action="store_true", help="use /clock for this call's node")
    p.add_argument("--no-daemon", action="store_true", help="accepted for compatibility (there is no daemon)")


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog="ros2",
        description=f"ros2 fallback CLI of this project (pip-only install). Verbs: {SUPPORTED}.",
    )
    cmds = parser.add_subparsers(dest="command", metavar="COMMAND")

    topic = cmds.add_parser("topic", help="topic verbs").add_subparsers(dest="verb", metavar="VERB")
    p = topic.add_parser("list", help="Output a list of available topics")
    _common(p)
    p.add_argument("-t", "--show-types", action="store_true")
    p.add_argument("-c", "--count-topics", action="store_true")
    p.add_argument("--include-hidden-topics", action="store_true")
    p.set_defaults(func=topic_list)
    p = topic.add_parser("echo", help="Output messages from a topic")
    _common(p)
    p.add_argument("topic_name")
    p.add_argument("message_type", nargs="?")
    _qos_args(p)
    p.add_argument("--csv", action="store_true")
    p.add_argument("--field", default=None)
    p.add_argument("--full-length", "-f", action="store_true")
    p.add_argument("--truncate-length", "-l", type=int, default=DEFAULT_TRUNCATE_LENGTH)
    p.add_argument("--no-arr", action="store_true")
    p.add_argument("--no-str", action="store_true")
    p.add_argument("--flow-style", action="store_true")
    p.add_argument("--once", action="store_true")
    p.add_argument("--timeout", type=float, default=None)
    p.set_defaults(func=topic_echo)
    p = topic.add_parser("hz", help="Print the average publishing rate to screen")
    _common(p)
    p.add_argument("topic_name")
    p.add_argument("--window", "-w", dest="window_size", type=int, default=10000)
    p.add_argument("--wall-time", dest="use_wtime", action="store_true")
    p.set_defaults(func=topic_hz)
    p = topic.add_parser("info", help="Print information about a topic")
    _common(p)
    p.add_argument("topic_name")
    p.add_argument("-v", "--verbose", action="store_true")
    p.set_defaults(func=topic_info)
    p = topic.add_parser("type", help="Print a topic's type")
    _common(p)
    p.add_argument("topic_name")
    p.set_defaults(func=topic_type)
    p = topic.add_parser("pub", help="Publish a message to a topic")
    _common(p)
    p.add_argument("topic_name")
    p.add_argument("message_type")
    p.add_argument("values", nargs="?", default="{}")
    p.add_argument("-r", "--rate", type=float, default=1.0)
    p.add_argument("-p", "--print", dest="print_nth", type=int, default=1)
    p.add_argument("-1", "--once", action="store_true")
    p.add_argument("-t", "--times", type=int, default=0)
    p.add_argument("-w", "--wait-matching-subscriptions", type=int, default=None)
    p.add_argument("--max-wait-time-secs", type=float, default=None)
    p.add_argument("--keep-alive", type=float, default=0.1)
    _qos_args(p)
    p.set_defaults(func=topic_pub)

    node = cmds.add_parser("node", help="node verbs").add_subparsers(dest="verb", metavar="VERB")
    p = node.add_parser("list", help="Output a list of available nodes")
    _common(p)
    p.add_argument("-a", "--all", action="store_true")
    p.add_argument("-c", "--count-nodes", action="store_true")
    p.set_defaults(func=node_list)
    p = node.add_parser("info", help="Output information about a node")
    _common(p)
    p.add_argument("node_name")
    p.add_argument("--include-hidden", action="store_true")
    p.set_defaults(func=node_info)

    prm = cmds.add_parser("param", help="param verbs").add_subparsers(dest="verb", metavar="VERB")
    p = prm.add_parser("list", help="Output a list of available parameters")
    _common(p)
    p.add_argument("node_name", nargs="?")
    p.add_argument("--param-prefix", default="")
    p.set_defaults(func=param_list)
    p = prm.add_parser("get", help="Get parameter")
    _common(p)
    p.add_argument("node_name")
    p.add_argument("parameter_name")
    p.add_argument("--hide-type", action="store_true")
    p.set_defaults(func=param_get)
    p = prm.add_parser("set", help="Set parameter")
    _common(p)
    p.add_argument("node_name")
    p.add_argument("parameter_name")
    p.add_argument("value")
    p.set_defaults(func=param_set)

    itf = cmds.add_parser("interface", help="interface verbs").add_subparsers(dest="verb", metavar="VERB")
    p = itf.add_parser("show", help="Output the interface definition")
    p.add_argument("type")
    p.add_argument("--all-comments", action="store_true")
    p.add_argument("--no-comments", action="store_true")
    p.set_defaults(func=interface_show)

    bag = cmds.add_parser("bag", help="bag verbs").add_subparsers(dest="verb", metavar="VERB")
    p = bag.add_parser("info", help="Print information about a bag to the screen")
    p.add_argument("bag_path")
    p.set_defaults(func=bag_info)
    bag.add_parser("record", help="Record topics (options: see `ros2 bag record -h`)", add_help=False)
    bag.add_parser("play", help="Replay a bag (options: see `ros2 bag play -h`)", add_help=False)
    cmds.add_parser("run", help="Run a package specific executable", add_help=False)
    return parser


def main(argv: list[str] | None = None) -> int:
    argv = list(sys.argv[1:] if argv is None else argv)
    try:
        # Verbs that hand their arguments on unparsed (they have their own option parsers).
        if argv[:2] == ["bag", "record"]:
            return bag_record(argv[2:])
        if argv[:2] == ["bag", "play"]:
            return bag_play(argv[2:])
        if argv[:1] == ["run"]:
            return run(argv[1:])
        parser = build_parser()
        args = parser.parse_args(argv)
        func = getattr(args, "func", None)
        if func is None:
            parser.print_help()
            return 0 if not argv else 2
        return int(func(args) or 0)
    except CliError as exc:
        print(str(exc), file=sys.stderr)
        return 1
    except ValueError as exc:
        print(str(exc), file=sys.stderr)
        return 1
    except KeyboardInterrupt:
        return 0
