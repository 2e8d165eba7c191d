"""RANSAC circles and the adaptive layered-circle model (after Elfiky et al.).

A structure running along +z is cut into layers; each layer's points inside a bounding window
predicted from the neighbouring circles get a RANSAC circle, so branch points beside a trunk (or
twigs beside a branch) do not inflate it.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .config import ReconConfig

MIDDLE_SHIFT = 0.25  # own points: a window round the layer's median is tried too when it is this x r off
SMALL_WINDOW = 24  # points: below, circle hypotheses are scored without the matrix product


@dataclass(frozen=True)
class Circle2D:
    center: np.ndarray  # (2,) metres
    radius: float  # metres
    inliers: int


def _complex(xy: np.ndarray) -> np.ndarray:
    """(n,) complex x + iy of (n, 2) points (a view when they are contiguous float64)."""
    xy = np.ascontiguousarray(xy, dtype=np.float64)
    return xy.view(np.complex128)[:, 0] if len(xy) else np.zeros(0, np.complex128)


def _circumcircles(a: np.ndarray, b: np.ndarray, c: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """``circumcircles`` of complex points a, b, c (k,): centres (k,) complex, radii (k,) (NaN for
    collinear triples). Relative to a: u = i (|c-a|^2 (b-a) - |b-a|^2 (c-a)) / (2 Im(conj(b-a) (c-a)))."""
    ba, ca = b - a, c - a
    d = 2.0 * (ba.conjugate() * ca).imag
    bb, cc = ba.real * ba.real + ba.imag * ba.imag, ca.real * ca.real + ca.imag * ca.imag
    with np.errstate(divide="ignore", invalid="ignore"):
        u = (cc * ba - bb * ca) * (1j / d)
    radii = np.abs(u)
    radii[np.abs(d) < 1e-12] = np.nan
    return a + u, radii


def circumcircles(a: np.ndarray, b: np.ndarray, c: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Circles through point triples. a, b, c : (k, 2). Returns centres (k, 2) and radii (k,)
    (NaN for collinear triples)."""
    centers, radii = _circumcircles(_complex(a), _complex(b), _complex(c))
    return np.column_stack([centers.real, centers.imag]), radii


def _refine(z: np.ndarray, c: complex, r: float, iterations: int, prior: tuple[complex, float, float] | None
            ) -> tuple[complex, float]:
    """``refine_circle`` on complex points z (n,) from centre c: Gauss-Newton on the geometric distance."""
    pc, pr, w = prior if prior is not None else (0j, 0.0, 0.0)
    rows = np.ones((4, len(z)))  # ux, uy, 1, residual: the Jacobian's columns (negated) and the residuals
    unit = rows[:2].T  # (n, 2) view: the unit vectors from the centre, written as complex below
    dz, dist = np.empty_like(z), np.empty(len(z))  # reused by every step
    flat = dz.view(np.float64).reshape(-1, 2)
    for _ in range(iterations):
        np.subtract(z, c, out=dz)
        np.abs(dz, out=dist)
        np.maximum(dist, 1e-12, out=dist)
        np.divide(dz, dist, out=dz)
        unit[:] = flat
        np.subtract(dist, r, out=rows[3])
        # normal equations of the Jacobian [-ux, -uy, -1]: a 3x3 solve, not a least-squares one on n x 3
        (a, b, d, e), (_, f, g, h), (_, _, k, m) = (rows[:3] @ rows.T).tolist()
        step = _solve3(a + w, b, d, f + w, g, k + w, e - w * (c.real - pc.real), h - w * (c.imag - pc.imag),
                       m - w * (r - pr))
        c += complex(step[0], step[1])
        r += step[2]
        if max(abs(step[0]), abs(step[1]), abs(step[2])) < 1e-7:
            break
    return c, abs(r)


def _solve3(a: float, b: float, d: float, f: float, g: float, k: float,
            p: float, q: float, s: float) -> tuple[float, float, float]:
    """x with [[a, b, d], [b, f, g], [d, g, k]] x = (p, q, s) (symmetric; Cramer's rule; the least-norm
    solution when singular)."""
    c0, c1, c2 = f * k - g * g, d * g - b * k, b * g - d * f
    det = a * c0 + b * c1 + d * c2
    if det == 0.0 or not np.isfinite(det):
        m = np.array([[a, b, d], [b, f, g], [d, g, k]])
        x = np.linalg.lstsq(m, np.array([p, q, s]), rcond=None)[0]
        return float(x[0]), float(x[1]), float(x[2])
    return ((c0 * p + c1 * q + c2 * s) / det, (c1 * p + (a * k - d * d) * q + (b * d - a * g) * s) / det,
            (c2 * p + (b * d - a * g) * q + (a * f - b * b) * s) / det)


