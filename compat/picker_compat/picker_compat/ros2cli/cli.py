"""The fallback `ros2` CLI: topic list/echo/hz/info/pub/type, node list/info, param list/get/set,
interface show, bag info/record/play, run. Syntax and output follow the genuine Jazzy verbs.

Differences, all stated in `ros2 --help`: no daemon (each call discovers the graph itself, waiting up to
`--spin-time` seconds: listings take the whole wait, lookups of one name return once it is found), and only
the verbs listed. One module per verb group (`topic`, `node`, `param`, `interface`, `bag_run`); this one
builds the parser and dispatches.
"""

from __future__ import annotations

import argparse
import sys

from . import bag_run, interface, node, param, topic
from .graph import CliError

SUPPORTED = (
    "topic list|echo|hz|info|pub|type, node list|info, param list|get|set, interface show, "
    "bag info|record|play, run"
)


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog="ros2",
        description=f"ros2 fallback CLI of this project (pip-only install). Verbs: {SUPPORTED}.",
    )
    cmds = parser.add_subparsers(dest="command", metavar="COMMAND")
    for group in (topic, node, param, interface, bag_run):
        group.register(cmds)
    return parser


def main(argv: list[str] | None = None) -> int:
    argv = list(sys.argv[1:] if argv is None else argv)
    try:
        # Verbs that hand their arguments on unparsed (they have their own option parsers).
        if argv[:2] == ["bag", "record"]:
            return bag_run.bag_record(argv[2:])
        if argv[:2] == ["bag", "play"]:
            return bag_run.bag_play(argv[2:])
        if argv[:1] == ["run"]:
            return bag_run.run(argv[1:])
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
