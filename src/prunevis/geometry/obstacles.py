"""A tree's obstacles as parts: the trunk, then every primary branch, each a triangle mesh, plus the
frusta of an obstacle model (the citrus route's ``obstacles/obstacles.json``) assigned to those parts."""

from __future__ import annotations

import numpy as np

from ..model import Mesh, StackedCircles, Tree
from ..model.frustum import circles_to_mesh
from .frustum import FrustumParts
from .mesh import MeshParts

TRUNK = "trunk"


def _segment_distance(points: np.ndarray, a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """(n, s) distances of points (n, 3) to segments a-b (s, 3 each)."""
    ab = b - a
    t = np.clip(np.einsum("nsk,sk->ns", points[:, None] - a[None], ab) / np.maximum((ab * ab).sum(1), 1e-300),
                0.0, 1.0)
    return np.linalg.norm(points[:, None] - (a[None] + t[..., None] * ab[None]), axis=2)


def _part_mesh(mesh: Mesh | None, circles: StackedCircles) -> tuple[np.ndarray, np.ndarray]:
    m = mesh if mesh is not None and len(mesh.faces) else circles_to_mesh(circles)
    return m.vertices, m.faces


def frustum_owners(tree: Tree, p0: np.ndarray, p1: np.ndarray, piece: np.ndarray) -> np.ndarray:
    """(m,) part index (0 trunk, 1 + k the tree's k-th branch) of each frustum (p0, p1 (m, 3) metres).

    Piece -1 is the trunk's chain. Every other piece goes to the part whose centre line passes nearest to
    one of the piece's module ends: a primary branch's own pieces lie on its centre line, and a secondary
    shoot touches the branch (or the trunk) it grows from, so it falls with that branch when it is cut.
    """
    lines = [tree.trunk.circles.centers] + [b.circles.centers for b in tree.branches]
    owner = np.zeros(len(piece), np.int64)
    for pid in np.unique(piece):
        rows = np.flatnonzero(piece == pid)
        if pid < 0:
            continue
        ends = np.concatenate([p0[rows], p1[rows]])
        near = [_segment_distance(ends, c[:-1], c[1:]).min() if len(c) > 1 else
                np.linalg.norm(ends - c[0], axis=1).min() for c in lines]
        owner[rows] = int(np.argmin(near))
    return owner


class TreeObstacles:
    """Parts ``keys`` ("trunk", then the branch ids in tree order): their meshes (a branch without one is
    built from its circles; ``meshes=False``: none) and, optionally, an obstacle model's frusta (p0, r0, p1,
    r1, piece arrays)."""

    def __init__(self, tree: Tree, frusta: tuple[np.ndarray, ...] | None = None, meshes: bool = True) -> None:
        self.keys: list[str | int] = [TRUNK] + [b.id for b in tree.branches]
        none = (np.zeros((0, 3)), np.zeros((0, 3), np.int64))
        self.meshes = MeshParts([_part_mesh(tree.trunk.mesh, tree.trunk.circles) if meshes else none]
                                + [_part_mesh(b.mesh, b.circles) if meshes else none for b in tree.branches])
        self.frusta: FrustumParts | None = None
        if frusta is not None and len(frusta[1]):
            p0, r0, p1, r1, piece = (np.asarray(x) for x in frusta)
            self.frusta = FrustumParts(p0, r0, p1, r1, frustum_owners(tree, p0, p1, piece), len(self.keys))

    def index(self, key: str | int) -> int:
        return self.keys.index(key)

    def box_distances(self, points: np.ndarray) -> np.ndarray:
        """(n, parts) metres: lower bounds on the distances of points (n, 3) to each part (bounding boxes)."""
        out = self.meshes.box_distances(points)
        return np.minimum(out, self.frusta.box_distances(points)) if self.frusta is not None else out

    def distances(self, points: np.ndarray, horizon_m: float, mask: np.ndarray | None = None) -> np.ndarray:
        """(n, parts) metres: min(distance of points (n, 3) to each part, ``horizon_m``); measured for the
        pairs ``mask`` (n, parts) bool holds, or without it, those whose bounding boxes are under the horizon."""
        out = self.meshes.distances(points, horizon_m, mask)
        if self.frusta is not None:
            out = np.minimum(out, self.frusta.distances(points, horizon_m, mask))
        return out

    def pair_distances(self, points: np.ndarray, parts: np.ndarray, horizon_m: float) -> np.ndarray:
        """(n,) metres: min(distance of each point (n, 3) to part ``parts`` (n,) int, ``horizon_m``)."""
        out = self.meshes.pair_distances(points, parts, horizon_m)
        if self.frusta is not None:
            out = np.minimum(out, self.frusta.pair_distances(points, parts, horizon_m))
        return out

    def inside(self, points: np.ndarray, mask: np.ndarray | None = None) -> np.ndarray:
        """(n, parts) bool: points (n, 3) inside a part's mesh or one of its frusta (pairs ``mask`` holds)."""
        out = self.meshes.inside(points, mask)
        return out | self.frusta.inside(points, mask) if self.frusta is not None else out
