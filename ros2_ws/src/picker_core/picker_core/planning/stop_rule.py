"""Shi et al. 2020 stop-point rule, pick order and lift height, in the arm base frame (eq. 7).

Arm base frame of the current stop: x forward along the aisle (travel direction), y left, z up; metres.
The pick box (eq. 7) is x in [-0.20, 0.20], |y| in [0.30, 0.50] (y < 0 is the robot's right side),
z in [0.15, 0.45] above the arm base; the lift moves the box to the fruit's height.

Rule (Shi §2, Fig. 6): A = ripe fruit on the right with the smallest x, D = the same on the left;
start = min(x_A, x_D); next stop at start - x_min (= start + 0.20), window [start, start + (x_max - x_min)]
(= start + 0.40); B, C = the ripe fruit with the largest x inside the window on the right / left.
Pick order: right A..B, then left D..C; or the shortest joint-space tour (`optimised_order`).
Window edges are inclusive (with `edge_tol_m` for round-off): a fruit exactly on an edge is picked here.
"""

from __future__ import annotations

import itertools
import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from picker_core.planning.errors import PlanningConfigError, PlanningError

EDGE_TOL_M = 1e-6
EXACT_TOUR_MAX = 9  # Held-Karp up to this many fruit (9 -> 2^9*81 ~ 41k steps), else greedy + 2-opt
TWO_OPT_MAX_PASSES = 50

JointMap = Callable[[NDArray[np.float64]], "NDArray[np.float64] | None"]


@dataclass(frozen=True)
class PickBox:
    """Shi eq. 7 (m, arm base frame), mirrored in y for the right side."""

    x_min: float = -0.20
    x_max: float = 0.20
    y_min: float = 0.30  # |y| lower bound
    y_max: float = 0.50
    z_min: float = 0.15
    z_max: float = 0.45

    def __post_init__(self) -> None:
        vals = (self.x_min, self.x_max, self.y_min, self.y_max, self.z_min, self.z_max)
        if not all(math.isfinite(v) for v in vals):
            raise PlanningConfigError(f"pick box bounds must be finite, got {vals}")
        if not (self.x_min < 0.0 < self.x_max and 0.0 <= self.y_min < self.y_max and self.z_min < self.z_max):
            raise PlanningConfigError(
                f"pick box needs x_min < 0 < x_max, 0 <= y_min < y_max, z_min < z_max; got {vals}"
            )

    @property
    def length(self) -> float:
        return self.x_max - self.x_min

    def lateral_ok(self, y: float, tol: float = EDGE_TOL_M) -> bool:
        return self.y_min - tol <= abs(y) <= self.y_max + tol


@dataclass(frozen=True)
class Candidate:
    """A ripe fruit that may be picked; x, y in the arm base frame of the *current* stop (m)."""

    id: str
    x: float
    y: float
    z: float  # height; only used by the joint map / lift choice, not by the stop rule

    @property
    def right(self) -> bool:
        return self.y < 0.0


@dataclass(frozen=True)
class StopPlan:
    """Next stop and the fruit to pick there. x values in the current arm base frame (m)."""

    stop_x: float
    window: tuple[float, float]
    right: tuple[str, ...]  # A..B by increasing x
    left: tuple[str, ...]  # D..C by increasing x

    @property
    def a(self) -> str | None:
        return self.right[0] if self.right else None

    @property
    def b(self) -> str | None:
        return self.right[-1] if self.right else None

    @property
    def d(self) -> str | None:
        return self.left[0] if self.left else None

    @property
    def c(self) -> str | None:
        return self.left[-1] if self.left else None

    @property
    def shi_order(self) -> tuple[str, ...]:
        """Right side A..B, then left side D..C (Shi §2)."""
        return self.right + self.left


