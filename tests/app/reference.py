"""A CPU reference for what the view shows at a pixel: the frontmost triangle of the renderer's geometry.

Independent of GL: triangles are projected with the camera's matrices and tested in screen space, with
NDC depth (affine in screen space) deciding the frontmost one.
"""

from __future__ import annotations

import numpy as np

from prunevis.render.geometry import build_geometry

EMPTY = -2  # nothing there; -1 is the trunk
AMBIGUOUS = -3  # two parts' surfaces at the same depth: the GPU's draw order decides, so do not click there
TIE_M = 0.005  # surfaces of different parts closer than this along the ray count as a tie


class ReferencePicker:
    """``part_at(points)`` -> (k,) branch id (-1 trunk, -2 empty) at pixel centres (k, 2), top-left origin."""

    def __init__(self, tree, camera, width: int, height: int, hidden: frozenset[int] = frozenset()) -> None:  # noqa: ANN001
        geometry = build_geometry(tree)
        pos = geometry.vertices["position"].astype(np.float64)
        part = geometry.vertices["part"]
        tri = geometry.indices.reshape(-1, 3).astype(np.int64)
        owner = geometry.part_ids[part[tri[:, 0]]]
        keep = ~np.isin(owner, list(hidden))
        mvp = camera.projection_matrix(width / height) @ camera.view_matrix()
        clip = np.column_stack([pos, np.ones(len(pos))]) @ mvp.T
        w = clip[:, 3]
        ndc = clip[:, :3] / np.where(np.abs(w) > 1e-12, w, 1e-12)[:, None]
        screen = np.column_stack([(ndc[:, 0] + 1) * 0.5 * width, (1 - ndc[:, 1]) * 0.5 * height, ndc[:, 2]])
        front = (w[tri] > 0).all(axis=1) & keep
        self.tri = screen[tri[front]]  # (t, 3, 3): x, y, ndc z per corner
        self.owner = owner[front]
        self.by_part = {int(b): self.tri[self.owner == b] for b in np.unique(self.owner)}
        self.near, self.far = camera.near_far()

    def _eye_distance(self, ndc_z: np.ndarray) -> np.ndarray:
        n, f = self.near, self.far
        return 2 * f * n / (f + n - ndc_z * (f - n))

    def part_at(self, points: np.ndarray) -> np.ndarray:
        out = np.full(len(points), EMPTY, dtype=np.int64)
        a, b, c = self.tri[:, 0], self.tri[:, 1], self.tri[:, 2]
        denom = (b[:, 1] - c[:, 1]) * (a[:, 0] - c[:, 0]) + (c[:, 0] - b[:, 0]) * (a[:, 1] - c[:, 1])
        ok = np.abs(denom) > 1e-12
        for k, (x, y) in enumerate(np.asarray(points, dtype=float)):
            l1 = ((b[:, 1] - c[:, 1]) * (x - c[:, 0]) + (c[:, 0] - b[:, 0]) * (y - c[:, 1])) / np.where(ok, denom, 1)
            l2 = ((c[:, 1] - a[:, 1]) * (x - c[:, 0]) + (a[:, 0] - c[:, 0]) * (y - c[:, 1])) / np.where(ok, denom, 1)
            l3 = 1 - l1 - l2
            inside = ok & (l1 >= 0) & (l2 >= 0) & (l3 >= 0)
            if inside.any():
                z = l1 * a[:, 2] + l2 * b[:, 2] + l3 * c[:, 2]
                z = np.where(inside & (z >= -1) & (z <= 1), z, np.inf)
                best = int(np.argmin(z))
                if np.isfinite(z[best]):
                    out[k] = self.owner[best]
                    others = np.isfinite(z) & (self.owner != self.owner[best])
                    if others.any() and self._eye_distance(z[others].min()) - self._eye_distance(z[best]) < TIE_M:
                        out[k] = AMBIGUOUS
        return out

    def clear_point(self, branch_id: int, margin_px: int = 3, tries: int = 80) -> tuple[int, int] | None:
        """An integer pixel where ``branch_id`` is frontmost in a (2 margin + 1)^2 block, or None."""
        tri = self.by_part.get(int(branch_id))
        if tri is None or not len(tri):
            return None
        centroids = tri[:, :, :2].mean(axis=1)
        rng = np.random.default_rng(7)
        order = rng.permutation(len(centroids))[:tries]
        offsets = np.array([(dx, dy) for dx in (-margin_px, 0, margin_px) for dy in (-margin_px, 0, margin_px)])
        for i in order:
            px, py = np.floor(centroids[i]).astype(int)
            block = np.array([px, py]) + offsets + 0.5
            if (self.part_at(block) == branch_id).all():
                return int(px), int(py)
        return None
