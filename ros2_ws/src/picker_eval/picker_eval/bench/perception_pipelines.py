"""The perception pipelines the perception benchmark times: the code under test and a frozen baseline.

Each is configured as the nodes run it: the core dataclasses' defaults, the node's own defaults (its
`with_defaults(...)` overrides), config/NODE.yaml, then the scenario's parameter file
(scripts/lib/scenario.sh), and the stereo range correction file.

The baseline is the pipeline of BASELINE_COMMIT, byte for byte: `git archive` of its picker_core into a
temporary directory, under the package name picker_core_baseline (the one token renamed, so that both run
in one process, interleaved view by view, and see the same load), with that commit's node sources and
config files. It is reachable from the benchmark only.
"""

from __future__ import annotations

import ast
import dataclasses
import importlib
import importlib.util
import io
import re
import subprocess
import sys
import tarfile
import tempfile
import time
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from types import ModuleType
from typing import Any

import numpy as np
import yaml
from numpy.typing import NDArray
from picker_core.resources import ResourceError, config_dir, config_file

from picker_eval.bench.common import BenchError

# main when the perception work started (the segmentation/stereo split, bit-for-bit the code before it).
BASELINE_COMMIT = "902a1027ff84a18fb66ab29daf3ced2d0c49c339"
BASELINE_PACKAGE = "picker_core_baseline"
CORE_DIR = "ros2_ws/src/picker_core/picker_core"
NODE_DIR = "ros2_ws/src/picker_perception/picker_perception"
# Scenario parameter files of the nodes, after config/NODE.yaml (scripts/lib/scenario.sh).
SCENARIO_FILES = {
    ("stereo_ripeness", "citrus_tree"): "stereo_ripeness_citrus.yaml",
    ("fixed_depth", "citrus_tree"): "fixed_depth_citrus.yaml",
}
NODE_FILES = {"stereo_ripeness": "stereo_ripeness_node.py", "fixed_depth": "fixed_depth_node.py"}


@dataclass(frozen=True)
class StereoOut:
    """Published stereo fruit of one pair: centres in the left optical frame (m), stages."""

    positions: NDArray[np.float64]  # (N, 3)
    stages: NDArray[np.int64]
    ms: float  # wall time of the whole pair (segment both, match, range)
    cpu_ms: float


@dataclass(frozen=True)
class FixedOut:
    positions: NDArray[np.float64]  # (N, 3) fixed camera optical frame (m)
    stages: NDArray[np.int64]
    ms: float
    cpu_ms: float


def repository() -> Path:
    """The git checkout the configuration comes from (the baseline is archived from it)."""
    try:
        top = subprocess.run(["git", "-C", str(config_dir()), "rev-parse", "--show-toplevel"], check=True,
                             capture_output=True, text=True).stdout.strip()
    except (OSError, subprocess.CalledProcessError, ResourceError) as exc:
        raise BenchError(f"the baseline needs the git checkout of the configuration: {exc}") from exc
    return Path(top)


class Source:
    """Node sources and parameter files of one version: the installed code and configuration (commit
    None), or a commit of the repository (its layout then: NODE_DIR, config/)."""

    def __init__(self, commit: str | None) -> None:
        self.commit = commit

    def _git(self, *args: str) -> subprocess.CompletedProcess[str]:
        return subprocess.run(["git", "-C", str(repository()), *args], capture_output=True, text=True)

    def node(self, node: str) -> str:
        """The source of a perception node module."""
        if self.commit is None:
            spec = importlib.util.find_spec(f"picker_perception.{NODE_FILES[node][:-3]}")
            if spec is None or spec.origin is None:
                raise BenchError(f"no module picker_perception.{NODE_FILES[node][:-3]}")
            return Path(spec.origin).read_text()
        return self._show(f"{NODE_DIR}/{NODE_FILES[node]}")

    def config(self, name: str) -> str | None:
        """A parameter file's text, None when this version has none of that name."""
        if self.commit is None:
            try:
                return config_file(name).read_text()
            except ResourceError:
                return None
        r = self._git("cat-file", "-e", f"{self.commit}:config/{name}")
        return self._show(f"config/{name}") if r.returncode == 0 else None

    def _show(self, path: str) -> str:
        r = self._git("show", f"{self.commit}:{path}")
        if r.returncode != 0:
            raise BenchError(f"cannot read {path} at {str(self.commit)[:10]}: {r.stderr.strip()}")
        return r.stdout


def node_defaults(node_source: str) -> dict[str, Any]:
    """A node's own defaults in its source: the literal keywords of every `with_defaults(Cls, name=value)`
    call and the literal entries of module-level `NAME_DEFAULTS = {...}` dicts."""
    out: dict[str, Any] = {}
    tree = ast.parse(node_source)
    for node in ast.walk(tree):
        if isinstance(node, ast.Call) and getattr(node.func, "id", None) == "with_defaults":
            for kw in node.keywords:
                if kw.arg is not None:
                    out[kw.arg] = ast.literal_eval(kw.value)
    for stmt in tree.body:
        if isinstance(stmt, ast.Assign) and isinstance(stmt.value, ast.Dict) and any(
            isinstance(t, ast.Name) and t.id.endswith("_DEFAULTS") for t in stmt.targets
        ):
            out.update(ast.literal_eval(stmt.value))
    return out


