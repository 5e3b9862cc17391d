"""The PyBullet engine of one World: a DIRECT client, the fixed time step and step count, a scratch directory.

Every other part of the world (robot, fruit, scenery, cameras) draws on this one client; nothing is
module-global. Time is `steps * time_step` (s), so it is exact and restores exactly.

Renderer: EGL (Mesa llvmpipe on a machine without a GPU) when its plugin loads, else TinyRenderer. The EGL
plugin prints its GL vendor to the C stdout; `quiet_stdout` keeps that out of a bench's last-line JSON.
"""

from __future__ import annotations

import contextlib
import ctypes
import os
import pkgutil
import sys
import tempfile
from collections.abc import Iterator, Sequence
from pathlib import Path

import numpy as np
import pybullet
from numpy.typing import NDArray
from picker_core.transforms import make_transform, quaternion_to_matrix
from pybullet_utils import bullet_client

from picker_world.errors import WorldConfigError

RENDERERS = ("auto", "egl", "tiny")
GRAVITY_MPS2 = 9.81
SOLVER_ITERATIONS = 50

_LIBC = ctypes.CDLL(None)


@contextlib.contextmanager
def quiet_stdout() -> Iterator[None]:
    """Silence the C-level stdout chatter of the EGL plugin (keeps benches' last-line JSON clean)."""
    try:
        fd = os.dup(1)
    except OSError:
        yield
        return
    sys.stdout.flush()
    try:
        with open(os.devnull, "w") as devnull:
            os.dup2(devnull.fileno(), 1)
            yield
    finally:
        _LIBC.fflush(None)  # what C printed into its stdio buffer goes to /dev/null, not after our output
        os.dup2(fd, 1)
        os.close(fd)


def pose_to_T(pos: Sequence[float], quat: Sequence[float]) -> NDArray[np.float64]:
    """4x4 transform from a PyBullet (position, quaternion xyzw) pair."""
    return make_transform(pos, quaternion_to_matrix(quat))


def check_settings(time_step: float, renderer: str) -> None:
    """WorldConfigError unless time_step (s) is in [1e-4, 0.05] and renderer is one of RENDERERS."""
    if not (np.isfinite(time_step) and 1e-4 <= time_step <= 0.05):
        raise WorldConfigError("time_step", f"must be in [1e-4, 0.05] s, got {time_step}")
    if renderer not in RENDERERS:
        raise WorldConfigError("renderer", f"must be auto, egl or tiny, got {renderer!r}")


class Engine:
    """One PyBullet DIRECT client stepped at a fixed rate, with its renderer and scratch files.

    `p` is the client; after close() it is None (the world is unusable then).
    """

    def __init__(self, time_step: float, renderer: str) -> None:
        check_settings(time_step, renderer)
        self.time_step = float(time_step)
        self.steps = 0
        self._tmp = tempfile.TemporaryDirectory(prefix="picker_world_")
        self.scratch = Path(self._tmp.name)  # generated URDF and OBJ files
        self.p = bullet_client.BulletClient(connection_mode=pybullet.DIRECT)
        p = self.p
        p.setGravity(0, 0, -GRAVITY_MPS2)
        p.setTimeStep(self.time_step)
        p.setPhysicsEngineParameter(deterministicOverlappingPairs=1, numSolverIterations=SOLVER_ITERATIONS)
        self.render_flag, self.renderer_name = self._load_renderer(renderer)

    @property
    def time_s(self) -> float:
        return self.steps * self.time_step

    def _load_renderer(self, choice: str) -> tuple[int, str]:
        if choice in ("auto", "egl"):
            loader = pkgutil.get_loader("eglRenderer")
            plugin = -1
            if loader is not None:
                with quiet_stdout():
                    plugin = self.p.loadPlugin(loader.get_filename(), "_eglRendererPlugin")  # type: ignore[attr-defined]
            if plugin >= 0:
                return pybullet.ER_BULLET_HARDWARE_OPENGL, "egl"
            if choice == "egl":
                raise WorldConfigError("renderer", "the EGL plugin did not load (no libEGL / Mesa?)")
        return pybullet.ER_TINY_RENDERER, "tiny"

    def close(self) -> None:
        if self.p is not None:
            with quiet_stdout():
                self.p.disconnect()
            self.p = None  # type: ignore[assignment]
            self._tmp.cleanup()
