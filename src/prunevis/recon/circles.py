"""RANSAC circles and the adaptive layered-circle model (after Elfiky et al.).

A structure running along +z is cut into layers; each layer's points inside a bounding window
predicted from the neighbouring circles get a RANSAC circle, so branch points beside a trunk (or
twigs beside a branch) do not inflate it.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .config import ReconConfig


@dataclass(frozen=True)
class Circle2D:
    center: np.ndarray  # (2,) metres
    radius: float  # metres
    inliers: int


def circumcircles(a: np.ndarray, b: np.ndarray, c: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Circles through point triples. a, b, c : (k, 2). Returns centres (k, 2) and radii (k,)
    (NaN for collinear triples)."""
    d = 2.0 * (a[:, 0] * (b[:, 1] - c[:, 1]) + b[:, 0] * (c[:, 1] - a[:, 1]) + c[:, 0] * (a[:, 1] - b[:, 1]))
    sa, sb, sc = (a**2).sum(1), (b**2).sum(1), (c**2).sum(1)
    with np.errstate(divide="ignore", invalid="ignore"):
        ux = (sa * (b[:, 1] - c[:, 1]) + sb * (c[:, 1] - a[:, 1]) + sc * (a[:, 1] - b[:, 1])) / d
        uy = (sa * (c[:, 0] - b[:, 0]) + sb * (a[:, 0] - c[:, 0]) + sc * (b[:, 0] - a[:, 0])) / d
    centers = np.column_stack([ux, uy])
    radii = np.linalg.norm(a - centers, axis=1)
    bad = np.abs(d) < 1e-12
    radii[bad] = np.nan
    return centers, radii


def _solve3(a: float, b: float, d: float, f: float, g: float, k: float,
            p: float, q: float, s: float) -> np.ndarray:
    """(3,) x with [[a, b, d], [b, f, g], [d, g, k]] x = (p, q, s) (symmetric; Cramer's rule; the least-norm
    solution when singular)."""
    c0, c1, c2 = f * k - g * g, d * g - b * k, b * g - d * f
    det = a * c0 + b * c1 + d * c2
    if det == 0.0 or not np.isfinite(det):
        m = np.array([[a, b, d], [b, f, g], [d, g, k]])
        return np.linalg.lstsq(m, np.array([p, q, s]), rcond=None)[0]
    return np.array([c0 * p + c1 * q + c2 * s, c1 * p + (a * k - d * d) * q + (b * d - a * g) * s,
                     c2 * p + (b * d - a * g) * q + (a * f - b * b) * s]) / det


def refine_circle(xy: np.ndarray, center: np.ndarray, radius: float, iterations: int = 10,
                  prior: tuple[np.ndarray, float, float] | None = None) -> tuple[np.ndarray, float]:
    """Geometric least-squares circle (Gauss-Newton) from a start. xy : (n, 2) metres.

    ``prior`` = (centre (2,), radius, weight): the fit is pulled towards that circle as if ``weight``
    points said so (it steadies half rings of a few noisy points).
    """
    c = np.asarray(center, dtype=np.float64).copy()
    r = float(radius)
    x, y = xy[:, 0], xy[:, 1]
    pc, pr, w = prior if prior is not None else (np.zeros(2), 0.0, 0.0)
    rows = np.ones((4, len(xy)))  # ux, uy, 1, residual: the Jacobian's columns (negated) and the residuals
    for _ in range(iterations):
        dx, dy = x - c[0], y - c[1]
        dist = np.maximum(np.sqrt(dx * dx + dy * dy), 1e-12)
        np.divide(dx, dist, out=rows[0])
        np.divide(dy, dist, out=rows[1])
        np.subtract(dist, r, out=rows[3])
        # normal equations of the Jacobian [-ux, -uy, -1]: a 3x3 solve, not a least-squares one on n x 3
        (a, b, d, e), (_, f, g, h), (_, _, k, m) = (rows[:3] @ rows.T).tolist()
        step = _solve3(a + w, b, d, f + w, g, k + w, e - w * (c[0] - pc[0]), h - w * (c[1] - pc[1]), m - w * (r - pr))
        c += step[:2]
        r += step[2]
        if max(abs(step[0]), abs(step[1]), abs(step[2])) < 1e-7:
            break
    return c, abs(r)


def ransac_circle(xy: np.ndarray, rng: np.random.Generator, iterations: int = 200, inlier_m: float = 0.003,
                  radius_range: tuple[float, float] = (0.001, 0.5),
                  prior: tuple[np.ndarray, float, float] | None = None) -> Circle2D | None:
    """Best circle through (n, 2) points: ``iterations`` random triples, scored by points within
    ``inlier_m`` of the circle, refined on the inliers. With a ``prior`` (centre, radius, weight) the
    score loses ``weight`` x the squared relative distance from the prior and the refinement is
    pulled towards it. None when fewer than 5 points or no triple gives a radius inside
    ``radius_range`` (metres)."""
    n = len(xy)
    if n < 5:
        return None
    idx = rng.integers(0, n, size=(iterations, 3))
    centers, radii = circumcircles(xy[idx[:, 0]], xy[idx[:, 1]], xy[idx[:, 2]])
    ok = np.isfinite(radii) & (radii >= radius_range[0]) & (radii <= radius_range[1])
    if not ok.any():
        return None
    centers, radii = centers[ok], radii[ok]
    dx = xy[None, :, 0] - centers[:, 0, None]
    dy = xy[None, :, 1] - centers[:, 1, None]
    dist = np.sqrt(dx * dx + dy * dy)  # (hypotheses, n)
    score = (np.abs(dist - radii[:, None]) < inlier_m).sum(axis=1).astype(np.float64)
    if prior is not None:
        pc, pr, w = prior
        score -= w * (((radii - pr) / pr) ** 2 + (np.linalg.norm(centers - pc, axis=1) / pr) ** 2)
    best = int(np.argmax(score))
    inl = np.abs(dist[best] - radii[best]) < inlier_m
    if inl.sum() < 3:
        return None
    c, r = refine_circle(xy[inl], centers[best], float(radii[best]), prior=None if prior is None else (
        prior[0], prior[1], prior[2] * (inlier_m / prior[1]) ** 2))
    if not (radius_range[0] <= r <= radius_range[1]) or not np.isfinite(c).all():
        c, r = centers[best], float(radii[best])
    final = np.abs(np.linalg.norm(xy - c, axis=1) - r) < inlier_m
    return Circle2D(c, r, int(final.sum()))