def refine_circle(xy: np.ndarray, center: np.ndarray, radius: float, iterations: int = 10,
                  prior: tuple[np.ndarray, float, float] | None = None) -> tuple[np.ndarray, float]:
    """Geometric least-squares circle (Gauss-Newton) from a start. xy : (n, 2) metres.

    ``prior`` = (centre (2,), radius, weight): the fit is pulled towards that circle as if ``weight``
    points said so (it steadies half rings of a few noisy points).
    """
    pc = None if prior is None else (complex(prior[0][0], prior[0][1]), float(prior[1]), float(prior[2]))
    c, r = _refine(_complex(xy), complex(center[0], center[1]), float(radius), iterations, pc)
    return np.array([c.real, c.imag]), r


def _inlier_counts(z: np.ndarray, centers: np.ndarray, radii: np.ndarray, inlier_m: float) -> np.ndarray:
    """(k,) how many of the points z (n,) lie within ``inlier_m`` of each circle (centres (k,), radii (k,)):
    | |z - c| - r | < t. For more than a few dozen points the squared distances (k, n) are one matrix
    product, about the first point (no cancellation within a window), and compared squared:
    |d2 - m| < h with (m, h) = (r^2 + t^2, 2 r t), swapped when r < t (no inner bound then)."""
    if len(z) < SMALL_WINDOW:  # a few array operations beat the matrix product's set-up
        dist = np.abs(z[None, :] - centers[:, None])
        dist -= radii[:, None]
        return np.count_nonzero(np.abs(dist, out=dist) < inlier_m, axis=1)
    zs, cs = z - z[0], centers - z[0]
    d2 = cs.view(np.float64).reshape(-1, 2) @ zs.view(np.float64).reshape(-1, 2).T
    d2 *= -2.0
    d2 += (zs.real * zs.real + zs.imag * zs.imag)[None, :]
    outer, inner = radii * radii + inlier_m * inlier_m, 2.0 * inlier_m * radii
    mid = np.where(radii >= inlier_m, outer, inner)
    d2 += (cs.real * cs.real + cs.imag * cs.imag - mid)[:, None]
    return np.count_nonzero(np.abs(d2, out=d2) < (outer + inner - mid)[:, None], axis=1)


def _ransac(z: np.ndarray, rng: np.random.Generator, iterations: int, inlier_m: float,
            radius_range: tuple[float, float], prior: tuple[complex, float, float] | None
            ) -> tuple[complex, float, int] | None:
    """``ransac_circle`` on complex points z (n,): (centre, radius, inlier count) or None."""
    n = len(z)
    if n < 5:
        return None
    p = z[rng.integers(0, n, size=(iterations, 3))]
    centers, radii = _circumcircles(p[:, 0], p[:, 1], p[:, 2])
    ok = (radii >= radius_range[0]) & (radii <= radius_range[1])  # NaN (collinear) fails both
    if not ok.all():
        if not ok.any():
            return None
        centers, radii = centers[ok], radii[ok]
    score = _inlier_counts(z, centers, radii, inlier_m).astype(np.float64)
    if prior is not None:
        pc, pr, w = prior
        score -= w * (((radii - pr) / pr) ** 2 + (np.abs(centers - pc) / pr) ** 2)
    best = int(np.argmax(score))
    c0, r0 = complex(centers[best]), float(radii[best])
    inl = np.abs(np.abs(z - c0) - r0) < inlier_m
    if np.count_nonzero(inl) < 3:
        return None
    c, r = _refine(z[inl], c0, r0, 10, None if prior is None else (prior[0], prior[1],
                                                                   prior[2] * (inlier_m / prior[1]) ** 2))
    if not (radius_range[0] <= r <= radius_range[1]) or not (np.isfinite(c.real) and np.isfinite(c.imag)):
        c, r = c0, r0
    return c, r, int(np.count_nonzero(np.abs(np.abs(z - c) - r) < inlier_m))


