"""`ros2 bag info|record|play` and `ros2 run` of the fallback CLI: thin hand-overs to picker_bag (its info
text, recorder and player nodes) and to a package's installed executable."""

from __future__ import annotations

import argparse
import os
import sys
from pathlib import Path
from typing import Any

from .graph import CliError


def bag_info(args: argparse.Namespace) -> int:
    from picker_bag.info import format_bag_info
    from picker_bag.reader import BagReadError, read_info

    try:
        print(format_bag_info(read_info(Path(args.bag_path))), end="")
    except BagReadError as exc:
        raise CliError(str(exc)) from None
    return 0


def bag_record(argv: list[str]) -> int:
    from picker_bag.recorder_node import main as recorder_main

    return recorder_main(["recorder", *argv])


def bag_play(argv: list[str]) -> int:
    from picker_bag.player_node import main as player_main

    return player_main(["player", *argv])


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


def register(cmds: Any) -> None:
    """Add the `bag` and `run` verbs to the subcommand group `cmds` (record, play and run parse their own arguments)."""
    bag = cmds.add_parser("bag", help="bag verbs").add_subparsers(dest="verb", metavar="VERB")
    p = bag.add_parser("info", help="Print information about a bag to the screen")
    p.add_argument("bag_path")
    p.set_defaults(func=bag_info)
    bag.add_parser("record", help="Record topics (options: see `ros2 bag record -h`)", add_help=False)
    bag.add_parser("play", help="Replay a bag (options: see `ros2 bag play -h`)", add_help=False)
    cmds.add_parser("run", help="Run a package specific executable", add_help=False)
