"""Fruit bookkeeping across surveys and sources (stereo, fixed): one track per physical fruit.

Observations arrive in map coordinates (m). Within one survey frame (one FruitArray) the association is
one-to-one (two detections of one frame are two fruits); each detection joins the nearest track inside
an ellipsoidal gate `gate_m` (map x, y, z half-axes; x is the aisle / camera depth direction, where the
ranging error is largest) or starts a new track. Positions are fused with inverse-variance weights
(sigma grows with range squared, as stereo depth error does), so close views dominate far ones.
An observation that carries its camera's position (`origin`: a fixed camera whose depth comes from a size
prior, Mehta & Burks' cone) has its error along the viewing ray: it is gated and fused with a covariance
that is long along the ray and narrow across it (information-form fusion), so a view ranged 10-30 cm off
joins the fruit's track instead of starting a duplicate, and a view's bearing keeps its full weight.
Stage is a confidence-weighted vote; a track is sent to the arm only when the RIPE vote is a strict
majority (unripe and turning fruit are never sent). A track is attempted at most `max_attempts` times.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass, field
from enum import Enum

import numpy as np
from numpy.typing import NDArray

from picker_core.params import param
from picker_core.planning.errors import PlanningConfigError, PlanningError

UNRIPE, TURNING, RIPE = 0, 1, 2  # picker_interfaces/Fruit stages
STAGE_NAMES = {UNRIPE: "unripe", TURNING: "turning", RIPE: "ripe"}
MIN_RANGE_FOR_SIGMA_M = 0.3
# Only tracks with a view from these sources are merged as duplicates: the fixed camera's size-prior depth is
# off by 2-3 cm in a canopy, enough for two real neighbours to look like one fruit.
MERGE_SOURCES = frozenset({"stereo"})


class TrackStatus(Enum):
    PENDING = "pending"  # seen, not yet attempted to the limit
    PICKED = "picked"
    FAILED = "failed"  # attempts exhausted or a non-retryable failure
    SKIPPED = "skipped"  # left behind (passed, beyond the aisle end, unreachable), with a reason
    MERGED = "merged"  # a duplicate of `merged_into` (two tracks of one fruit met within the gate)


@dataclass(frozen=True)
class FusionConfig:
    """How detections become tracks; every field is a chassis_planner parameter of the same name."""

    gate_m: tuple[float, float, float] = field(default=(0.05, 0.035, 0.035), metadata=param(
        "association gate half-axes in map x, y, z (m)"))
    # Along x (the global cameras' depth direction in an aisle) the gate widens for far observations to
    # depth_gate_per_m2 * range^2 (stereo depth error grows with range^2): 4.8 cm at 2.2 m, 9 cm at 3 m.
    depth_gate_per_m2: float = field(default=0.01, metadata=param(
        "the x gate widens to this * range^2 for views from far (m per m^2; 0 = fixed gate)", range=(0.0, 0.1)))
    # Touching fruit are one diameter apart; a far view ranged a few cm off would make a second track of a
    # fruit also seen up close.
    duplicate_fraction: float = field(default=0.75, metadata=param(
        "tracks closer than this fraction of their diameter are one fruit (0 = never merge)", range=(0.0, 0.99)))
    # The far rule counts distance along the robot's x (the 3-D range would count a high fruit's height as
    # distance), for any source: a single far detection can be a phantom (a mismatched stereo pair in a dense
    # canopy; a fixed-camera fruit ranged too far from a partly hidden outline), while a real fruit hidden
    # from every nearer view is lost if never tried.
    far_range_m: float = field(default=2.2, metadata=param(
        "a track seen only from farther ahead of the arm base than this (m) needs far_min_observations views",
        range=(0.3, 10.0)))
    far_min_observations: int = field(default=1, metadata=param(
        "views needed by a track seen only from beyond far_range_m", range=(1, 10)))
    far_max_attempts: int = field(default=1, metadata=param(
        "attempts allowed on a track seen only from beyond far_range_m", range=(1, 10)))
    stereo_sigma_1m: float = field(default=0.01, metadata=param(
        "stereo position sigma at 1 m (m), grows with range^2", range=(1e-4, 1.0)))
    fixed_sigma_1m: float = field(default=0.02, metadata=param(
        "fixed-camera position sigma at 1 m (m), grows with range^2", range=(1e-4, 1.0)))
    # Observations with an origin: sigma across the viewing ray = bearing_sigma_rad * range (along it the
    # source's sigma at 1 m * range^2); the gate along the ray is ray_gate_sigmas such sigmas (at least
    # gate_m[0]), across it gate_m[1]. 0.005 rad is 1.1 cm at 2.3 m.
    bearing_sigma_rad: float = field(default=0.005, metadata=param(
        "with fixed_ray_fusion, the fixed camera's error across its viewing ray (rad)", range=(1e-4, 0.2)))
    ray_gate_sigmas: float = field(default=3.0, metadata=param(
        "with fixed_ray_fusion, the association gate along the viewing ray in depth sigmas", range=(0.5, 10.0)))
    min_confidence: float = field(default=0.05, metadata=param("ignore detections below", range=(0.0, 1.0),
                                                               dynamic=True))
    max_attempts: int = field(default=2, metadata=param("Pick attempts per fruit", range=(1, 10), dynamic=True))
    min_observations: int = field(default=1, metadata=param("observations before a fruit is sent",
                                                            range=(1, 20), dynamic=True))

    def __post_init__(self) -> None:
        if len(self.gate_m) != 3 or not all(math.isfinite(g) and g > 0 for g in self.gate_m):
            raise PlanningConfigError(f"gate_m must be 3 positive numbers, got {self.gate_m}")
        if not (math.isfinite(self.depth_gate_per_m2) and self.depth_gate_per_m2 >= 0):
            raise PlanningConfigError(f"depth_gate_per_m2 must be >= 0, got {self.depth_gate_per_m2}")
        if not (0.0 <= self.duplicate_fraction < 1.0):
            raise PlanningConfigError(f"duplicate_fraction must be in [0, 1), got {self.duplicate_fraction}")
        if (not (math.isfinite(self.far_range_m) and self.far_range_m > 0) or self.far_min_observations < 1
                or self.far_max_attempts < 1):
            raise PlanningConfigError(
                f"far_range_m must be > 0, far_min_observations and far_max_attempts >= 1, got "
                f"{self.far_range_m}, {self.far_min_observations}, {self.far_max_attempts}")
        if not (math.isfinite(self.bearing_sigma_rad) and self.bearing_sigma_rad > 0
                and math.isfinite(self.ray_gate_sigmas) and self.ray_gate_sigmas > 0):
            raise PlanningConfigError(f"bearing_sigma_rad and ray_gate_sigmas must be > 0, got "
                                      f"{self.bearing_sigma_rad}, {self.ray_gate_sigmas}")
        for name in ("stereo_sigma_1m", "fixed_sigma_1m"):
            s = getattr(self, name)
            if not (math.isfinite(s) and s > 0):
                raise PlanningConfigError(f"{name} must be > 0, got {s}")
        if self.max_attempts < 1:
            raise PlanningConfigError(f"max_attempts must be >= 1, got {self.max_attempts}")
        if self.min_observations < 1:
            raise PlanningConfigError(f"min_observations must be >= 1, got {self.min_observations}")
        if not 0.0 <= self.min_confidence <= 1.0:
            raise PlanningConfigError(f"min_confidence must be in [0, 1], got {self.min_confidence}")

    def sigma(self, source: str, range_m: float) -> float:
        table = {"stereo": self.stereo_sigma_1m, "fixed": self.fixed_sigma_1m}
        if source not in table:
            raise PlanningError(f"unknown fruit source {source!r} (known: {sorted(table)})")
        return table[source] * max(range_m, MIN_RANGE_FOR_SIGMA_M) ** 2


@dataclass(frozen=True)
class Observation:
    position: tuple[float, float, float]  # map (m)
    stage: int
    ripeness: float
    confidence: float
    diameter: float
    source: str
    range_m: float  # distance from the robot when seen (m): weights the fusion
    ahead_m: float = math.nan  # distance ahead of the arm base when seen (m; NaN: use range_m): far rule
    # Map position of the camera (m) for a source whose depth error lies along the viewing ray (size-prior
    # depth); None: an isotropic error (stereo).
    origin: tuple[float, float, float] | None = None


def _ahead(o: Observation) -> float:
    return o.ahead_m if math.isfinite(o.ahead_m) else o.range_m


def _unit_ray(o: Observation) -> NDArray[np.float64]:
    """Unit vector from the observation's camera origin to its position (map)."""
    assert o.origin is not None
    ray = np.asarray(o.position, dtype=float) - np.asarray(o.origin, dtype=float)
    n = float(np.linalg.norm(ray))
    if not (math.isfinite(n) and n > 1e-6):
        raise PlanningError(f"observation at {o.position} lies on its camera origin {o.origin}")
    return ray / n