def ransac_circle(xy: np.ndarray, rng: np.random.Generator, iterations: int = 200, inlier_m: float = 0.003,
                  radius_range: tuple[float, float] = (0.001, 0.5),
                  prior: tuple[np.ndarray, float, float] | None = None) -> Circle2D | None:
    """Best circle through (n, 2) points: ``iterations`` random triples, scored by points within
    ``inlier_m`` of the circle, refined on the inliers. With a ``prior`` (centre, radius, weight) the
    score loses ``weight`` x the squared relative distance from the prior and the refinement is
    pulled towards it. None when fewer than 5 points or no triple gives a radius inside
    ``radius_range`` (metres)."""
    pc = None if prior is None else (complex(prior[0][0], prior[0][1]), float(prior[1]), float(prior[2]))
    found = _ransac(_complex(xy), rng, iterations, inlier_m, radius_range, pc)
    if found is None:
        return None
    c, r, count = found
    return Circle2D(np.array([c.real, c.imag]), r, count)


@dataclass(frozen=True)
class LayeredCircles:
    """centers : (m, 3) metres (z = layer middle); radii : (m,) metres; point_counts : (m,) window sizes."""

    centers: np.ndarray
    radii: np.ndarray
    point_counts: np.ndarray


def running_median(values: np.ndarray, width: int) -> np.ndarray:
    """Running median of odd ``width`` (edges use the available neighbours): np.nanmedian over the windows of
    the values padded with NaN, to the bit, without its masked-array cost (whole windows by one partition,
    the few shorter ones at the ends one by one)."""
    if width <= 1 or len(values) < 3:
        return values.copy()
    half, v = width // 2, np.asarray(values, dtype=np.float64)
    n = len(v)
    out = np.empty(n)
    if n > 2 * half:  # whole windows: their middle value
        windows = np.lib.stride_tricks.sliding_window_view(v, 2 * half + 1)
        out[half:n - half] = np.partition(windows, half, axis=1)[:, half]
    for i in [i for i in range(n) if i < half or i >= n - half]:  # at the ends a shorter window: an end value
        out[i] = median_of_few(v[max(i - half, 0):i + half + 1].tolist())  # is not repeated
    return out


def _predict(centers: list[tuple[complex, float]], z: float, span: int = 6) -> complex:
    """Centre (x + iy) expected at height ``z``: a straight line through the last ``span`` (centre, height)
    pairs, the least-squares line of np.polyfit degree 1 (a handful of floats: plain Python is quicker)."""
    last = centers[-span:]
    if len(last) < 3:
        return last[-1][0]
    top = last[-1][1]
    zz = [h - top for _, h in last]
    cc = [c for c, _ in last]
    zm = sum(zz) / len(zz)
    mean = sum(cc) / len(cc)
    num, den = 0j, 0.0
    for h, c in zip(zz, cc):
        num += (h - zm) * (c - mean)
        den += (h - zm) * (h - zm)
    return mean + num / den * (z - top - zm)


def median_of_few(values: list[float]) -> float:
    """np.median of a few floats."""
    v = sorted(values)
    h = len(v) // 2
    return v[h] if len(v) % 2 else 0.5 * (v[h - 1] + v[h])


def grows(stack: LayeredCircles, cfg: ReconConfig) -> bool:
    """Whether a stack's radius anywhere exceeds ``1 + cfg.trunk_growth`` x the narrowest of the
    ``cfg.trunk_growth_m`` below it: a trunk does not thicken upwards, so that is a branch running
    beside it, taken into the circles of those layers."""
    z, r = stack.centers[:, 2], stack.radii
    for i in range(1, len(r)):
        below = r[(z < z[i]) & (z >= z[i] - cfg.trunk_growth_m)]
        if len(below) and r[i] > (1 + cfg.trunk_growth) * below.min():
            return True
    return False


