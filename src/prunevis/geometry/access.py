"""Tool access: can a pruning tool reach each cut, from which direction, and in which order.

The tool is a capsule of radius R whose axis runs along a unit direction d from cut_point - S d (the
standoff) to cut_point - R d (the head touching the cut point). For every cut and every candidate direction
the table holds a lower bound on the distance from that axis path to each obstacle part (``paths``); a cut
is reachable from d when every part still standing, other than its own branch, is at least R away.
The bounds are worked out when a query needs them (``PathBounds``; the trunk's first pass at once): a
query settles the pairs that can decide its answer, and gets the answer it would get with every bound
final, since a bound not final lies between its value and its high (``_settle``).

Directions: the plan's default approach d0 first, then ``n - 1`` points of a Fibonacci spiral on the
hemisphere d . d0 >= 0, ordered by their angle from d0. The best direction has the largest clearance;
clearances are resolved up to ``HORIZON_M`` (a larger one reads as HORIZON_M - R), and among equal clearances
(to 0.1 mm) the one nearest d0 wins.

Ground: the plane z = ground_z is an obstacle that always stands. Its distance from a path is the height of
the path's lowest end above it (0 below it); a path that comes within R of it is blocked by "ground".

Order: removing a branch only lengthens distances, so reachability is monotone in the set removed. The
greedy closure (repeatedly cut the thickest cut that is reachable now; stop when none is) reaches every
cut that any order reaches: if an order reaches q1, q2, ..., each q_k is reachable once q1..q_(k-1) are
gone, and by induction they are all in the closure, so the closure cannot stop before q_k. Cuts left over
are unreachable from every direction even with all reachable cuts gone; they are listed last and stay in
place (a robot leaves them; they do not clear the way for one another).
"""

from __future__ import annotations

from collections.abc import Iterable, Sequence
from dataclasses import dataclass

import numpy as np

from .obstacles import TRUNK, TreeObstacles
from .paths import FINAL, PathBounds

HORIZON_M = 0.06
GROUND = "ground"
SCORE_DECIMALS = 4  # scores (clearances, metres) are compared rounded to 0.1 mm
SCORE_M = 10.0**-SCORE_DECIMALS
N_DIRECTIONS = 256
SETTLE_BATCH = 16  # directions a query's round works on
_GOLDEN_ANGLE = np.pi * (3.0 - np.sqrt(5.0))


@dataclass(frozen=True)
class Tool:
    """A pruning tool as a capsule: ``radius_m`` (the shear head) and ``standoff_m`` (the path length)."""

    radius_m: float = 0.015
    standoff_m: float = 0.30

    def to_dict(self) -> dict:
        return {"radius_m": self.radius_m, "standoff_m": self.standoff_m}


def hemisphere_directions(d0: np.ndarray, n: int = N_DIRECTIONS) -> np.ndarray:
    """(n, 3) unit directions: d0 (3,) itself, then a Fibonacci spiral on the hemisphere about d0."""
    d0 = np.asarray(d0, np.float64) / np.linalg.norm(d0)
    i = np.arange(n - 1)
    cos_t = 1.0 - (i + 0.5) / max(n - 1, 1)
    sin_t = np.sqrt(1.0 - cos_t**2)
    phi = i * _GOLDEN_ANGLE
    ref = np.eye(3)[int(np.argmin(np.abs(d0)))]
    u = np.cross(d0, ref)
    u /= np.linalg.norm(u)
    v = np.cross(d0, u)
    spiral = (sin_t * np.cos(phi))[:, None] * u + (sin_t * np.sin(phi))[:, None] * v + cos_t[:, None] * d0
    return np.concatenate([d0[None], spiral])


@dataclass(frozen=True)
class CutAccess:
    """What the check found for one cut: ``order`` (1-based position), ``reachable``, ``clearance_m`` (lower
    bound on the axis path's distance to the nearest standing obstacle, minus R), ``direction`` (3,) unit,
    ``blocked_by`` (part keys closer than R on that path)."""

    branch: int
    order: int
    reachable: bool
    clearance_m: float
    direction: np.ndarray
    blocked_by: tuple[str | int, ...]

    def to_dict(self) -> dict:
        return {"reachable": self.reachable, "clearance_m": round(float(self.clearance_m), 5),
                "blocked_by": list(self.blocked_by), "order": self.order}


