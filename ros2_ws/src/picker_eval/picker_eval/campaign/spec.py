"""A campaign spec: which harvests (cells x seeds) and which other benchmarks to run, read from YAML or argv.

A spec file (config/campaigns/NAME.yaml):

    name: lab_box_laws            # results go to campaigns/NAME/ under the run root
    description: two servo laws on Shi's pick-box rig
    base: {scenario: lab_box}     # harvest.sh settings every cell shares
    matrix:                       # the cross product of these axes, on top of base
      controller: [shi_p, mehta_tsmc]
    cells:                        # and/or cells listed one by one (key required), on top of base
      - {key: hanger_0, scenario: lab_hanger, set: [arrangement=0], seeds: 1, seed_offset: 0}
    benchmarks:                   # other benchmarks: python -m picker_eval.bench.MODULE --json
      - {key: stereo, module: stereo}
    seed: 7                       # first seed; a cell runs seeds seed+seed_offset .. +seeds-1
    seeds: 2
    timeout: 1800                 # wall seconds per harvest (harvest.sh --timeout)
    retries: 1                    # a failed run is retried this often (0 or 1) on another worker
    report: bench_all             # optional: also write docs/RESULTS.md's bench-all table

Settings (base, a cell, a matrix axis): scenario, controller, global, realism, rtf, aisles, aisle_length, set
(list of PARAM=VALUE, harvest.sh --set) and param (list of NODE:NAME=VALUE, harvest.sh --param). An unset
controller/global/realism is the scenario's default, as in harvest.sh. Every key is checked here: a typo
fails before any harvest starts, with the key named.
"""

from __future__ import annotations

import itertools
import re
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field, fields, replace
from pathlib import Path
from typing import Any

import yaml
from picker_core.servo.laws import CONTROLLERS

GLOBAL_SOURCES = ("stereo", "fixed", "both")
REPORTS = ("bench_all",)
SETTING_KEYS = ("scenario", "controller", "global", "realism", "rtf", "aisles", "aisle_length", "set", "param")
_SPEC_KEYS = {"name", "description", "base", "matrix", "cells", "benchmarks", "seed", "seeds", "timeout",
              "retries", "report", "collect_bags"}
_CELL_KEYS = {"key", "seeds", "seed_offset", "bench", *SETTING_KEYS}
_NAME_RE = re.compile(r"^[A-Za-z0-9][A-Za-z0-9_.-]*$")
_SET_RE = re.compile(r"^[a-z_][a-z0-9_.]*=[^=]+$")
_PARAM_RE = re.compile(r"^[a-z_]+:[a-z_][a-z0-9_.]*=.+$")


class SpecError(ValueError):
    """A spec that cannot run; the message names the offending key."""


@dataclass(frozen=True)
class Settings:
    """The harvest.sh options of one cell (everything but the seed, the run name and the timeout)."""

    scenario: str = "greenhouse_tomato"
    controller: str | None = None
    global_source: str | None = None
    realism: str | None = None
    rtf: float = 1.0
    aisles: int | None = None
    aisle_length: float | None = None
    set: tuple[str, ...] = ()
    param: tuple[str, ...] = ()

    def harvest_args(self, seed: int) -> list[str]:
        """harvest.sh arguments for this cell and `seed` (without --run and --timeout)."""
        a = ["--scenario", self.scenario, "--seed", str(seed), "--rtf", _num(self.rtf)]
        for opt, v in (("--controller", self.controller), ("--global", self.global_source),
                       ("--realism", self.realism), ("--aisles", self.aisles),
                       ("--aisle-length", self.aisle_length)):
            if v is not None:
                a += [opt, _num(v) if isinstance(v, float) else str(v)]
        for kv in self.set:
            a += ["--set", kv]
        for kv in self.param:
            a += ["--param", kv]
        return a

    def as_dict(self) -> dict[str, Any]:
        """The settings under their spec names (`global`, not `global_source`); unset ones left out."""
        out: dict[str, Any] = {}
        for f in fields(self):
            v = getattr(self, f.name)
            if v is None or v == ():
                continue
            out["global" if f.name == "global_source" else f.name] = list(v) if isinstance(v, tuple) else v
        return out


