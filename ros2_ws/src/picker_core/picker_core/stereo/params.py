"""Stereo matching and ranging parameters (one definition each, with ROS metadata) and the stereo errors.

Units: pixels, OpenCV hue units (0..180), metres. The stereo_ripeness node declares StereoMatchParams as
its parameters under the same names (picker_perception.stereo_ripeness_node).
"""

from __future__ import annotations

from dataclasses import dataclass, field

from picker_core.params import ParameterError, param


class StereoError(ValueError):
    """Inconsistent stereo input (image sizes, parameters, calibration)."""


class StereoParamError(StereoError, ParameterError):
    """An invalid stereo parameter; the message names it (a node exits cleanly on ParameterError)."""


@dataclass(frozen=True)
class StereoMatchParams:
    """Left<->right blob association limits and the ranging gates."""

    epipolar_tol_px: float = field(default=3.0, metadata=param(
        "|v_l - v_r| tolerance (px)", range=(0.1, 50.0)))
    epipolar_tol_frac: float = field(default=0.15, metadata=param(
        "... widened to this fraction of the blob radius (occluded fits)", range=(0.0, 1.0)))
    min_disparity_px: float = field(default=2.0, metadata=param("least disparity (px)", range=(0.01, 1000.0)))
    max_disparity_px: float = field(default=800.0, metadata=param(
        "largest disparity (px)", range=(1.0, 5000.0)))
    max_radius_ratio: float = field(default=1.5, metadata=param(
        "largest left/right blob radius ratio", range=(1.0, 5.0)))
    max_hue_diff: float = field(default=12.0, metadata=param(
        "largest left/right mean hue difference (OpenCV units)", range=(0.5, 90.0)))
    min_visibility: float = field(default=0.15, metadata=param(
        "least visible fraction of a blob's fitted outline", range=(0.0, 1.0), dynamic=True))
    min_arc_coverage: float = field(default=0.25, metadata=param(
        "cone fits on less of the outline fall back to ellipse centres", range=(0.0, 1.0)))
    # Ranged "fruit" outside this diameter range are clusters or fragments, not one fruit: dropped.
    min_diameter_m: float = field(default=0.03, metadata=param(
        "smaller ranged fruit are fragments: dropped (m)", range=(0.005, 0.5), dynamic=True))
    max_diameter_m: float = field(default=0.15, metadata=param(
        "larger ranged fruit are clusters: dropped (m)", range=(0.01, 1.0), dynamic=True))
    # Depth error grows as z^2 / (f B) per pixel of disparity error: far fruit range too coarsely to be used.
    max_depth_m: float = field(default=100.0, metadata=param(
        "fruit ranged farther than this along the optical axis are not published (m)", range=(0.1, 1000.0),
        dynamic=True))
    # A partial outline at the border ranges badly; another stop sees the fruit whole.
    drop_border_fruit: bool = field(default=True, metadata=param(
        "drop fruit cut by an image border in either view"))
    border_min_visibility: float = field(default=0.9, metadata=param(
        "a fruit at the border showing less of its outline is cut", range=(0.0, 1.0)))
    # A fruit split from a cluster blob (segmentation cluster splitting) is not matched with an unsplit blob
    # whose fitted ellipse is this elongated: that is the same cluster left whole in the other view.
    cluster_max_axis_ratio: float = field(default=1.3, metadata=param(
        "a split fruit never pairs with an unsplit blob more elongated than this (major / minor)",
        range=(1.0, 5.0)))
    # Occlusion-robust disparity: each view's cone is placed on the other view's kept edge points by a 1-D
    # disparity search (trimmed-mean cost); fruit whose two alignments disagree by more than align_tol_px
    # are dropped (view-dependent occlusion biased one of the fits).
    align_tol_px: float = field(default=1.0, metadata=param(
        "largest disagreement of the two outline alignments (px; <= 0 disables the alignment)",
        range=(-1.0, 50.0)))
    align_search_px: float = field(default=8.0, metadata=param(
        "half-width of the alignment search around the independent-fit disparity (px)", range=(0.5, 100.0)))
    align_step_px: float = field(default=0.5, metadata=param("alignment search step (px)", range=(0.01, 10.0)))
    align_keep_frac: float = field(default=0.6, metadata=param(
        "fraction of edge points (smallest residuals) in the search cost", range=(0.01, 1.0)))
    align_inlier_px: float = field(default=1.0, metadata=param(
        "least inlier band of the sub-pixel least-squares refinement (px)", range=(0.01, 20.0)))
    align_iterations: int = field(default=4, metadata=param("most refinement steps", range=(0, 50)))
    align_band_mads: float = field(default=3.0, metadata=param(
        "refinement inliers: |residual| within this many robust sigmas", range=(0.1, 20.0)))
    # On the survey views the aligned ellipse-centre disparity is the closer one (scripts/bench.sh perception:
    # its error is about half the cone's, whose outline carries what only one view shows); near fruit, whose
    # views differ in shape by perspective, keep the exact cone within align_perspective_px2 x r^2.
    align_keep_cone_px: float = field(default=0.0, metadata=param(
        "the cone (sphere) disparity is kept when within this of the aligned one (px; 0: only within the "
        "perspective allowance)", range=(0.0, 20.0)))
    align_perspective_px2: float = field(default=2.5e-4, metadata=param(
        "both alignment limits are at least this times the radius^2 (1/px)", range=(0.0, 0.1)))
    consensus_iterations: int = field(default=1, metadata=param(
        "rounds of keeping only the outline points the other view confirms (0 = off)", range=(0, 10)))
    consensus_band_px: float = field(default=1.5, metadata=param(
        "... within this of the other view's outline (px)", range=(0.1, 20.0)))
    consensus_min_kept: float = field(default=0.5, metadata=param(
        "... unless a view would keep less than this fraction of its points", range=(0.0, 1.0)))
    min_shared_flank: float = field(default=0.3, metadata=param(
        "least coverage of one outline flank (left or right) seen in both views", range=(0.0, 1.0)))
    min_edge_points: int = field(default=12, metadata=param(
        "fewer kept outline points in either view: not ranged", range=(3, 10000)))

    def __post_init__(self) -> None:
        if not 0 < self.min_disparity_px < self.max_disparity_px:
            raise StereoParamError(f"parameter 'min_disparity_px': need 0 < min_disparity_px < max_disparity_px, "
                                   f"got {self.min_disparity_px}, {self.max_disparity_px}")
        if self.max_radius_ratio < 1.0:
            raise StereoParamError(f"parameter 'max_radius_ratio': must be >= 1, got {self.max_radius_ratio}")
        for name in ("epipolar_tol_px", "max_hue_diff"):
            if getattr(self, name) <= 0:
                raise StereoParamError(f"parameter '{name}': must be > 0, got {getattr(self, name)}")
        if not 0 < self.min_diameter_m < self.max_diameter_m:
            raise StereoParamError(f"parameter 'min_diameter_m': need 0 < min_diameter_m < max_diameter_m, "
                                   f"got {self.min_diameter_m}, {self.max_diameter_m}")