def _check(cands: Sequence[Candidate]) -> None:
    seen: set[str] = set()
    for c in cands:
        if not (math.isfinite(c.x) and math.isfinite(c.y) and math.isfinite(c.z)):
            raise PlanningError(f"candidate {c.id!r} has a non-finite position ({c.x}, {c.y}, {c.z})")
        if c.id in seen:
            raise PlanningError(f"candidate id {c.id!r} appears twice")
        seen.add(c.id)


def window_at(cands: Sequence[Candidate], stop_x: float, box: PickBox,
              edge_tol_m: float = EDGE_TOL_M) -> StopPlan:
    """The fruit inside the pick box when the arm base stands at `stop_x` (e.g. a stop clamped to the
    aisle end). Only x is tested: lateral/height reachability is the caller's filter."""
    _check(cands)
    lo, hi = stop_x + box.x_min, stop_x + box.x_max
    inside = sorted((c for c in cands if lo - edge_tol_m <= c.x <= hi + edge_tol_m),
                    key=lambda c: (c.x, c.id))
    return StopPlan(
        stop_x=stop_x,
        window=(lo, hi),
        right=tuple(c.id for c in inside if c.right),
        left=tuple(c.id for c in inside if not c.right),
    )


def plan_next_stop(cands: Sequence[Candidate], box: PickBox = PickBox(),
                   edge_tol_m: float = EDGE_TOL_M) -> StopPlan | None:
    """Shi's rule on the ripe, reachable candidates; None when there is none."""
    _check(cands)
    if not cands:
        return None
    right = [c.x for c in cands if c.right]
    left = [c.x for c in cands if not c.right]
    x_a = min(right) if right else math.inf
    x_d = min(left) if left else math.inf
    start = min(x_a, x_d)
    return window_at(cands, start - box.x_min, box, edge_tol_m)


# ---------------------------------------------------------------------------------------- lift height
def lift_interval(height_above_arm_base_at_zero_lift: float, box: PickBox,
                  lift_range: tuple[float, float]) -> tuple[float, float] | None:
    """Lift positions (m) that put the fruit between z_min and z_max above the arm base, or None.

    With h0 = fruit z - arm base z at lift 0: z_min <= h0 - lift <= z_max."""
    h0 = height_above_arm_base_at_zero_lift
    if not math.isfinite(h0):
        raise PlanningError(f"fruit height must be finite, got {h0}")
    lo = max(lift_range[0], h0 - box.z_max)
    hi = min(lift_range[1], h0 - box.z_min)
    return (lo, hi) if lo <= hi + EDGE_TOL_M else None


def choose_lift(height_above_arm_base_at_zero_lift: float, box: PickBox, lift_range: tuple[float, float],
                current_lift: float | None = None, keep_band_m: float = 0.05) -> float | None:
    """Lift for one fruit: the box centre at the fruit's height, clipped to the lift range; the current
    lift is kept when it already puts the fruit within `keep_band_m` of that target (saves a lift move).
    None when no lift height reaches the fruit."""
    iv = lift_interval(height_above_arm_base_at_zero_lift, box, lift_range)
    if iv is None:
        return None
    centre = height_above_arm_base_at_zero_lift - 0.5 * (box.z_min + box.z_max)
    target = min(max(centre, iv[0]), iv[1])
    keep = current_lift is not None and iv[0] <= current_lift <= iv[1]
    if keep and current_lift is not None and abs(current_lift - target) <= keep_band_m:
        return current_lift
    return target


# ---------------------------------------------------------------------------------------- pick order
def move_time_s(q_from: NDArray[np.float64], q_to: NDArray[np.float64],
                max_speed: NDArray[np.float64]) -> float:
    """Time of a synchronised joint move (s): the slowest joint at its speed limit."""
    return float(np.max(np.abs(np.asarray(q_to) - np.asarray(q_from)) / max_speed))


def _fill_via(via: NDArray[np.float64], q: NDArray[np.float64]) -> NDArray[np.float64]:
    """A via configuration (e.g. over the bin) whose NaN entries keep the value of q (e.g. the lift)."""
    return np.where(np.isnan(via), q, via)