@dataclass(frozen=True)
class LayeredCircles:
    """centers : (m, 3) metres (z = layer middle); radii : (m,) metres; point_counts : (m,) window sizes."""

    centers: np.ndarray
    radii: np.ndarray
    point_counts: np.ndarray


def running_median(values: np.ndarray, width: int) -> np.ndarray:
    """Running median of odd ``width`` (edges use the available neighbours)."""
    if width <= 1 or len(values) < 3:
        return values.copy()
    half = width // 2
    pad = np.pad(np.asarray(values, dtype=np.float64), half, constant_values=np.nan)
    windows = np.lib.stride_tricks.sliding_window_view(pad, 2 * half + 1)
    return np.nanmedian(windows, axis=1)  # at the ends a shorter window: an end value is not repeated


def _predict(centers: list[np.ndarray], z: float, span: int = 6) -> np.ndarray:
    """(2,) centre expected at height ``z``: a straight line through the last ``span`` centres."""
    last = np.asarray(centers[-span:])
    if len(last) < 3:
        return last[-1, :2]
    zz = last[:, 2] - last[-1, 2]
    dz = zz - zz.mean()
    mean = last[:, :2].mean(axis=0)
    slope = dz @ (last[:, :2] - mean) / (dz @ dz)  # the least-squares line (np.polyfit, degree 1)
    return mean + slope * (z - last[-1, 2] - zz.mean())


def layered_circles(points: np.ndarray, cfg: ReconConfig, rng: np.random.Generator, layer_m: float,
                    z_start: float, start_center: np.ndarray, start_radius: float,
                    max_radius: float = 0.3, trusted_start: bool = False) -> LayeredCircles:
    """Stack circles up +z through ``points`` (n, 3) from ``z_start`` in layers of ``layer_m``.

    The first window is centred on ``start_center`` (2,) with radius scaled from ``start_radius``; each
    next window is predicted from the accepted circles below (centre on a line through the last six,
    radius the median of the last three). A circle whose radius jumps by more than ``cfg.radius_jump``
    from that median, or whose centre is more than ``cfg.centre_jump`` radii from the prediction, is
    rejected; ``cfg.max_missed_layers`` rejections in a
    row, or running out of points, end the stack. With ``trusted_start`` (the start circle was fitted
    to the structure's own points) the first circle is held to it as the later ones are to their
    predictions. No circle is narrower than the inlier distance (a clump of noise fits any tiny circle).
    """
    order = np.argsort(points[:, 2], kind="stable")
    pts = points[order]
    z = pts[:, 2]
    centers: list[np.ndarray] = []
    radii: list[float] = []
    counts: list[int] = []
    ref_c, ref_r = np.asarray(start_center, dtype=np.float64), float(start_radius)
    missed = 0
    z_top = float(z[-1]) if len(z) else z_start
    z0 = z_start
    while z0 < z_top and missed <= cfg.max_missed_layers:
        lo, hi = np.searchsorted(z, [z0, z0 + layer_m])
        z0 += layer_m
        slab = pts[lo:hi, :2]
        pred = _predict(centers, z0 - 0.5 * layer_m) if centers else ref_c
        window_r = cfg.window_radius_factor * ref_r + cfg.window_margin_m
        win = slab[np.linalg.norm(slab - pred, axis=1) < window_r]
        held = bool(centers) or trusted_start
        lo_r = ref_r * (1 - cfg.radius_jump) if held else 0.001
        hi_r = min(ref_r * (1 + cfg.radius_jump), max_radius) if held else max_radius
        prior = (pred, ref_r, cfg.prior_weight) if held and cfg.prior_weight > 0 else None
        lo_r = max(lo_r, 0.001, min(cfg.circle_inlier_m, 0.5 * hi_r))
        circle = ransac_circle(win, rng, cfg.ransac_iterations, cfg.circle_inlier_m, (lo_r, hi_r), prior)
        good = circle is not None and circle.inliers >= max(5, 0.3 * len(win))
        if good and np.linalg.norm(circle.center - pred) > cfg.centre_jump * ref_r + 0.5 * cfg.window_margin_m:
            good = False
        if not good:
            missed += 1 if centers else 0  # nothing yet: keep climbing to the first good layer
            continue
        missed = 0
        centers.append(np.array([circle.center[0], circle.center[1], z0 - 0.5 * layer_m]))
        radii.append(circle.radius)
        counts.append(len(win))
        ref_r = float(np.median(radii[-3:]))
    if not centers:
        return LayeredCircles(np.zeros((0, 3)), np.zeros(0), np.zeros(0, np.int64))
    r = running_median(np.asarray(radii), cfg.radius_median)
    return LayeredCircles(np.asarray(centers), r, np.asarray(counts))
