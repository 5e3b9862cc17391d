"""A private ROS_DOMAIN_ID for as long as this process lives: concurrent runs on one machine never share one.

A domain d is taken by holding an exclusive flock on `<lock dir>/picker_ros_domain_<d>.lock` (lock dir
/tmp, or $PICKER_DOMAIN_LOCK_DIR). The lock lives with the open file: it is released when the process
(and every child that inherited the descriptor) has exited, never earlier. scripts/lib/domain.sh takes
the same locks from shell scripts, so scripts, benchmarks and tests exclude each other
(tests/unit/test_domain_claim.py).
"""

from __future__ import annotations

import fcntl
import os
import random
from pathlib import Path
from typing import IO

from picker_core.resources import config_file

LOCK_DIR_ENV = "PICKER_DOMAIN_LOCK_DIR"
MAX_DOMAIN_ID = 232  # ROS_DOMAIN_ID 0-232 is valid with Fast DDS; 233 fails

_held: dict[int, IO[str]] = {}  # kept open for the process lifetime: closing a file releases its lock


class DomainError(RuntimeError):
    """No free domain id in the requested range."""


def lock_path(domain: int) -> Path:
    """The lock file of `domain` (the same name scripts/lib/domain.sh uses)."""
    return Path(os.environ.get(LOCK_DIR_ENV) or "/tmp") / f"picker_ros_domain_{domain}.lock"


def claim_domain(lo: int, hi: int) -> int:
    """Lock and return a free ROS_DOMAIN_ID in [lo, hi), tried in a per-process shuffled order (fewer
    collisions between processes starting together); held until this process exits."""
    if not 0 <= lo < hi <= MAX_DOMAIN_ID + 1:
        raise ValueError(f"domain range [{lo}, {hi}) is outside 0..{MAX_DOMAIN_ID}")
    ids = list(range(lo, hi))
    random.Random(os.getpid()).shuffle(ids)
    for d in ids:
        f = open(lock_path(d), "w")  # noqa: SIM115 - held for the process lifetime
        try:
            fcntl.flock(f, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except OSError:
            f.close()
            continue
        _held[d] = f
        return d
    raise DomainError(f"no free ROS_DOMAIN_ID in [{lo}, {hi})")


def ros_env(domain: int, base: dict[str, str] | None = None) -> dict[str, str]:
    """An environment for node processes on `domain`: this project's DDS settings (localhost discovery, the
    Fast DDS profile unless one is set, unbuffered output, no colours) and none of the wheels' bootstrap
    state of the parent interpreter."""
    env = dict(os.environ if base is None else base)
    env["ROS_DOMAIN_ID"] = str(domain)
    env["ROS_AUTOMATIC_DISCOVERY_RANGE"] = "LOCALHOST"
    if "FASTRTPS_DEFAULT_PROFILES_FILE" not in env:
        env["FASTRTPS_DEFAULT_PROFILES_FILE"] = str(config_file("fastdds.xml"))
    env["PYTHONUNBUFFERED"] = "1"
    env["RCUTILS_COLORIZED_OUTPUT"] = "0"
    env.pop("_ROS_WHEELS_BOOTSTRAP_COMPLETE", None)
    return env
