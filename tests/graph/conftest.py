"""Fixtures for graph tests: a private ROS domain per session, a test node, and node processes."""

from __future__ import annotations

import os
import sys
from collections.abc import Iterator
from pathlib import Path

import pytest

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))
from rosgraph import ROOT, NodeProcess, claim_domain, ros_env, wait_for  # noqa: E402

DOMAIN = claim_domain()
os.environ.update(ros_env(DOMAIN))

pytestmark = pytest.mark.graph


@pytest.fixture(scope="session")
def domain_id() -> int:
    return DOMAIN


@pytest.fixture(scope="session")
def env() -> dict[str, str]:
    return ros_env(DOMAIN)


@pytest.fixture(scope="session")
def rclpy_context() -> Iterator[None]:
    import rclpy

    rclpy.init()
    yield
    rclpy.try_shutdown()


@pytest.fixture
def node(rclpy_context, request):  # noqa: ANN001, ANN201
    import rclpy

    n = rclpy.create_node("test_" + request.node.name.replace("[", "_").replace("]", "").replace("-", "_")[:40])
    yield n
    n.destroy_node()


@pytest.fixture
def procs(env: dict[str, str], tmp_path: Path) -> Iterator[list[NodeProcess]]:
    """A list to append started NodeProcess objects to; all are stopped after the test."""
    started: list[NodeProcess] = []
    yield started
    for p in reversed(started):
        p.stop()


@pytest.fixture
def launch(procs: list[NodeProcess], env: dict[str, str], tmp_path: Path):  # noqa: ANN201
    """launch(package, executable, *ros_args) -> NodeProcess (stopped after the test)."""

    def _launch(package: str, name: str, *ros_args: str) -> NodeProcess:
        p = NodeProcess.node(package, name, *ros_args, env=env, log_dir=tmp_path)
        procs.append(p)
        return p

    return _launch


@pytest.fixture
def run_script(procs: list[NodeProcess], env: dict[str, str], tmp_path: Path):  # noqa: ANN201
    """run_script(path, *args) -> NodeProcess for a Python script under the venv interpreter."""

    def _run(path: Path, *args: str) -> NodeProcess:
        p = NodeProcess.script(path, *args, env=env, log_dir=tmp_path)
        procs.append(p)
        return p

    return _run


__all__ = ["ROOT", "wait_for", "NodeProcess"]
