"""Where evaluation and run control put their outputs: bags/, log/ and results/ under one run root.

The run root is an explicit directory when a caller gives one, else `$PICKER_ROOT` (set by scripts/env.sh
to the repository); there is no guessing from this file's location. Configuration is not found here:
that is `picker_core.resources.config_dir()` / `config_file()`.
"""

from __future__ import annotations

import os
from pathlib import Path

ROOT_ENV = "PICKER_ROOT"
OUTPUT_KINDS = ("bags", "log", "results")


class RunRootError(RuntimeError):
    """No run root: none given and $PICKER_ROOT is not set."""


def run_root(explicit: str | Path | None = None) -> Path:
    """The directory holding bags/, log/ and results/: `explicit`, else $PICKER_ROOT."""
    if explicit is not None and str(explicit):
        return Path(explicit)
    env = os.environ.get(ROOT_ENV)
    if not env:
        raise RunRootError(f"no run root: ${ROOT_ENV} is not set (source scripts/env.sh) and none was given")
    return Path(env)


def output_dir(kind: str, name: str = "", root: str | Path | None = None) -> Path:
    """`<run root>/<kind>/<name>` for kind bags, log or results (not created)."""
    if kind not in OUTPUT_KINDS:
        raise ValueError(f"output kind must be one of {', '.join(OUTPUT_KINDS)}, got {kind!r}")
    d = run_root(root) / kind
    return d / name if name else d