def node_parameters(src: Source, node: str, scenario: str) -> dict[str, Any]:
    """The node's parameter values that differ from the core defaults, in the order the node applies them."""
    values = node_defaults(src.node(node))
    files = [f"{node}.yaml"]
    if (node, scenario) in SCENARIO_FILES:
        files.append(SCENARIO_FILES[node, scenario])
    for f in files:
        text = src.config(f)
        if text is None:
            continue
        try:
            doc = yaml.safe_load(text) or {}
            values.update(doc.get("/**", {}).get("ros__parameters", {}) or {})
        except (yaml.YAMLError, AttributeError) as exc:
            raise BenchError(f"cannot read {f}: {exc}") from exc
    return values


def _subset(cls: type, values: dict[str, Any]) -> dict[str, Any]:
    names = {f.name for f in dataclasses.fields(cls)}
    return {k: v for k, v in values.items() if k in names}


class Pipeline:
    """segment + match + range (stereo) and segment + size-prior depth (fixed) of one code version."""

    def __init__(self, name: str, core: Callable[[str], ModuleType], src: Source) -> None:
        self.name = name
        self.src = src
        self._seg = core("segmentation")
        self._stereo = core("stereo")
        self._mono = core("mono_depth")
        self._camera = core("camera")
        self._params = core("params")
        self._rangers: dict[str, Any] = {}
        self._fixed: dict[str, tuple[Any, Any, Any]] = {}

    def _segmentation(self, values: dict[str, Any]) -> Any:
        groups = [self._params.validate(g, _subset(g, values)) for g in self._seg.PARAM_GROUPS]
        return self._seg.from_groups(groups)

    def _cam(self, c: Any) -> Any:
        return self._camera.PinholeCamera(c.width, c.height, c.fx, c.fy, c.cx, c.cy, c.tx)

    def stereo(self, scenario: str, stereo_camera: Any, left: NDArray[np.uint8],
               right: NDArray[np.uint8]) -> StereoOut:
        if scenario not in self._rangers:
            values = node_parameters(self.src, "stereo_ripeness", scenario)
            match = self._params.validate(self._stereo.StereoMatchParams, _subset(self._stereo.StereoMatchParams,
                                                                                  values))
            corr_name = values.get("range_correction_file", "stereo_range_correction.yaml")
            corr = self._stereo.RangeCorrection()
            if corr_name:
                text = self.src.config(corr_name)
                if text is None:
                    raise BenchError(f"no range correction file {corr_name}")
                corr = self._stereo.RangeCorrection.from_mapping(yaml.safe_load(text)["model"])
            st = self._camera.StereoCamera(self._cam(stereo_camera.left), self._cam(stereo_camera.right))
            self._rangers[scenario] = self._stereo.StereoRipenessRanger(st, self._segmentation(values), match, corr)
        ranger = self._rangers[scenario]
        t0, c0 = time.perf_counter(), time.process_time()
        res = ranger.process(left, right)
        ms, cpu = (time.perf_counter() - t0) * 1e3, (time.process_time() - c0) * 1e3
        pos = np.array([f.position_left for f in res.fruits], dtype=float).reshape(-1, 3)
        return StereoOut(pos, np.array([f.stage for f in res.fruits], dtype=np.int64), ms, cpu)

    def fixed(self, scenario: str, camera: Any, image: NDArray[np.uint8]) -> FixedOut:
        if scenario not in self._fixed:
            values = node_parameters(self.src, "fixed_depth", scenario)
            depth = self._params.validate(self._mono.MonoDepthParams, _subset(self._mono.MonoDepthParams, values))
            self._fixed[scenario] = (self._segmentation(values), depth, self._cam(camera))
        seg, depth, cam = self._fixed[scenario]
        t0, c0 = time.perf_counter(), time.process_time()
        fruits, _ = self._mono.estimate_fruits(self._seg.segment(image, seg).blobs, cam, depth)
        ms, cpu = (time.perf_counter() - t0) * 1e3, (time.process_time() - c0) * 1e3
        pos = np.array([f.position_cam for f in fruits], dtype=float).reshape(-1, 3)
        return FixedOut(pos, np.array([f.stage for f in fruits], dtype=np.int64), ms, cpu)


def current() -> Pipeline:
    """The working tree's pipeline (what the nodes run)."""
    return Pipeline("current", lambda m: importlib.import_module(f"picker_core.{m}"), Source(None))


def baseline(tmp: Path, commit: str = BASELINE_COMMIT) -> Pipeline:
    """The frozen pipeline of `commit` (see the module docstring), unpacked under tmp."""
    try:
        tar = subprocess.run(["git", "-C", str(repository()), "archive", commit, CORE_DIR], check=True,
                             capture_output=True).stdout
    except (OSError, subprocess.CalledProcessError) as exc:
        raise BenchError(f"cannot archive {CORE_DIR} at {commit[:10]} (a git checkout is needed): {exc}") from exc
    dest = tmp / BASELINE_PACKAGE
    token = re.compile(r"\bpicker_core\b")
    with tarfile.open(fileobj=io.BytesIO(tar)) as tf:
        for m in tf.getmembers():
            if not m.isfile() or not m.name.endswith(".py"):
                continue
            f = tf.extractfile(m)
            if f is None:
                continue
            out = dest / Path(m.name).relative_to(CORE_DIR)
            out.parent.mkdir(parents=True, exist_ok=True)
            out.write_text(token.sub(BASELINE_PACKAGE, f.read().decode()))
    if str(tmp) not in sys.path:
        sys.path.insert(0, str(tmp))
    return Pipeline("baseline", lambda m: importlib.import_module(f"{BASELINE_PACKAGE}.{m}"), Source(commit))


def baseline_dir() -> tempfile.TemporaryDirectory[str]:
    return tempfile.TemporaryDirectory(prefix="picker_bench_baseline_")
