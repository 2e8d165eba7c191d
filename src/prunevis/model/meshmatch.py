"""Register mesh parts onto a circle model and match each cylinder to its part, both at once.

The meshes of a TreeViz directory may be written in another frame than its circles (y-up, offset,
turned). We look for the rigid transform ``x_circle = R @ x_mesh + t`` and the cylinder-to-part
assignment together:

1. seeds: the identity (parts already in the circle frame) and, for each candidate up axis, turns about
   the vertical every ``YAW_STEP_DEG`` with a translation that puts the trunk mesh's foot on the lowest
   trunk circle (or the parts' feet on the cylinder bases when there is no trunk mesh);
2. each seed is scored by the distance from every cylinder's base and top to its nearest part surface;
3. the best seeds are refined by alternating a minimum-cost assignment (:func:`min_cost_assignment`)
   with a least-squares rigid fit (Kabsch) of the cylinders' bases and tops onto their parts' centre
   lines (the centroid of the part's points around the nearest one);
4. the result counts as matched when enough cylinders are inliers: base near its part's surface and axis
   near the part's local principal axis (``MATCH_BASE_M``, ``MATCH_ANGLE_DEG``, ``MATCH_FRACTION``).

When nothing matches, :func:`fit_trunk` places the trunk mesh on the trunk circles and the caller keeps
the file order.
"""

from __future__ import annotations

from dataclasses import dataclass, field, replace

import numpy as np

from .tree import Mesh

YAW_STEP_DEG = 15.0
Z_SHIFTS_M = (-0.05, 0.1)
REFINE_SEEDS = 4
REFINE_ITERATIONS = 10
CONVERGED = 1e-4  # refinement stops when R and t move less than this (unitless / metres)
MAX_PART_POINTS = 800  # vertices per part kept for nearest-point queries
COARSE_PART_POINTS = 200  # and for scoring the seeds
FAR_M = 0.5  # distances are clipped here so one lost part cannot dominate a score
MATCH_BASE_M = 0.04  # an inlier cylinder: its base within this of its part's surface
MATCH_ANGLE_DEG = 30.0  # and its axis within this of its part's local principal axis
MATCH_FRACTION = 0.5  # a tree is matched when at least this share of its cylinders are inliers
LOCAL_AXIS_RADIUS_M = 0.15
INNER_RADIUS_M = 0.03  # a fitted point is the centroid of part points this close to the nearest one
TRIM_START_M, TRIM_END_M = 0.15, 0.05  # refinement ignores pairs farther apart than this (shrinking)


def rotation_between(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """(3, 3) the smallest rotation taking vector ``a`` to vector ``b`` (Rodrigues)."""
    a = np.asarray(a, float) / np.linalg.norm(a)
    b = np.asarray(b, float) / np.linalg.norm(b)
    v = np.cross(a, b)
    c = float(a @ b)
    if c < -1 + 1e-12:  # opposite: half a turn about any perpendicular
        p = np.cross(a, np.eye(3)[int(np.argmin(np.abs(a)))])
        p /= np.linalg.norm(p)
        return 2 * np.outer(p, p) - np.eye(3)
    k = np.array([[0, -v[2], v[1]], [v[2], 0, -v[0]], [-v[1], v[0], 0]])
    return np.eye(3) + k + k @ k / (1 + c)


def up_axis(vertices: np.ndarray) -> int:
    """Index (0, 1, 2) of the coordinate along which ``vertices`` (n, 3) extend most: a trunk's up."""
    return int(np.argmax(vertices.max(axis=0) - vertices.min(axis=0)))


def to_z_up(up: int) -> np.ndarray:
    """(3, 3) proper rotation taking coordinate axis ``up`` to +z (y-up: (x, y, z) -> (x, -z, y))."""
    mats = ([[0, 1, 0], [0, 0, 1], [1, 0, 0]], [[1, 0, 0], [0, 0, -1], [0, 1, 0]], np.eye(3))
    return np.asarray(mats[up], dtype=float)


def yaw(angle_rad: float) -> np.ndarray:
    c, s = np.cos(angle_rad), np.sin(angle_rad)
    return np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])


