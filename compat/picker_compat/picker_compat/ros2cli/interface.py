"""`ros2 interface show` of the fallback CLI: the definition file from the package's share directory,
with nested types expanded (tab-indented, comments kept or dropped as the genuine verb does)."""

from __future__ import annotations

import argparse
import re
import sys
from pathlib import Path
from typing import Any

from .graph import CliError

PRIMITIVES = {
    "bool", "byte", "char", "float32", "float64", "int8", "uint8", "int16", "uint16", "int32", "uint32",
    "int64", "uint64", "string", "wstring",
}  # fmt: skip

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


def register(cmds: Any) -> None:
    """Add the `interface` verbs to the subcommand group `cmds`."""
    itf = cmds.add_parser("interface", help="interface verbs").add_subparsers(dest="verb", metavar="VERB")
    p = itf.add_parser("show", help="Output the interface definition")
    p.add_argument("type")
    p.add_argument("--all-comments", action="store_true")
    p.add_argument("--no-comments", action="store_true")
    p.set_defaults(func=interface_show)