def layered_circles(points: np.ndarray, cfg: ReconConfig, rng: np.random.Generator, layer_m: float,
                    z_start: float, start_center: np.ndarray, start_radius: float,
                    max_radius: float = 0.3, trusted_start: bool = False, own_points: bool = False,
                    limit_growth: bool = False) -> LayeredCircles:
    """Stack circles up +z through ``points`` (n, 3) from ``z_start`` in layers of ``layer_m``.

    The first window is centred on ``start_center`` (2,) with radius scaled from ``start_radius``; each
    next window is predicted from the accepted circles below (centre on a line through the last six,
    radius the median of the last three). A circle whose radius jumps by more than ``cfg.radius_jump``
    from that median, or whose centre is more than ``cfg.centre_jump`` radii from the prediction, is
    rejected; ``cfg.max_missed_layers`` rejections in a
    row, or running out of points, end the stack. With ``trusted_start`` (the start circle was fitted
    to the structure's own points) the first circle is held to it as the later ones are to their
    predictions. No circle is narrower than the inlier distance (a clump of noise fits any tiny circle);
    with ``limit_growth`` none is wider than ``1 + cfg.trunk_growth`` x the narrowest radius (median of
    three) of the ``cfg.trunk_growth_m`` below it (``grows``). With ``own_points`` (the points are the
    structure's own, as a trunk's leader is) a layer whose median point lies off the prediction is also
    tried in a window round that median, and the circle with more inliers is kept: where the trunk goes
    on from a fork its axis steps sideways onto the stem that continues it, and a window carried straight
    on would hold that stem's arc and its sibling's.
    """
    order = np.argsort(points[:, 2], kind="stable")
    z = points[order, 2]
    xy = _complex(points[order, :2])
    centers: list[tuple[complex, float]] = []
    radii: list[float] = []
    counts: list[int] = []
    below: list[tuple[float, float]] = []  # (height, median radius) of the accepted layers
    ref_c, ref_r = complex(start_center[0], start_center[1]), float(start_radius)
    missed = 0
    z_top = float(z[-1]) if len(z) else z_start
    z0 = z_start
    while z0 < z_top and missed <= cfg.max_missed_layers:
        lo, hi = np.searchsorted(z, [z0, z0 + layer_m]).tolist()
        z0 += layer_m
        slab = xy[lo:hi]
        pred = _predict(centers, z0 - 0.5 * layer_m) if centers else ref_c
        window_r = cfg.window_radius_factor * ref_r + cfg.window_margin_m
        held = bool(centers) or trusted_start
        lo_r = ref_r * (1 - cfg.radius_jump) if held else 0.001
        hi_r = min(ref_r * (1 + cfg.radius_jump), max_radius) if held else max_radius
        narrowest = [r for h, r in below if h >= z0 - 0.5 * layer_m - cfg.trunk_growth_m] if limit_growth else []
        if narrowest:
            hi_r = min(hi_r, (1 + cfg.trunk_growth) * min(narrowest))
        lo_r = max(lo_r, 0.001, min(cfg.circle_inlier_m, 0.5 * hi_r))
        guesses = [pred]
        if own_points and centers and len(slab) >= 5:  # also round the layer's middle: the stem a fork goes on in
            middle = complex(np.median(slab.real), np.median(slab.imag))
            if abs(middle - pred) > MIDDLE_SHIFT * ref_r:
                guesses.append(middle)
        circle, good, win = None, False, slab[:0]
        for guess in guesses:
            w = slab[np.abs(slab - guess) < window_r]
            prior = (guess, ref_r, cfg.prior_weight) if held and cfg.prior_weight > 0 else None
            c = _ransac(w, rng, cfg.ransac_iterations, cfg.circle_inlier_m, (lo_r, hi_r), prior)
            ok = c is not None and c[2] >= max(5, 0.3 * len(w))
            if ok and abs(c[0] - guess) > cfg.centre_jump * ref_r + 0.5 * cfg.window_margin_m:
                ok = False
            if ok and (not good or c[2] > circle[2]):
                circle, good, win = c, True, w
        if not good:
            missed += 1 if centers else 0  # nothing yet: keep climbing to the first good layer
            continue
        missed = 0
        centers.append((circle[0], z0 - 0.5 * layer_m))
        radii.append(circle[1])
        counts.append(len(win))
        ref_r = median_of_few(radii[-3:])
        below.append((z0 - 0.5 * layer_m, ref_r))
    if not centers:
        return LayeredCircles(np.zeros((0, 3)), np.zeros(0), np.zeros(0, np.int64))
    r = running_median(np.asarray(radii), cfg.radius_median)
    xyz = np.array([(c.real, c.imag, h) for c, h in centers])
    return LayeredCircles(xyz, r, np.asarray(counts))