@dataclass(frozen=True)
class Cell:
    """One combination of settings, harvested on each of `seeds`; `bench` names the bench-all figure it feeds."""

    key: str
    settings: Settings
    seeds: tuple[int, ...]
    bench: str | None = None


@dataclass(frozen=True)
class Benchmark:
    """A non-harvest benchmark run as one job: `python -m picker_eval.bench.MODULE --json --seed SEED ...`."""

    key: str
    module: str
    args: tuple[str, ...] = ()


@dataclass(frozen=True)
class Spec:
    name: str
    cells: tuple[Cell, ...]
    benchmarks: tuple[Benchmark, ...] = ()
    description: str = ""
    seed: int = 0
    timeout_s: float = 1800.0
    retries: int = 1
    collect_bags: bool = False
    report: str | None = None
    varied: tuple[str, ...] = field(default=())  # the settings that differ between cells (table columns)

    def cell(self, key: str) -> Cell:
        for c in self.cells:
            if c.key == key:
                return c
        raise KeyError(key)


def _num(v: float | int) -> str:
    return f"{v:g}" if isinstance(v, float) else str(v)


def slug(value: Any) -> str:
    """A file-name-safe rendering of a setting value (lists joined with '+')."""
    if isinstance(value, (list, tuple)):
        return "+".join(slug(v) for v in value) or "none"
    s = _num(value) if isinstance(value, float) else str(value)
    return re.sub(r"[^A-Za-z0-9_.=-]+", "-", s).strip("-") or "none"


def _strings(where: str, v: Any, pattern: re.Pattern[str], form: str) -> tuple[str, ...]:
    items = [v] if isinstance(v, str) else v
    if not isinstance(items, (list, tuple)):
        raise SpecError(f"{where}: expected {form} or a list of them, got {v!r}")
    for s in items:
        if not isinstance(s, str) or not pattern.match(s):
            raise SpecError(f"{where}: expected {form}, got {s!r}")
    return tuple(items)


def _choice(where: str, v: Any, choices: Sequence[str]) -> str:
    if v not in choices:
        raise SpecError(f"{where}: {v!r} is not one of {', '.join(choices)}")
    return str(v)


def _number(where: str, v: Any, lo: float, integer: bool = False) -> Any:
    ok = isinstance(v, int) if integer else isinstance(v, (int, float))
    if isinstance(v, bool) or not ok or v < lo:
        raise SpecError(f"{where}: expected {'an integer' if integer else 'a number'} >= {lo:g}, got {v!r}")
    return int(v) if integer else float(v)


def apply_settings(base: Settings, values: Mapping[str, Any], where: str, extend: bool = True) -> Settings:
    """`base` with `values` (spec names) applied; set/param lists are appended to base's when `extend`."""
    changes: dict[str, Any] = {}
    for k, v in values.items():
        w = f"{where}.{k}"
        if k not in SETTING_KEYS:
            raise SpecError(f"{w}: unknown setting (choose from {', '.join(SETTING_KEYS)})")
        if k == "scenario":
            if not isinstance(v, str) or not _NAME_RE.match(v):
                raise SpecError(f"{w}: expected a scenario name, got {v!r}")
            changes["scenario"] = v
        elif k == "controller":
            changes["controller"] = _choice(w, v, CONTROLLERS)
        elif k == "global":
            changes["global_source"] = _choice(w, v, GLOBAL_SOURCES)
        elif k == "realism":
            if not isinstance(v, str) or not _NAME_RE.match(v):
                raise SpecError(f"{w}: expected a realism profile name, got {v!r}")
            changes["realism"] = v
        elif k == "rtf":
            changes["rtf"] = _number(w, v, 0.0)
        elif k == "aisles":
            changes["aisles"] = _number(w, v, 1, integer=True)
        elif k == "aisle_length":
            changes["aisle_length"] = _number(w, v, 0.1)
        elif k in ("set", "param"):
            pattern, form = (_SET_RE, "PARAM=VALUE") if k == "set" else (_PARAM_RE, "NODE:NAME=VALUE")
            new = _strings(w, v, pattern, form)
            changes[k] = (getattr(base, k) + new) if extend else new
    return replace(base, **changes)


