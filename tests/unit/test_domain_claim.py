"""A ROS_DOMAIN_ID claim holds for its holder's lifetime: scripts/lib/domain.sh (shell) and
picker_eval.domain (Python) take the same lock files, concurrent claims get different ids, and an id is
free again only once its holder has exited. Real processes and real flocks, in a private lock directory."""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[2]
DOMAIN_SH = ROOT / "scripts" / "lib" / "domain.sh"
LO, HI = 40, 42  # a two-id range: two holders take it all


class Holder:
    """A bash process that sources domain.sh, claims in [lo, hi), prints the id and holds it until its
    stdin closes."""

    def __init__(self, lock_dir: Path, lo: int = LO, hi: int = HI) -> None:
        env = {**os.environ, "PICKER_DOMAIN_LOCK_DIR": str(lock_dir)}
        script = f'source "{DOMAIN_SH}"; claim_domain {lo} {hi} || exit 3; echo "$ROS_DOMAIN_ID"; read -r _ || true'
        self.proc = subprocess.Popen(["bash", "-c", script], env=env, stdin=subprocess.PIPE,
                                     stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)

    def domain(self, timeout: float = 10.0) -> int | None:
        """The claimed id, or None when the claim failed (every id taken)."""
        assert self.proc.stdout is not None
        line = self.proc.stdout.readline()
        if not line:
            self.proc.wait(timeout=timeout)
            return None
        return int(line)

    def release(self, timeout: float = 10.0) -> int:
        assert self.proc.stdin is not None
        self.proc.stdin.close()
        return self.proc.wait(timeout=timeout)


def python_claim(lock_dir: Path, lo: int = LO, hi: int = HI) -> int | None:
    """picker_eval.domain.claim_domain in a fresh interpreter (the lock dies with it)."""
    code = ("import sys\nfrom picker_eval.domain import DomainError, claim_domain\n"
            f"try:\n    print(claim_domain({lo}, {hi}))\nexcept DomainError:\n    sys.exit(3)\n")
    env = {**os.environ, "PICKER_DOMAIN_LOCK_DIR": str(lock_dir)}
    res = subprocess.run([sys.executable, "-c", code], env=env, capture_output=True, text=True, timeout=60)
    if res.returncode == 3:
        return None
    assert res.returncode == 0, res.stderr
    return int(res.stdout.strip().splitlines()[-1])


@pytest.fixture
def lock_dir(tmp_path: Path) -> Path:
    return tmp_path


def test_concurrent_claims_get_different_ids_and_exclude_a_third(lock_dir: Path) -> None:
    a, b = Holder(lock_dir), Holder(lock_dir)
    try:
        da, db = a.domain(), b.domain()
        assert da is not None and db is not None
        assert {da, db} == {LO, LO + 1}
        # Both ids held: a third claim fails, from shell and from Python alike (same lock files).
        c = Holder(lock_dir)
        assert c.domain() is None and c.proc.returncode == 3
        assert python_claim(lock_dir) is None
    finally:
        a.release()
        b.release()


def test_id_is_released_only_when_the_holder_exits(lock_dir: Path) -> None:
    a = Holder(lock_dir, LO, LO + 1)
    try:
        assert a.domain() == LO
        # The claim outlives the command that made it: still taken while the holder runs.
        assert python_claim(lock_dir, LO, LO + 1) is None
        assert Holder(lock_dir, LO, LO + 1).domain() is None
    finally:
        assert a.release() == 0
    assert python_claim(lock_dir, LO, LO + 1) == LO
    b = Holder(lock_dir, LO, LO + 1)
    try:
        assert b.domain() == LO
    finally:
        b.release()


def test_children_keep_the_claim_until_they_exit(lock_dir: Path) -> None:
    """A node started by the claiming script inherits the lock: the id stays taken until it exits too."""
    env = {**os.environ, "PICKER_DOMAIN_LOCK_DIR": str(lock_dir)}
    script = (f'source "{DOMAIN_SH}"; claim_domain {LO} {LO + 1} || exit 3; '
              'sleep 600 < /dev/null > /dev/null 2>&1 & echo "$!"')
    res = subprocess.run(["bash", "-c", script], env=env, capture_output=True, text=True, timeout=30)
    assert res.returncode == 0, res.stderr
    child = int(res.stdout.strip())
    try:
        assert python_claim(lock_dir, LO, LO + 1) is None  # the script is gone, its child holds the id
    finally:
        os.kill(child, signal.SIGTERM)
    deadline = time.monotonic() + 20.0  # the child's exit closes its descriptor, whoever reaps it
    while python_claim(lock_dir, LO, LO + 1) != LO:
        assert time.monotonic() < deadline, "the id was not released after the child exited"


def test_empty_or_invalid_range_is_refused(lock_dir: Path) -> None:
    from picker_eval.domain import claim_domain

    with pytest.raises(ValueError, match="outside"):
        claim_domain(230, 240)
    h = Holder(lock_dir, 5, 5)
    assert h.domain() is None
    assert "empty range" in (h.proc.stderr.read() if h.proc.stderr else "")
