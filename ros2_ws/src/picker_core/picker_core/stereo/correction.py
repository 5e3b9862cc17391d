"""The residual range error model of Shi eq. 11, error(z) = a * z^b, subtracted from measured depths.

Fitted on the depth_sweep scenario by picker_eval.calibrate_stereo_range, which writes the `model`
mapping of config/stereo_range_correction.yaml ({a, b}; z and error in metres).
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import yaml
from numpy.typing import NDArray

from picker_core.stereo.params import StereoError


@dataclass(frozen=True)
class RangeCorrection:
    """Shi eq. 11 error model: error_m = a * z_m ** b, subtracted from the measured depth z (m)."""

    a: float = 0.0
    b: float = 1.0

    def __post_init__(self) -> None:
        if not (np.isfinite(self.a) and np.isfinite(self.b)):
            raise StereoError(f"range correction must be finite, got a={self.a} b={self.b}")

    def error_m(self, z_m: NDArray[np.float64] | float) -> NDArray[np.float64]:
        return self.a * np.power(np.asarray(z_m, dtype=float), self.b)

    def apply(self, points_cam: NDArray[np.float64]) -> NDArray[np.float64]:
        """Correct (N,3) optical-frame points along their rays so that z becomes z - error(z)."""
        p = np.atleast_2d(np.asarray(points_cam, dtype=float))
        z = p[:, 2]
        scale = (z - self.error_m(z)) / z
        return p * scale[:, None]

    @classmethod
    def fit(
        cls, z_m: NDArray[np.float64], error_m: NDArray[np.float64], b_grid: NDArray[np.float64] | None = None
    ) -> RangeCorrection:
        """Least squares over a grid of exponents b, with the closed-form a for each b (deterministic)."""
        z = np.asarray(z_m, dtype=float).reshape(-1)
        e = np.asarray(error_m, dtype=float).reshape(-1)
        if len(z) < 3 or len(z) != len(e) or np.any(z <= 0):
            raise StereoError(f"need >= 3 positive depths with one error each, got {len(z)} / {len(e)}")
        grid = np.arange(0.0, 4.0001, 0.01) if b_grid is None else np.asarray(b_grid, dtype=float)
        best = (np.inf, 0.0, 1.0)
        for b in grid:
            zb = np.power(z, b)
            a = float(zb @ e / (zb @ zb))
            sse = float(np.sum((e - a * zb) ** 2))
            if sse < best[0] - 1e-18:
                best = (sse, a, float(b))
        return cls(a=best[1], b=best[2])

    @classmethod
    def from_mapping(cls, d: Mapping[str, object]) -> RangeCorrection:
        """From the `model` mapping of config/stereo_range_correction.yaml ({a, b}, z and error in m)."""
        try:
            return cls(a=float(d["a"]), b=float(d["b"]))  # type: ignore[arg-type]
        except (KeyError, TypeError, ValueError) as exc:
            raise StereoError(f"range correction needs numeric keys a and b, got {dict(d)!r}") from exc

    @classmethod
    def from_file(cls, path: str | Path) -> RangeCorrection:
        """From the `model` mapping of a range-correction YAML file; StereoError naming the file if unusable."""
        try:
            data = yaml.safe_load(Path(path).read_text())
            return cls.from_mapping(data["model"])
        except (OSError, yaml.YAMLError, KeyError, TypeError, StereoError) as exc:
            raise StereoError(f"cannot load the range correction {path}: {exc}") from exc