@dataclass
class Track:
    id: str
    position: NDArray[np.float64]
    weight: float
    n_obs: int
    stage_votes: dict[int, float]
    ripeness: float
    diameter: float
    confidence: float
    sources: set[str]
    first_seen_s: float
    last_seen_s: float
    min_range_m: float = math.inf  # the closest view so far (m): how far its position can be off
    min_ahead_m: float = math.inf  # the nearest view so far, ahead of the arm base (m): the far rule
    # Information matrix of the fused position (1/m^2, confidence-weighted); None = weight * identity.
    info: NDArray[np.float64] | None = None
    merged_into: str | None = None
    status: TrackStatus = TrackStatus.PENDING
    attempts: int = 0
    reasons: list[str] = field(default_factory=list)

    @property
    def stage(self) -> int:
        """Confidence-weighted majority; RIPE only with a strict majority of the vote."""
        total = sum(self.stage_votes.values())
        ripe = self.stage_votes.get(RIPE, 0.0)
        if total > 0 and ripe > 0.5 * total:
            return RIPE
        return max((UNRIPE, TURNING), key=lambda s: self.stage_votes.get(s, 0.0))

    @property
    def last_reason(self) -> str:
        return self.reasons[-1] if self.reasons else ""


@dataclass(frozen=True)
class IngestReport:
    created: tuple[str, ...]
    updated: tuple[str, ...]
    ignored: int  # low confidence, bad values


