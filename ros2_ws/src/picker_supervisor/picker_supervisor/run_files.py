"""The files a supervised run keeps in its log directory (no rclpy): child specs in, state and pids out.

    RUN_DIR/supervise/NAME.json   one child to supervise (written by scripts/start_node.sh through `main`):
                                  {"name", "cmd": [...], "respawn", "required", "heartbeat", "seq"}
    RUN_DIR/NAME.pid              the child's current pid (while a process of it runs)
    RUN_DIR/NAME.log              its output, every start appended under a header line
    RUN_DIR/supervisor.json       the supervisor's view: per child state, pid, starts, last exit; and why the
                                  graph was stopped (`shutdown`), for scripts and picker_eval.harvest_run
Every write is atomic (a temporary file renamed), so a reader never sees half a file.
Usage of the writer: python -m picker_supervisor.run_files RUN_DIR NAME [--no-respawn] [--required]
                     [--heartbeat TOPIC] -- CMD...
"""

from __future__ import annotations

import argparse
import json
import os
import sys
import time
from dataclasses import dataclass
from pathlib import Path
from typing import Any

SPEC_DIR = "supervise"
STATE_FILE = "supervisor.json"


class SpecError(ValueError):
    """A child spec file that cannot be used (the message names the file)."""


@dataclass(frozen=True)
class ChildSpec:
    name: str
    cmd: tuple[str, ...]
    respawn: bool = True
    required: bool = False
    heartbeat: str = ""
    seq: float = 0.0  # start order (written time)


def write_atomic(path: Path, text: str) -> None:
    tmp = path.with_name(f".{path.name}.{os.getpid()}.tmp")
    tmp.write_text(text)
    os.replace(tmp, path)


def write_spec(run_dir: Path, spec: ChildSpec) -> Path:
    d = run_dir / SPEC_DIR
    d.mkdir(parents=True, exist_ok=True)
    path = d / f"{spec.name}.json"
    write_atomic(path, json.dumps({"name": spec.name, "cmd": list(spec.cmd), "respawn": spec.respawn,
                                   "required": spec.required, "heartbeat": spec.heartbeat,
                                   "seq": spec.seq or time.time()}) + "\n")
    return path


def parse_spec(path: Path) -> ChildSpec:
    try:
        doc = json.loads(path.read_text())
    except (OSError, ValueError) as exc:
        raise SpecError(f"{path}: unreadable child spec ({exc})") from None
    if not isinstance(doc, dict):
        raise SpecError(f"{path}: a child spec is a JSON object")
    name, cmd = doc.get("name"), doc.get("cmd")
    if not isinstance(name, str) or name != path.stem:
        raise SpecError(f"{path}: 'name' must be the file's stem {path.stem!r}, got {name!r}")
    if not (isinstance(cmd, list) and cmd and all(isinstance(c, str) for c in cmd)):
        raise SpecError(f"{path}: 'cmd' must be a non-empty list of strings")
    hb = doc.get("heartbeat", "")
    if not isinstance(hb, str):
        raise SpecError(f"{path}: 'heartbeat' must be a topic name or empty")
    return ChildSpec(name, tuple(cmd), bool(doc.get("respawn", True)), bool(doc.get("required", False)), hb,
                     float(doc.get("seq", 0.0)))


def read_specs(run_dir: Path) -> tuple[dict[str, ChildSpec], list[str]]:
    """Every spec of the run in start order, and the problems of the unusable ones."""
    specs: dict[str, ChildSpec] = {}
    problems: list[str] = []
    for path in sorted((run_dir / SPEC_DIR).glob("*.json")):
        try:
            spec = parse_spec(path)
        except SpecError as exc:
            problems.append(str(exc))
            continue
        specs[spec.name] = spec
    return dict(sorted(specs.items(), key=lambda kv: kv[1].seq)), problems


def read_state(run_dir: Path) -> dict[str, Any] | None:
    """The supervisor's state file, None when absent or unreadable."""
    try:
        doc = json.loads((run_dir / STATE_FILE).read_text())
    except (OSError, ValueError):
        return None
    return doc if isinstance(doc, dict) else None


def main(argv: list[str] | None = None) -> int:
    argv = list(sys.argv[1:] if argv is None else argv)
    if "--" not in argv:
        print("run_files: usage: RUN_DIR NAME [--no-respawn] [--required] [--heartbeat T] -- CMD...", file=sys.stderr)
        return 2
    cut = argv.index("--")
    p = argparse.ArgumentParser(prog="python -m picker_supervisor.run_files")
    p.add_argument("run_dir", type=Path)
    p.add_argument("name")
    p.add_argument("--no-respawn", action="store_true")
    p.add_argument("--required", action="store_true")
    p.add_argument("--heartbeat", default="")
    args = p.parse_args(argv[:cut])
    cmd = argv[cut + 1:]
    if not cmd:
        print("run_files: no command after --", file=sys.stderr)
        return 2
    write_spec(args.run_dir, ChildSpec(args.name, tuple(cmd), not args.no_respawn, args.required, args.heartbeat))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
