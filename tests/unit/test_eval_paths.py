"""Outputs (bags/, log/, results/) are located one way: under the run root given explicitly or by
$PICKER_ROOT (picker_eval.paths); without either, a clear error instead of a guess."""

from __future__ import annotations

from pathlib import Path

import pytest
from picker_eval.paths import RunRootError, output_dir, run_root


def test_explicit_root_wins_over_the_environment(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.setenv("PICKER_ROOT", "/somewhere/else")
    assert run_root(tmp_path) == tmp_path
    assert output_dir("bags", "run1", tmp_path) == tmp_path / "bags" / "run1"
    assert output_dir("results") == Path("/somewhere/else/results")


def test_no_root_is_an_error(monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.delenv("PICKER_ROOT", raising=False)
    with pytest.raises(RunRootError, match="PICKER_ROOT"):
        run_root()


def test_unknown_output_kind(tmp_path: Path) -> None:
    with pytest.raises(ValueError, match="bags, log, results"):
        output_dir("config", root=tmp_path)
