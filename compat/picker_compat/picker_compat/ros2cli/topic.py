"""`ros2 topic list|echo|hz|info|type|pub` of the fallback CLI, with the genuine Jazzy verbs' options and
output (QoS of echo matched to the publishers as the genuine verb does)."""

from __future__ import annotations

import argparse
import math
import threading
import time
from typing import Any

import yaml

from .graph import CliError, Graph, add_common, add_qos_args, expand, is_hidden
from .msgconv import (
    DEFAULT_TRUNCATE_LENGTH,
    SetFieldError,
    get_field,
    is_message,
    message_class,
    set_fields,
    to_csv,
    to_yaml,
)


def topic_list(args: argparse.Namespace) -> int:
    with Graph(args) as g:
        topics = g.settle(g.topics)
    shown = [(n, t) for n, t in topics if args.include_hidden_topics or not is_hidden(n)]
    if args.count_topics:
        print(len(shown))
        return 0
    for name, types in shown:
        print(f"{name} [{', '.join(types)}]" if args.show_types else name)
    return 0


def _qos_for(g: Graph, topic: str, args: argparse.Namespace) -> Any:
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


def _resolve_type(g: Graph, topic: str, given: str | None) -> Any:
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
    topic = expand(args.topic_name)
    field = args.field
    if field is not None and not [p for p in field.split(".") if p]:
        raise CliError(f"Invalid field value '{field}'")
    truncate = None if args.full_length else args.truncate_length
    done = threading.Event()
    with Graph(args) as g:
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

    topic = expand(args.topic_name)
    with Graph(args) as g:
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
    topic = expand(args.topic_name)
    with Graph(args) as g:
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
    topic = expand(args.topic_name)
    with Graph(args) as g:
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
    topic = expand(args.topic_name)
    with Graph(args) as g:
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


def register(cmds: Any) -> None:
    """Add the `topic` verbs to the subcommand group `cmds`."""
    topic = cmds.add_parser("topic", help="topic verbs").add_subparsers(dest="verb", metavar="VERB")
    p = topic.add_parser("list", help="Output a list of available topics")
    add_common(p)
    p.add_argument("-t", "--show-types", action="store_true")
    p.add_argument("-c", "--count-topics", action="store_true")
    p.add_argument("--include-hidden-topics", action="store_true")
    p.set_defaults(func=topic_list)
    p = topic.add_parser("echo", help="Output messages from a topic")
    add_common(p)
    p.add_argument("topic_name")
    p.add_argument("message_type", nargs="?")
    add_qos_args(p)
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
    add_common(p)
    p.add_argument("topic_name")
    p.add_argument("--window", "-w", dest="window_size", type=int, default=10000)
    p.add_argument("--wall-time", dest="use_wtime", action="store_true")
    p.set_defaults(func=topic_hz)
    p = topic.add_parser("info", help="Print information about a topic")
    add_common(p)
    p.add_argument("topic_name")
    p.add_argument("-v", "--verbose", action="store_true")
    p.set_defaults(func=topic_info)
    p = topic.add_parser("type", help="Print a topic's type")
    add_common(p)
    p.add_argument("topic_name")
    p.set_defaults(func=topic_type)
    p = topic.add_parser("pub", help="Publish a message to a topic")
    add_common(p)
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
    add_qos_args(p)
    p.set_defaults(func=topic_pub)