def _seed_list(where: str, first: int, count: Any, offset: Any) -> tuple[int, ...]:
    n = _number(f"{where}.seeds", count, 1, integer=True)
    off = _number(f"{where}.seed_offset", offset, 0, integer=True)
    return tuple(first + off + i for i in range(n))


@dataclass(frozen=True)
class Overrides:
    """Command-line changes to a spec file: --name, --seed, --seeds, --timeout, --collect-bags, --only."""

    name: str | None = None
    seed: int | None = None
    seeds: int | None = None
    timeout_s: float | None = None
    collect_bags: bool = False
    only: tuple[str, ...] = ()


def build(doc: Mapping[str, Any], ov: Overrides = Overrides(), where: str = "spec") -> Spec:
    """A checked Spec from a parsed YAML document and command-line overrides."""
    if not isinstance(doc, Mapping):
        raise SpecError(f"{where}: expected a mapping at the top, got {type(doc).__name__}")
    unknown = sorted(set(doc) - _SPEC_KEYS)
    if unknown:
        raise SpecError(f"{where}: unknown key(s) {unknown} (choose from {', '.join(sorted(_SPEC_KEYS))})")
    name = ov.name or doc.get("name")
    if not isinstance(name, str) or not _NAME_RE.match(name):
        raise SpecError(f"{where}.name: expected a name of letters, digits, '_', '.', '-', got {name!r}")
    first = _number(f"{where}.seed", ov.seed if ov.seed is not None else doc.get("seed", 0), 0, integer=True)
    count = _number(f"{where}.seeds", ov.seeds if ov.seeds is not None else doc.get("seeds", 1), 1, integer=True)
    base_doc = doc.get("base") or {}
    if not isinstance(base_doc, Mapping):
        raise SpecError(f"{where}.base: expected a mapping of settings")
    base = apply_settings(Settings(), base_doc, f"{where}.base")
    cells: list[Cell] = []
    matrix = doc.get("matrix") or {}
    if not isinstance(matrix, Mapping):
        raise SpecError(f"{where}.matrix: expected a mapping of setting -> list of values")
    axes: list[tuple[str, list[Any]]] = []
    for k, values in matrix.items():
        vals = values if isinstance(values, list) else [values]
        if not vals:
            raise SpecError(f"{where}.matrix.{k}: empty list of values")
        axes.append((str(k), vals))
    if axes:
        for combo in itertools.product(*(vals for _, vals in axes)):
            settings = base
            for (k, _), v in zip(axes, combo):
                settings = apply_settings(settings, {k: v}, f"{where}.matrix")
            parts = [f"{k}-{slug(v)}" for (k, vals), v in zip(axes, combo) if len(vals) > 1]
            cells.append(Cell("_".join(parts) or "base", settings, _seed_list(f"{where}.matrix", first, count, 0)))
    listed = doc.get("cells") or []
    if not isinstance(listed, list):
        raise SpecError(f"{where}.cells: expected a list of cells")
    for i, c in enumerate(listed):
        w = f"{where}.cells[{i}]"
        if not isinstance(c, Mapping):
            raise SpecError(f"{w}: expected a mapping")
        bad = sorted(set(c) - _CELL_KEYS)
        if bad:
            raise SpecError(f"{w}: unknown key(s) {bad} (choose from {', '.join(sorted(_CELL_KEYS))})")
        key = c.get("key")
        if not isinstance(key, str) or not _NAME_RE.match(key):
            raise SpecError(f"{w}.key: expected a cell name of letters, digits, '_', '.', '-', got {key!r}")
        bench = c.get("bench")
        if bench is not None and (not isinstance(bench, str) or not _NAME_RE.match(bench)):
            raise SpecError(f"{w}.bench: expected a benchmark key, got {bench!r}")
        settings = apply_settings(base, {k: v for k, v in c.items() if k in SETTING_KEYS}, w)
        seeds = _seed_list(w, first, c.get("seeds", count), c.get("seed_offset", 0))
        cells.append(Cell(key, settings, seeds, bench))
    benches: list[Benchmark] = []
    listed_b = doc.get("benchmarks") or []
    if not isinstance(listed_b, list):
        raise SpecError(f"{where}.benchmarks: expected a list")
    for i, b in enumerate(listed_b):
        w = f"{where}.benchmarks[{i}]"
        if not isinstance(b, Mapping) or set(b) - {"key", "module", "args"}:
            raise SpecError(f"{w}: expected a mapping of key, module and optional args")
        key, module = b.get("key"), b.get("module", b.get("key"))
        if not isinstance(key, str) or not _NAME_RE.match(key):
            raise SpecError(f"{w}.key: expected a benchmark key, got {key!r}")
        if not isinstance(module, str) or not re.match(r"^[a-z_][a-z0-9_]*$", module):
            raise SpecError(f"{w}.module: expected a picker_eval.bench module name, got {module!r}")
        args = b.get("args") or []
        if not isinstance(args, list) or not all(isinstance(a, (str, int, float)) for a in args):
            raise SpecError(f"{w}.args: expected a list of arguments")
        benches.append(Benchmark(key, module, tuple(str(a) for a in args)))
    keys = [c.key for c in cells] + [b.key for b in benches]
    dup = sorted({k for k in keys if keys.count(k) > 1})
    if dup:
        raise SpecError(f"{where}: cell/benchmark key(s) {dup} appear twice")
    if ov.only:
        groups = {c.bench or c.key for c in cells} | {b.key for b in benches}
        missing = sorted(set(ov.only) - groups)
        if missing:
            raise SpecError(f"--only: unknown key(s) {missing} (choose from {', '.join(sorted(groups))})")
        cells = [c for c in cells if (c.bench or c.key) in ov.only]
        benches = [b for b in benches if b.key in ov.only]
    if not cells and not benches:
        raise SpecError(f"{where}: no cells and no benchmarks: nothing to run")
    retries = _number(f"{where}.retries", doc.get("retries", 1), 0, integer=True)
    if retries > 1:
        raise SpecError(f"{where}.retries: 0 or 1 (a run is retried at most once), got {retries}")
    report = doc.get("report")
    if report is not None:
        report = _choice(f"{where}.report", report, REPORTS)
    timeout = ov.timeout_s if ov.timeout_s is not None else doc.get("timeout", 1800)
    varied = tuple(k for k in SETTING_KEYS if len({slug(c.settings.as_dict().get(k)) for c in cells}) > 1)
    return Spec(name=name, cells=tuple(cells), benchmarks=tuple(benches), description=str(doc.get("description", "")),
                seed=first, timeout_s=_number(f"{where}.timeout", timeout, 10.0),
                retries=retries, collect_bags=bool(ov.collect_bags or doc.get("collect_bags", False)),
                report=report, varied=varied)