class FruitMap:
    """All tracks of a run; ids are 'fruit_0001', ... in creation order (deterministic)."""

    def __init__(self, config: FusionConfig | None = None) -> None:
        self.config = config if config is not None else FusionConfig()
        self._tracks: dict[str, Track] = {}
        self._next = 1
        self.revision = 0  # bumped on every change of a track: publish the snapshot only when it moved

    def __len__(self) -> int:
        return len(self._tracks)

    def __contains__(self, track_id: object) -> bool:
        return track_id in self._tracks

    def __getitem__(self, track_id: str) -> Track:
        try:
            return self._tracks[track_id]
        except KeyError:
            raise PlanningError(f"unknown fruit track {track_id!r}") from None

    def tracks(self) -> list[Track]:
        return list(self._tracks.values())

    def _valid(self, o: Observation) -> bool:
        vals = (*o.position, o.ripeness, o.confidence, o.range_m, *(o.origin or ()))
        if not (all(math.isfinite(v) for v in vals) and self.config.min_confidence <= o.confidence <= 1.0):
            return False
        if o.stage not in STAGE_NAMES or not (math.isnan(o.diameter) or 0.0 < o.diameter < 1.0):
            return False  # a stage no camera gives, a size no fruit has
        return o.origin is None or math.dist(o.position, o.origin) > 1e-6

    def ingest(self, t_s: float, frame: Sequence[Observation]) -> IngestReport:
        """One frame of detections (one FruitArray, already in map)."""
        obs = [o for o in frame if self._valid(o)]
        ignored = len(frame) - len(obs)
        gate = np.asarray(self.config.gate_m)
        ids = [i for i, tr in self._tracks.items() if tr.status != TrackStatus.MERGED]
        created: list[str] = []
        updated: list[str] = []
        pairs: list[tuple[float, int, int]] = []
        if ids and obs:
            tp = np.stack([self._tracks[i].position for i in ids])
            op = np.asarray([o.position for o in obs])
            # The x gate of a pair follows the less certain of the two: the observation's range, or the
            # closest view the track has had.
            r_obs = np.asarray([o.range_m for o in obs])
            r_trk = np.asarray([self._tracks[i].min_range_m for i in ids])
            r = np.maximum(r_obs[:, None], r_trk[None, :])
            gx = np.maximum(gate[0], self.config.depth_gate_per_m2 * r**2)
            diff = op[:, None, :] - tp[None, :, :]
            d = np.sqrt((diff[:, :, 0] / gx) ** 2 + ((diff[:, :, 1:] / gate[1:]) ** 2).sum(axis=2))
            shaped = [k for k, i in enumerate(ids) if self._tracks[i].info is not None]
            if shaped or any(o.origin is not None for o in obs):
                cov = np.stack([np.linalg.inv(_info(self._tracks[i])) for i in ids])
                # A track placed by ray views has its error along its longest axis (once per frame).
                lam, vec = np.linalg.eigh(cov[shaped]) if shaped else (None, None)
                for a, o in enumerate(obs):
                    if o.origin is not None:
                        d[a] = self._ray_distance(o, diff[a], gx[a], cov)
                    elif lam is not None and vec is not None:
                        sigma = np.maximum(np.sqrt(np.maximum(lam[:, -1], 0.0)), self.config.sigma(o.source, o.range_m))
                        d[a, shaped] = np.minimum(d[a, shaped], self._axis_distance(
                            diff[a, shaped], vec[:, :, -1], sigma, gx[a, shaped]))
            oi, ti = np.nonzero(d <= 1.0)
            pairs = sorted((float(d[a, b]), int(a), int(b)) for a, b in zip(oi, ti))
        used_o: set[int] = set()
        used_t: set[int] = set()
        for _, a, b in pairs:  # greedy nearest-first, one-to-one within the frame
            if a in used_o or b in used_t:
                continue
            used_o.add(a)
            used_t.add(b)
            self._update(self._tracks[ids[b]], obs[a], t_s)
            updated.append(ids[b])
        for a, o in enumerate(obs):
            if a not in used_o:
                created.append(self._create(o, t_s))
        self._merge_duplicates()
        if created or updated:
            self.revision += 1
        return IngestReport(tuple(created), tuple(updated), ignored)

    def _ray_distance(self, o: Observation, diff: NDArray[np.float64], gx: NDArray[np.float64],
                      track_cov: NDArray[np.float64]) -> NDArray[np.float64]:
        """Normalised gate distance (<= 1: inside) of tracks at `diff` (obs - track, N x 3; position
        covariances `track_cov`, N x 3 x 3) from an observation with a camera origin: along its viewing ray
        the gate is ray_gate_sigmas sigmas of the less certain of the two along that ray (at least the x gate
        `gx`), across it gate_m[1] (the bearing is good to a few mm)."""
        u = np.broadcast_to(_unit_ray(o), diff.shape)
        sigma_track = np.sqrt(np.maximum(np.einsum("nj,nij,ni->n", u, track_cov, u), 0.0))
        return self._axis_distance(diff, u, np.maximum(sigma_track, self.config.sigma(o.source, o.range_m)), gx)

    def _axis_distance(self, diff: NDArray[np.float64], u: NDArray[np.float64], sigma: NDArray[np.float64],
                       gx: NDArray[np.float64]) -> NDArray[np.float64]:
        """Gate distance with half-axes max(gx, ray_gate_sigmas * sigma) along the unit vectors `u` (N x 3)
        and gate_m[1] across them."""
        along = np.einsum("nj,nj->n", diff, u)
        across = np.linalg.norm(diff - along[:, None] * u, axis=1)
        g_along = np.maximum(gx, self.config.ray_gate_sigmas * sigma)
        return np.asarray(np.sqrt((along / g_along) ** 2 + (across / self.config.gate_m[1]) ** 2), dtype=np.float64)

    def _merge_duplicates(self) -> None:
        """Two tracks closer than duplicate_fraction of their mean diameter are one fruit (touching fruit are
        a diameter apart): a far view ranged a few cm off made a second track of a fruit also seen up close.
        A pending duplicate of a picked/failed/skipped track is absorbed by it; of two pending ones the
        lighter is folded into the heavier."""
        frac = self.config.duplicate_fraction
        if frac <= 0:
            return
        for _ in range(len(self._tracks)):  # each pass merges one pair at most
            live = [tr for tr in self._tracks.values() if tr.status != TrackStatus.MERGED]
            if len(live) < 2:
                return
            p = np.stack([tr.position for tr in live])
            dia = np.asarray([tr.diameter for tr in live], dtype=float)
            ok = np.isfinite(dia) & (dia > 0) & np.array([bool(tr.sources & MERGE_SOURCES)
                                                          for tr in live])
            dia = np.where(ok, dia, 0.0)  # unknown size or no such source: never a duplicate
            with np.errstate(divide="ignore", invalid="ignore"):
                d = np.linalg.norm(p[:, None, :] - p[None, :, :], axis=2) / (
                    frac * 0.5 * (dia[:, None] + dia[None, :]))
            d[~np.isfinite(d)] = np.inf
            np.fill_diagonal(d, np.inf)
            pending = np.array([tr.status == TrackStatus.PENDING for tr in live])
            d[~pending[:, None] & ~pending[None, :]] = np.inf  # two settled tracks stay as they are
            a, b = np.unravel_index(int(np.argmin(d)), d.shape)
            if d[a, b] > 1.0:
                return
            ta, tb = live[a], live[b]
            if pending[a] and (not pending[b] or tb.weight > ta.weight):
                ta, tb = tb, ta  # ta: the keeper (the settled one, else the heavier)
            self._fold(ta, tb)

    def _fold(self, keep: Track, dup: Track) -> None:
        if keep.status == TrackStatus.PENDING:
            total = keep.weight + dup.weight
            keep.position, keep.info = _fuse(keep.position, _info(keep), dup.position, _info(dup))
            keep.ripeness = (keep.weight * keep.ripeness + dup.weight * dup.ripeness) / total
            keep.diameter = (keep.weight * keep.diameter + dup.weight * dup.diameter) / total
            keep.weight = total
            keep.n_obs += dup.n_obs
            for stage, v in dup.stage_votes.items():
                keep.stage_votes[stage] = keep.stage_votes.get(stage, 0.0) + v
            keep.confidence = max(keep.confidence, dup.confidence)
            keep.sources |= dup.sources
            keep.first_seen_s = min(keep.first_seen_s, dup.first_seen_s)
            keep.last_seen_s = max(keep.last_seen_s, dup.last_seen_s)
            keep.min_range_m = min(keep.min_range_m, dup.min_range_m)
            keep.min_ahead_m = min(keep.min_ahead_m, dup.min_ahead_m)
            keep.attempts = max(keep.attempts, dup.attempts)
        dup.status, dup.merged_into = TrackStatus.MERGED, keep.id
        dup.reasons.append(f"duplicate of {keep.id}")

    def _weight(self, o: Observation) -> float:
        """Scalar weight: confidence / variance (along the ray, for an observation with an origin)."""
        return o.confidence / self.config.sigma(o.source, o.range_m) ** 2

    def _obs_info(self, o: Observation) -> NDArray[np.float64] | None:
        """Information matrix of an observation with an origin (None: isotropic, weight * identity)."""
        if o.origin is None:
            return None
        u = _unit_ray(o)
        uu = np.outer(u, u)
        s_across = self.config.bearing_sigma_rad * max(o.range_m, MIN_RANGE_FOR_SIGMA_M)
        return o.confidence * (uu / self.config.sigma(o.source, o.range_m) ** 2 + (np.eye(3) - uu) / s_across**2)

    def _create(self, o: Observation, t_s: float) -> str:
        tid = f"fruit_{self._next:04d}"
        self._next += 1
        self._tracks[tid] = Track(
            id=tid, position=np.asarray(o.position, dtype=float), weight=self._weight(o), n_obs=1,
            stage_votes={int(o.stage): o.confidence}, ripeness=o.ripeness, diameter=o.diameter,
            confidence=o.confidence, sources={o.source}, first_seen_s=t_s, last_seen_s=t_s,
            min_range_m=o.range_m, min_ahead_m=_ahead(o), info=self._obs_info(o),
        )
        return tid

    def _update(self, tr: Track, o: Observation, t_s: float) -> None:
        w = self._weight(o)
        total = tr.weight + w
        w_info = self._obs_info(o)
        if tr.info is None and w_info is None:
            tr.position = (tr.weight * tr.position + w * np.asarray(o.position, dtype=float)) / total
        else:
            tr.position, tr.info = _fuse(tr.position, _info(tr), np.asarray(o.position, dtype=float),
                                         w_info if w_info is not None else w * np.eye(3))
        tr.ripeness = (tr.weight * tr.ripeness + w * o.ripeness) / total
        tr.diameter = (tr.weight * tr.diameter + w * o.diameter) / total
        tr.weight = total
        tr.n_obs += 1
        tr.stage_votes[int(o.stage)] = tr.stage_votes.get(int(o.stage), 0.0) + o.confidence
        tr.confidence = max(tr.confidence, o.confidence)
        tr.sources.add(o.source)
        tr.last_seen_s = t_s
        tr.min_range_m = min(tr.min_range_m, o.range_m)
        tr.min_ahead_m = min(tr.min_ahead_m, _ahead(o))

    # ------------------------------------------------------------------ life cycle
    def _limits(self, tr: Track) -> tuple[bool, int, int]:
        """(seen only from far, views needed, attempts allowed) for `tr`."""
        c = self.config
        far = tr.min_ahead_m > c.far_range_m
        if far:
            return True, max(c.min_observations, c.far_min_observations), min(c.max_attempts, c.far_max_attempts)
        return False, c.min_observations, c.max_attempts

    def pickable(self, tr: Track) -> bool:
        """Pending, ripe by vote, with the views it needs and an attempt left: nothing blocks it."""
        return not self.blocker(tr)

    def record_attempt(self, track_id: str, success: bool, reason: str,
                       retryable: bool = True) -> TrackStatus:
        """After a Pick result: PICKED, PENDING (retry allowed), or FAILED with the reason."""
        tr = self[track_id]
        for _ in range(len(self._tracks)):  # a track merged since the goal was sent: its keeper's attempt
            if tr.merged_into is None:
                break
            tr = self[tr.merged_into]
        if tr.status != TrackStatus.PENDING:
            raise PlanningError(f"{track_id} is {tr.status.value}, not pending: cannot record an attempt")
        tr.attempts += 1
        tr.reasons.append(reason)
        self.revision += 1
        if success:
            tr.status = TrackStatus.PICKED
        elif not retryable or tr.attempts >= self._limits(tr)[2]:
            tr.status = TrackStatus.FAILED
        return tr.status

    def skip(self, track_id: str, reason: str) -> None:
        tr = self[track_id]
        if tr.status == TrackStatus.PENDING:
            tr.status = TrackStatus.SKIPPED
            tr.reasons.append(reason)
            self.revision += 1

    def blocker(self, tr: Track) -> str:
        """Why `tr` is not sent to the arm ('' when it is pickable): its status and last reason, the stage
        vote, or the views it still lacks."""
        if tr.status != TrackStatus.PENDING:
            return f"{tr.status.value}: {tr.last_reason}" if tr.last_reason else tr.status.value
        if tr.stage != RIPE:
            total = sum(tr.stage_votes.values())
            share = tr.stage_votes.get(RIPE, 0.0) / total if total > 0 else 0.0
            return f"stage {STAGE_NAMES[tr.stage]} (ripe vote {share:.2f})"
        far, need, attempts = self._limits(tr)
        if tr.attempts >= attempts:
            return f"{tr.attempts} attempts"
        if tr.n_obs < need:
            where = f", seen only from {tr.min_ahead_m:.2f} m ahead" if far else ""
            return f"{tr.n_obs} of {need} views{where}"
        return ""

    def snapshot(self) -> list[dict[str, object]]:
        """Every track as plain data (map position in m), for planner/tracks and the bag's evaluation."""
        out: list[dict[str, object]] = []
        for tr in self._tracks.values():
            out.append({
                "id": tr.id, "xyz": [round(float(v), 4) for v in tr.position], "stage": tr.stage,
                "diameter": round(float(tr.diameter), 4) if math.isfinite(tr.diameter) else None,
                "n_obs": tr.n_obs, "sources": sorted(tr.sources),
                "min_ahead_m": round(tr.min_ahead_m, 3) if math.isfinite(tr.min_ahead_m) else None,
                "status": tr.status.value, "attempts": tr.attempts, "merged_into": tr.merged_into,
                "pickable": self.pickable(tr), "why_not": self.blocker(tr), "reasons": list(tr.reasons),
            })
        return out

    def counts(self) -> dict[str, int]:
        out = {s.value: 0 for s in TrackStatus}
        for tr in self._tracks.values():
            out[tr.status.value] += 1
        live = [tr for tr in self._tracks.values() if tr.status != TrackStatus.MERGED]
        out["ripe_seen"] = sum(1 for tr in live if tr.stage == RIPE)
        out["unripe_seen"] = sum(1 for tr in live if tr.stage != RIPE)
        out["tracks"] = len(live)
        return out


def _info(tr: Track) -> NDArray[np.float64]:
    return tr.info if tr.info is not None else tr.weight * np.eye(3)


def _fuse(p_a: NDArray[np.float64], info_a: NDArray[np.float64], p_b: NDArray[np.float64],
          info_b: NDArray[np.float64]) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """Information-form fusion of two position estimates: (fused position, summed information)."""
    info = info_a + info_b
    return np.asarray(np.linalg.solve(info, info_a @ p_a + info_b @ p_b), dtype=np.float64), info