def kabsch(src: np.ndarray, dst: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Proper rotation R (3, 3) and translation t (3,) minimising |R src + t - dst|^2 over (n, 3) pairs."""
    cs, cd = src.mean(axis=0), dst.mean(axis=0)
    u, _, vt = np.linalg.svd((src - cs).T @ (dst - cd))
    d = np.sign(np.linalg.det(vt.T @ u.T)) or 1.0
    rot = vt.T @ np.diag([1.0, 1.0, d]) @ u.T
    return rot, cd - rot @ cs


@dataclass(frozen=True)
class Registration:
    """``x_circle = rotation @ x_mesh + translation``; ``assignment`` maps cylinder index -> part index."""

    rotation: np.ndarray
    translation: np.ndarray
    assignment: dict[int, int] = field(default_factory=dict)
    matched: bool = False
    reason: str = ""
    base_error_m: np.ndarray | None = None  # per cylinder of the assignment (its key order), metres
    angle_error_deg: np.ndarray | None = None

    def apply_points(self, points: np.ndarray) -> np.ndarray:
        return points @ self.rotation.T + self.translation

    def apply(self, mesh: Mesh) -> Mesh:
        normals = None if mesh.normals is None else mesh.normals @ self.rotation.T
        return replace(mesh, vertices=self.apply_points(mesh.vertices), normals=normals)


class _Parts:
    """Subsampled vertices of each part (mesh frame) for brute-force nearest-point queries.

    Brute force in numpy beats building KD-trees at these sizes and keeps scipy.spatial out of loading.
    """

    def __init__(self, parts: list[np.ndarray], max_points: int) -> None:
        self.points = [p[:: max(1, -(-len(p) // max_points))] for p in parts]

    def nearest(self, queries: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Distances (k, parts) from each query (k, 3) to each part, and the nearest points (k, parts, 3).

        Squared distances are summed per coordinate: a BLAS matrix product is several times slower
        here for such thin matrices (thread start-up) than these three passes."""
        dist = np.empty((len(queries), len(self.points)))
        near = np.empty((len(queries), len(self.points), 3))
        rows = np.arange(len(queries))
        for j, pts in enumerate(self.points):
            d2 = (queries[:, None, 0] - pts[None, :, 0]) ** 2
            d2 += (queries[:, None, 1] - pts[None, :, 1]) ** 2
            d2 += (queries[:, None, 2] - pts[None, :, 2]) ** 2
            k = np.argmin(d2, axis=1)
            dist[:, j] = np.sqrt(d2[rows, k])
            near[:, j] = pts[k]
        return dist, near


def min_cost_assignment(cost: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Rows and columns of a minimum-cost assignment of a (r, c) cost matrix, as
    ``scipy.optimize.linear_sum_assignment`` returns them (rows ascending; min(r, c) pairs).

    Shortest augmenting paths with dual variables (Jonker-Volgenant, in Crouse's rectangular form, the
    algorithm scipy uses), vectorized over columns. Written here because importing scipy.optimize costs
    more than a whole TreeViz load; tests check it against scipy on random matrices.
    """
    cost = np.asarray(cost, dtype=np.float64)
    transposed = cost.shape[0] > cost.shape[1]
    if transposed:
        cost = cost.T
    nr, nc = cost.shape
    u, v = np.zeros(nr), np.zeros(nc)
    col4row, row4col = np.full(nr, -1), np.full(nc, -1)
    for cur in range(nr):
        shortest, path = np.full(nc, np.inf), np.full(nc, -1)
        scanned_rows, scanned_cols = np.zeros(nr, bool), np.zeros(nc, bool)
        i, low, sink = cur, 0.0, -1
        while sink < 0:
            scanned_rows[i] = True
            free = ~scanned_cols
            reduced = low + cost[i] - u[i] - v
            better = free & (reduced < shortest)
            path[better], shortest[better] = i, reduced[better]
            cand = np.flatnonzero(free)
            best = shortest[cand].min()
            ties = cand[shortest[cand] == best]
            unassigned = ties[row4col[ties] < 0]
            j = int(unassigned[0] if len(unassigned) else ties[0])
            low = float(best)
            if not np.isfinite(low):
                raise ValueError("cost matrix has no finite assignment")
            scanned_cols[j] = True
            if row4col[j] < 0:
                sink = j
            else:
                i = int(row4col[j])
        u[cur] += low
        others = scanned_rows.copy()
        others[cur] = False
        u[others] += low - shortest[col4row[others]]
        v[scanned_cols] -= low - shortest[scanned_cols]
        j = sink
        while True:
            i = int(path[j])
            row4col[j] = i
            col4row[i], j = j, int(col4row[i])
            if i == cur:
                break
    if transposed:
        order = np.argsort(col4row)
        return col4row[order], np.arange(nr)[order]
    return np.arange(nr), col4row


def _assign(cost: np.ndarray) -> tuple[np.ndarray, np.ndarray, float]:
    rows, cols = min_cost_assignment(cost)
    return rows, cols, float(cost[rows, cols].sum())


def _foot(vertices: np.ndarray) -> np.ndarray:
    """(3,) centre of the lowest 3 cm of z-up vertices (n, 3)."""
    return vertices[vertices[:, 2] <= vertices[:, 2].min() + 0.03].mean(axis=0)


def _seeds(parts: list[np.ndarray], trunk: np.ndarray | None, bases: np.ndarray,
           trunk_foot: np.ndarray) -> list[tuple[np.ndarray, np.ndarray]]:
    """Candidate (R, t): the identity, then turns about +z for each plausible up axis."""
    seeds = [(np.eye(3), np.zeros(3))]
    ref = trunk if trunk is not None else np.concatenate(parts)
    frames = [to_z_up(up_axis(ref))] if trunk is not None else [to_z_up(k) for k in range(3)]
    for frame in frames:
        for angle in np.radians(np.arange(0.0, 360.0, YAW_STEP_DEG)):
            rot = yaw(angle) @ frame
            if trunk is not None:
                foot = _foot(trunk @ rot.T)
                for dz in Z_SHIFTS_M:
                    seeds.append((rot, trunk_foot + [0.0, 0.0, dz] - foot))
            else:
                feet = np.array([_foot(p @ rot.T) for p in parts])
                shift = np.median(bases, axis=0) - np.median(feet, axis=0)
                seeds.append((rot, shift))
    return seeds


def _scores(index: _Parts, bases: np.ndarray, tops: np.ndarray,
            seeds: list[tuple[np.ndarray, np.ndarray]]) -> np.ndarray:
    """(seeds,) score of each seed: cylinder i on part j costs the distances from its base and top to
    part j (clipped at FAR_M), with x_circle = R x_mesh + t; a seed scores the sum over cylinders of
    their cheapest part. All seeds in one query per part."""
    targets = np.concatenate([bases, tops])
    rots = np.stack([r for r, _ in seeds])
    shifts = np.stack([t for _, t in seeds])
    queries = np.einsum("sij,sqi->sqj", rots, targets[None] - shifts[:, None])  # R^T (x - t), per seed
    dist, _ = index.nearest(queries.reshape(-1, 3))
    dist = np.minimum(dist, FAR_M).reshape(len(seeds), 2, len(bases), -1)
    cost = dist[:, 0] + dist[:, 1]
    return cost.min(axis=2).sum(axis=1)  # a lower bound of each seed's assignment cost, cheap to rank by


def _refine(index: _Parts, bases: np.ndarray, tops: np.ndarray, rot: np.ndarray,
            t: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, float]:
    """Alternate the assignment with a rigid fit of the cylinders' bases and tops onto their nearest part
    points, trimming pairs farther than a shrinking distance so stray cylinders cannot pull the fit."""
    m = len(bases)
    targets = np.concatenate([bases, tops])
    rows = cols = np.zeros(0, dtype=np.int64)
    total = np.inf
    for trim in np.geomspace(TRIM_START_M, TRIM_END_M, REFINE_ITERATIONS):
        dist, near = index.nearest((targets - t) @ rot)
        cost = np.minimum(dist[:m], FAR_M) + np.minimum(dist[m:], FAR_M)
        rows, cols, total = _assign(cost)
        keep = (dist[rows, cols] < trim) & (dist[rows + m, cols] < trim)
        if keep.sum() < 3:
            break
        pick = np.concatenate([rows[keep], rows[keep] + m])
        owners = np.concatenate([cols[keep], cols[keep]])
        inner = np.array([_inner_point(index.points[j], near[q, j]) for q, j in zip(pick, owners)])
        rot_new, t_new = kabsch(inner, targets[pick])
        moved = float(np.abs(rot_new - rot).max() + np.abs(t_new - t).max())
        rot, t = rot_new, t_new
        if moved < CONVERGED:
            break
    return rot, t, rows, cols, total


def _inner_point(points: np.ndarray, surface: np.ndarray) -> np.ndarray:
    """(3,) the centroid of a part's points (n, 3) within ``INNER_RADIUS_M`` of a surface point: a point
    near the part's centre line, where cylinder bases and tops belong."""
    near = points[np.einsum("ij,ij->i", points - surface, points - surface) <= INNER_RADIUS_M**2]
    return near.mean(axis=0) if len(near) else surface


def local_axis(points: np.ndarray, at: np.ndarray, radius: float = LOCAL_AXIS_RADIUS_M) -> np.ndarray:
    """(3,) unit principal direction of ``points`` (n, 3) within ``radius`` of ``at`` (all, if too few)."""
    near = points[np.linalg.norm(points - at, axis=1) <= radius]
    if len(near) < 6:
        near = points
    return principal_direction(near)


def principal_direction(points: np.ndarray) -> np.ndarray:
    """(3,) unit direction of largest spread of points (n, 3): top eigenvector of their 3x3 scatter."""
    centred = points - points.mean(axis=0)
    return np.linalg.eigh(np.einsum("ni,nj->ij", centred, centred))[1][:, -1]


def register_parts(parts: list[np.ndarray], trunk: np.ndarray | None, bases: np.ndarray, axes: np.ndarray,
                   heights: np.ndarray, trunk_foot: np.ndarray) -> Registration:
    """Find R, t and the assignment of cylinders (bases, axes (m, 3), heights (m,), metres, circle frame)
    to mesh parts (list of (n_j, 3) vertex arrays, mesh frame); ``trunk`` (k, 3) is the trunk mesh or None;
    ``trunk_foot`` (3,) is where the trunk's foot belongs in the circle frame.

    Matched when at least ``MATCH_FRACTION`` of the cylinders (and 3) are inliers: base within
    ``MATCH_BASE_M`` of its part and axis within ``MATCH_ANGLE_DEG`` of the part's local principal axis.
    """
    if not parts or not len(bases):
        return Registration(np.eye(3), np.zeros(3), reason="no parts or no cylinders")
    index = _Parts(parts, MAX_PART_POINTS)
    coarse = _Parts(parts, COARSE_PART_POINTS)
    tops = bases + axes * heights[:, None]
    sparse_trunk = None if trunk is None else trunk[:: max(1, len(trunk) // (4 * MAX_PART_POINTS))]
    seeds = _seeds(index.points, sparse_trunk, bases, trunk_foot)
    order = np.argsort(_scores(coarse, bases, tops, seeds), kind="stable")
    best: tuple | None = None
    for rot, t in [seeds[k] for k in order[:REFINE_SEEDS]]:
        rot, t, rows, cols, total = _refine(index, bases, tops, rot, t)
        reg = Registration(rot, t, {int(r): int(c) for r, c in zip(rows, cols)})
        base_err, angle_err = _errors(reg, index, bases, axes)
        inliers = int(((base_err <= MATCH_BASE_M) & (angle_err <= MATCH_ANGLE_DEG)).sum())
        key = (inliers, -total)
        if best is None or key > best[0]:
            best = (key, reg, base_err, angle_err)
    assert best is not None
    (inliers, _), reg, base_err, angle_err = best
    need = max(3, int(np.ceil(MATCH_FRACTION * len(bases))))
    reason = (f"{inliers} of {len(bases)} cylinders within {MATCH_BASE_M * 100:.1f} cm and {MATCH_ANGLE_DEG:.0f} deg "
              f"of a part, {need} needed; median base distance {np.median(base_err) * 100:.1f} cm")
    return replace(reg, matched=inliers >= need, reason=reason, base_error_m=base_err, angle_error_deg=angle_err)


def _errors(reg: Registration, index: _Parts, bases: np.ndarray,
            axes: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Per assigned cylinder (assignment order): distance (m) from its base to its part and the unsigned
    angle (deg) between its axis and the part's local principal axis near the base."""
    keys = list(reg.assignment)
    local_bases = (bases[keys] - reg.translation) @ reg.rotation  # into the mesh frame
    base_err, angle_err = [], []
    for i, b in zip(keys, local_bases):
        j = reg.assignment[i]
        pts = index.points[j]
        d2 = np.einsum("ij,ij->i", pts - b, pts - b)
        k = int(np.argmin(d2))
        d = float(np.sqrt(d2[k]))
        direction = reg.rotation @ local_axis(pts, pts[k])
        base_err.append(d)
        angle_err.append(np.degrees(np.arccos(min(1.0, abs(float(direction @ axes[i]))))))
    return np.array(base_err), np.array(angle_err)


def fit_trunk(trunk: np.ndarray, centers: np.ndarray) -> Registration:
    """Place a trunk mesh (k, 3), any up axis, on trunk circle centres (n, 3) bottom to top: its long axis
    onto the circles' principal axis, the centre of its foot onto the lowest circle's centre and its
    lowest point at that circle's height."""
    frame = to_z_up(up_axis(trunk))
    up = trunk @ frame.T
    mesh_axis = _line_direction(up)
    circle_axis = _line_direction(centers)
    tilt = rotation_between(mesh_axis, circle_axis)
    rot = tilt @ frame
    placed = trunk @ rot.T
    foot = _foot(placed)
    foot[2] = placed[:, 2].min()  # the mesh's lowest point at the lowest circle's height
    return Registration(rot, centers[0] - foot)


def _line_direction(points: np.ndarray) -> np.ndarray:
    """(3,) unit principal direction of points (n, 3), pointing up (+z)."""
    d = principal_direction(points)
    return d if d[2] >= 0 else -d