def tour_cost_matrix(configs: Sequence[NDArray[np.float64]], start: NDArray[np.float64],
                     max_speed: NDArray[np.float64], via: NDArray[np.float64] | None = None,
                     ) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """(start_cost (n,), cost (n, n)) in seconds; with `via`, every move i -> j passes through via(q_i)."""
    n = len(configs)
    q = [np.asarray(c, dtype=float) for c in configs]
    start_cost = np.array([move_time_s(start, qi, max_speed) for qi in q])
    cost = np.zeros((n, n))
    for i, j in itertools.product(range(n), range(n)):
        if i == j:
            continue
        if via is None:
            cost[i, j] = move_time_s(q[i], q[j], max_speed)
        else:
            v = _fill_via(via, q[i])
            cost[i, j] = move_time_s(q[i], v, max_speed) + move_time_s(v, q[j], max_speed)
    return start_cost, cost


def order_cost(order: Sequence[int], start_cost: NDArray[np.float64], cost: NDArray[np.float64]) -> float:
    if not order:
        return 0.0
    return float(start_cost[order[0]] + sum(cost[a, b] for a, b in itertools.pairwise(order)))


def _held_karp(start_cost: NDArray[np.float64], cost: NDArray[np.float64]) -> list[int]:
    n = len(start_cost)
    full = (1 << n) - 1
    best: dict[tuple[int, int], tuple[float, int]] = {
        (1 << j, j): (float(start_cost[j]), -1) for j in range(n)}
    for size in range(2, n + 1):
        for subset in itertools.combinations(range(n), size):
            mask = sum(1 << k for k in subset)
            for j in subset:
                prev_mask = mask & ~(1 << j)
                best[(mask, j)] = min(
                    (best[(prev_mask, i)][0] + float(cost[i, j]), i) for i in subset if i != j
                )
    j = min(range(n), key=lambda k: best[(full, k)][0])
    order, mask = [], full
    for _ in range(n):
        order.append(j)
        _, prev = best[(mask, j)]
        mask &= ~(1 << j)
        j = prev
    return order[::-1]


def _greedy_two_opt(start_cost: NDArray[np.float64], cost: NDArray[np.float64]) -> list[int]:
    n = len(start_cost)
    left = set(range(n))
    cur = int(np.argmin(start_cost))
    order = [cur]
    left.discard(cur)
    while left:
        cur = min(left, key=lambda k: cost[order[-1], k])
        order.append(cur)
        left.discard(cur)
    best = order_cost(order, start_cost, cost)
    for _ in range(TWO_OPT_MAX_PASSES):
        improved = False
        for i, j in itertools.combinations(range(n), 2):
            trial = order[:i] + order[i:j + 1][::-1] + order[j + 1:]
            c = order_cost(trial, start_cost, cost)
            if c < best - 1e-12:
                order, best, improved = trial, c, True
        if not improved:
            break
    return order


def optimised_order(configs: Sequence[NDArray[np.float64]], start: NDArray[np.float64],
                    max_speed: NDArray[np.float64], via: NDArray[np.float64] | None = None) -> list[int]:
    """Indices of `configs` (joint vectors, same order as max_speed) in the order of the shortest open
    joint-space tour from `start` (exact for <= EXACT_TOUR_MAX fruit, else greedy + 2-opt)."""
    if len(configs) == 0:
        return []
    speed = np.asarray(max_speed, dtype=float)
    if np.any(speed <= 0) or not np.all(np.isfinite(speed)):
        raise PlanningConfigError(f"joint speed limits must be finite and > 0, got {speed.tolist()}")
    start_cost, cost = tour_cost_matrix(configs, np.asarray(start, dtype=float), speed, via)
    if len(configs) <= EXACT_TOUR_MAX:
        return _held_karp(start_cost, cost)
    return _greedy_two_opt(start_cost, cost)