def load(path: Path, ov: Overrides = Overrides()) -> Spec:
    """The spec in the YAML file at `path`."""
    try:
        doc = yaml.safe_load(path.read_text())
    except OSError as exc:
        raise SpecError(f"cannot read the spec {path}: {exc}") from exc
    except yaml.YAMLError as exc:
        raise SpecError(f"{path}: not valid YAML ({exc})") from exc
    return build(doc, ov, where=path.name)


def from_argv(scenario: str, axes: Mapping[str, str | None], set_: Sequence[str], param: Sequence[str],
              ov: Overrides) -> Spec:
    """The command-line matrix form: comma-separated values per axis (`--controller shi_p,mehta_tsmc`),
    --set/--param applied to every cell. The campaign is named after the matrix unless --name is given."""
    matrix: dict[str, Any] = {"scenario": scenario.split(",")}
    for k, v in axes.items():
        if v:
            vals: list[Any] = v.split(",")
            if k == "rtf":
                try:
                    vals = [float(x) for x in vals]
                except ValueError as exc:
                    raise SpecError(f"--rtf: expected numbers, got {v!r}") from exc
            matrix[k] = vals
    first = ov.seed if ov.seed is not None else 0
    n = ov.seeds if ov.seeds is not None else 1
    name = ov.name or slug("_".join([slug(matrix["scenario"])] + [f"{k}-{slug(v)}" for k, v in matrix.items()
                                                                  if k != "scenario"] + [f"s{first}x{n}"]))
    doc = {"name": name[:120], "base": {"set": list(set_), "param": list(param)}, "matrix": matrix,
           "seed": first, "seeds": n}
    return build(doc, replace(ov, name=None), where="command line")