class AccessTable:
    """Distance bounds for candidate cuts ``branch_ids`` (c,) at ``cut_points`` (c, 3) metres with default
    approaches ``approaches`` (c, 3) unit, against ``obstacles``: ``bounds`` (c, n, parts) metres."""

    def __init__(self, obstacles: TreeObstacles, branch_ids: Sequence[int], cut_points: np.ndarray,
                 approaches: np.ndarray, tool: Tool, ground_z: float | None = None,
                 n_directions: int = N_DIRECTIONS) -> None:
        self.obstacles, self.tool = obstacles, tool
        self.branch_ids = [int(b) for b in branch_ids]
        c = len(self.branch_ids)
        self.points = np.asarray(cut_points, np.float64).reshape(c, 3)
        self.directions = np.stack([hemisphere_directions(d, n_directions) for d in
                                    np.asarray(approaches, np.float64).reshape(c, 3)]) \
            if c else np.zeros((0, n_directions, 3))
        start = self.points[:, None] - tool.standoff_m * self.directions
        tip = self.points[:, None] - tool.radius_m * self.directions
        self.ground_z = ground_z
        # the ground is an obstacle that always stands: the axis path's lowest point is one of its ends
        self.ground = np.full(start.shape[:2], HORIZON_M) if ground_z is None else \
            np.clip(np.minimum(start[..., 2], tip[..., 2]) - ground_z, 0.0, HORIZON_M)
        parts = len(obstacles.keys)
        self.own = np.array([obstacles.index(b) for b in self.branch_ids], np.int64)
        skip = np.zeros((c, n_directions, parts), bool)
        skip[np.arange(c), :, self.own] = True  # a cut's own branch is never in its way
        self._paths = PathBounds(start.reshape(-1, 3), tip.reshape(-1, 3), obstacles, HORIZON_M,
                                 skip=skip.reshape(-1, parts), measured=[obstacles.index(TRUNK)])

    @property
    def bounds(self) -> np.ndarray:
        """(c, n, parts) metres: the distance bounds, final where a query needed them, lower bounds elsewhere."""
        return self._paths.values.reshape(len(self.branch_ids), -1, len(self.obstacles.keys))

    @bounds.setter
    def bounds(self, value: np.ndarray) -> None:
        """Replace every bound by ``value`` (c, n, parts), all final."""
        self._paths.values = np.array(value, np.float64).reshape(self._paths.values.shape)
        self._paths.high = self._paths.values.copy()
        self._paths.stage[:] = FINAL

    def _row(self, branch: int) -> int:
        return self.branch_ids.index(int(branch))

    def _settle(self, row: int, standing: np.ndarray) -> np.ndarray:
        """(n,) scores of row ``row``'s directions with the parts ``standing`` (parts,) bool, the best one
        final: bounds are worked out (``PathBounds``) until the best-scoring direction's top (its smallest
        upper bound) is certain. A pair not final lies between its value and its high, so a direction's
        score is at most its top, and its top is its score once no pair below it is still open. Each round
        takes, in each of the SETTLE_BATCH directions of highest top still in doubt, the pair of lowest value
        one stage on."""
        n = self.directions.shape[1]
        span = slice(row * n, (row + 1) * n)
        paths = self._paths
        while True:
            value, high = paths.values[span], paths.high[span]
            top = np.minimum(np.where(standing, high, np.inf).min(axis=1), self.ground[row])
            need = (paths.stage[span] != FINAL) & standing & (value < top[:, None])  # may lie below the top
            score = np.round(top, SCORE_DECIMALS)
            best = int(np.argmax(score))
            if not need[best].any():
                return score
            waiting = np.flatnonzero(need.any(axis=1))
            ahead = waiting[np.argsort(-score[waiting], kind="stable")[:SETTLE_BATCH]]
            lowest = np.zeros_like(need[ahead])
            lowest[np.arange(len(ahead)), np.argmin(np.where(need[ahead], value[ahead], np.inf), axis=1)] = True
            paths.advance(row * n + ahead, lowest)

    def check(self, branch: int, removed: Iterable[int] = ()) -> tuple[bool, float, int, tuple[str | int, ...]]:
        """(reachable, clearance_m, direction index, blocked_by) of cut ``branch`` once ``removed`` are gone."""
        row = self._row(branch)
        standing = np.ones(len(self.obstacles.keys), bool)
        standing[self.own[row]] = False
        for b in removed:
            if int(b) in self.obstacles.keys:
                standing[self.obstacles.index(int(b))] = False
        score = self._settle(row, standing)
        best = int(np.argmax(score))
        radius = self.tool.radius_m
        at = row * self.directions.shape[1] + best
        paths = self._paths
        while True:  # settle the bounds of the best direction that may lie either side of the radius
            unsure = (paths.stage[at] != FINAL) & standing & (paths.values[at] < radius) & (paths.high[at] >= radius)
            if not unsure.any():
                break
            paths.advance(np.array([at]), unsure[None])
        below = paths.high[at] < radius
        clearance = float(score[best]) - radius
        keys = [k for k, s in zip(self.obstacles.keys, standing) if s] + [GROUND]
        blocked = tuple(k for k, d in zip(keys, np.append(below[standing], self.ground[row, best] < radius)) if d)
        return clearance >= 0.0, clearance, best, blocked

    def reachable(self, branch: int, removed: Iterable[int] = ()) -> bool:
        return self.check(branch, removed)[0]

    def evaluate(self, order: Sequence[int], removed: Iterable[int] = ()) -> list[CutAccess]:
        """Each cut of ``order`` checked with ``removed`` and the earlier reachable cuts gone (an
        unreachable cut stays standing)."""
        gone = [int(b) for b in removed]
        out = []
        for k, b in enumerate(order, start=1):
            ok, clearance, best, blocked = self.check(b, gone)
            out.append(CutAccess(int(b), k, ok, clearance, self.directions[self._row(b), best], blocked))
            if ok:
                gone.append(int(b))
        return out

    def cutting_order(self, cuts: Sequence[int], removed: Iterable[int] = ()) -> list[CutAccess]:
        """The greedy closure's order of ``cuts`` (given thickest first): see the module docstring."""
        gone = [int(b) for b in removed]
        left = [int(b) for b in cuts]
        order: list[int] = []
        progress = True
        while progress:
            progress = False
            for b in left:
                if self.reachable(b, gone + order):
                    order.append(b)
                    left.remove(b)
                    progress = True
                    break
        return self.evaluate(order + left, gone)
