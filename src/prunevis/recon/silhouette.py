"""The depth route on one camera view with its frame: a tree honest about seeing one side.

A branch seen from one side shows the camera an arc of its surface a few pixels across, so a cylinder
fitted to that arc alone comes out many times too wide. Here the topology comes from the frame's tree
mask, with the image route's rules (``stereo.pipeline.process``: centre line, junctions, short shoots;
``stereo.treebuild.build_tree``: a lateral grown through the crossings along its aligned continuation,
secondary shoots in the part they grow from, taper, no branch wider than the trunk where it joins), and
the geometry of every key point from the cloud's points across the branch there (``cross_sections``):

- the silhouette radius: the mask's half-width in pixels x depth / focal length (about 0.6 mm a pixel at
  1.5 m here), standard error half a pixel;
- the arc: a circle fitted to the points in the cross-section (lateral offset, depth), its radius's
  standard error from the fit's covariance; rejected when its centre is not behind the surface;
- the depth profile: with the combined radius r, the axis depth is the median of z_i + sqrt(r^2 - x_i^2)
  over the points (each on the near half of a circle about the axis).

The radius is the inverse-variance mean of the silhouette and arc radii: across a branch 8 px wide the depth
noise leaves the arc worthless and the silhouette decides; across the trunk (50 px) the arc counts. A key
point without points of the cloud near it keeps the image route's values (the nearest depth + the radius).
"""

from __future__ import annotations

from dataclasses import dataclass, replace
from typing import TYPE_CHECKING

import numpy as np

from .frame_fit import Pinhole

if TYPE_CHECKING:
    from ..stereo.fitting import FittedPiece

MIN_POINTS = 4  # fewer cloud points across a key point: no section, the image route's values stay
MIN_ARC_POINTS = 12
SILHOUETTE_SIGMA_PX = 0.5


@dataclass(frozen=True, eq=False)
class Sections:
    """Per key point (k,): radius_m (combined), axis_depth_m (depth profile; NaN without points),
    silhouette_m, arc_m and arc_sigma_m (NaN where no arc was accepted), points (cloud points used)."""

    radius_m: np.ndarray
    axis_depth_m: np.ndarray
    silhouette_m: np.ndarray
    arc_m: np.ndarray
    arc_sigma_m: np.ndarray
    points: np.ndarray


def project(points: np.ndarray, camera: Pinhole) -> np.ndarray:
    """(k, 2) pixel (col, row) of camera-frame points (k, 3) metres, z > 0."""
    return np.column_stack([camera.fx * points[:, 0] / points[:, 2] + camera.cx,
                            camera.fy * points[:, 1] / points[:, 2] + camera.cy])


def cloud_depth(points: np.ndarray, camera: Pinhole) -> np.ndarray:
    """(height, width) depth (m, along the optical axis) of sensor-frame points (n, 3) metres, each at
    its nearest pixel, the nearest point where several fall on one; NaN where none does."""
    p = np.asarray(points, np.float64)
    p = p[np.isfinite(p).all(axis=1) & (p[:, 2] > 1e-6)]
    uv = np.rint(project(p, camera)).astype(np.int64) if len(p) else np.zeros((0, 2), np.int64)
    inside = (uv[:, 0] >= 0) & (uv[:, 0] < camera.width) & (uv[:, 1] >= 0) & (uv[:, 1] < camera.height)
    flat = np.full(camera.height * camera.width, np.inf)
    np.minimum.at(flat, uv[inside, 1] * camera.width + uv[inside, 0], p[inside, 2])
    flat[np.isinf(flat)] = np.nan
    return flat.reshape(camera.height, camera.width)


def _row_median(values: np.ndarray, valid: np.ndarray) -> np.ndarray:
    """(k,) the median of each row of ``values`` (k, m) over its ``valid`` entries (NaN where none)."""
    v = np.sort(np.where(valid, values, np.inf), axis=1)
    n = valid.sum(axis=1)
    lo, hi = np.maximum((n - 1) // 2, 0), np.maximum(n // 2, 0)
    rows = np.arange(len(v))
    return np.where(n > 0, 0.5 * (v[rows, lo] + v[rows, hi]), np.nan)


def _gram(a: np.ndarray) -> np.ndarray:
    """(k, 3, 3) a^T a of each (m, 3) row block of ``a`` (k, m, 3)."""
    return np.matmul(a.transpose(0, 2, 1), a)


def _project(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """(k, 3) a^T b of each block of ``a`` (k, m, 3) and ``b`` (k, m)."""
    return np.matmul(a.transpose(0, 2, 1), b[:, :, None])[:, :, 0]


def _ridged(m: np.ndarray) -> np.ndarray:
    """(k, 3, 3) symmetric ``m`` with 1e-12 of its trace (at least 1e-300) added on the diagonal: never singular."""
    trace = np.trace(m, axis1=1, axis2=2)
    return m + np.maximum(1e-12 * trace, 1e-300)[:, None, None] * np.eye(3)


def _solve(m: np.ndarray, b: np.ndarray) -> np.ndarray:
    """(k, 3) solutions of the (k, 3, 3) normal equations m x = b (k, 3), ridged (``_ridged``)."""
    return np.linalg.solve(_ridged(m), b[:, :, None])[:, :, 0]


def _arcs(x: np.ndarray, z: np.ndarray, w: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Circles through the points (x, z) (k, m) metres where the weight w (k, m) is 1, one per row: (centre
    depth, radius, radius standard error), each (k,): the algebraic fit, then three Gauss-Newton steps on the
    geometric distance. The standard error is the covariance's, but at least one point's residual: the depth
    noise of neighbouring pixels is not independent (millimetre steps, the sensor's smoothing)."""
    n = np.maximum(w.sum(axis=1), 1.0)
    mx, mz = (w * x).sum(axis=1) / n, (w * z).sum(axis=1) / n
    u, v = (x - mx[:, None]) * w, (z - mz[:, None]) * w
    a = np.stack([u, v, w], axis=2)
    sol = _solve(_gram(a), _project(a, (u * u + v * v) * w))
    c = np.column_stack([sol[:, 0] / 2, sol[:, 1] / 2,
                         np.sqrt(np.maximum(sol[:, 2] + sol[:, 0] ** 2 / 4 + sol[:, 1] ** 2 / 4, 0.0))])
    for last in (False, False, False, True):
        du, dv = u - c[:, :1] * w, v - c[:, 1:2] * w
        d = np.maximum(np.hypot(du, dv), 1e-12)
        jac = np.stack([-du / d, -dv / d, -w], axis=2)
        resid = (d - c[:, 2:]) * w
        normal = _gram(jac)
        if last:
            break
        c = c + _solve(normal, -_project(jac, resid))
    noise = (resid * resid).sum(axis=1) / np.maximum(n - 3.0, 1.0)
    var = np.linalg.inv(_ridged(normal))[:, 2, 2] * noise
    return c[:, 1] + mz, c[:, 2], np.sqrt(np.maximum(var, noise))


def cross_sections(centre_px: np.ndarray, tangent: np.ndarray, radius_px: np.ndarray, depth: np.ndarray,
                   mask: np.ndarray, camera: Pinhole) -> Sections:
    """The one-sided sections at key points: centre_px (k, 2) float (col, row), tangent (k, 2) unit image
    direction (col, row) of the centre line there, radius_px (k,) the distance transform's half-width there;
    depth (h, w) metres (NaN: none), the cloud's (``cloud_depth``); mask (h, w) bool. The silhouette's
    half-width is ``mask_half_widths``'. Points are the mask pixels with depth within the half-width + 1 px
    across and max(2, half-width) px along the key point, within 2 radii + 1 cm of their median depth (another
    branch crossing in front or behind is not this one's surface). Key points of one window size at once."""
    k = len(centre_px)
    out = {name: np.full(k, np.nan) for name in ("radius", "axis", "sil", "arc", "sigma")}
    used = np.zeros(k, np.int64)
    f = 0.5 * (camera.fx + camera.fy)
    h, w = depth.shape
    half = mask_half_widths(mask, centre_px, tangent, np.asarray(radius_px, float))
    reach = np.ceil(half + 2.0).astype(np.int64)
    for size in np.unique(reach):
        idx = np.flatnonzero(reach == size)
        dr, dc = (g.ravel() for g in np.mgrid[-size:size + 1, -size:size + 1])
        r0, c0 = np.rint(centre_px[idx, 1]).astype(np.int64), np.rint(centre_px[idx, 0]).astype(np.int64)
        rows, cols = r0[:, None] + dr[None], c0[:, None] + dc[None]
        inside = (rows >= 0) & (rows < h) & (cols >= 0) & (cols < w)
        rows, cols = np.clip(rows, 0, h - 1), np.clip(cols, 0, w - 1)
        z = np.where(inside & mask[rows, cols], depth[rows, cols], np.nan)
        ddc, ddr = cols - centre_px[idx, :1], rows - centre_px[idx, 1:]
        tx, ty = tangent[idx, :1], tangent[idx, 1:]
        along, across = ddc * tx + ddr * ty, ddr * tx - ddc * ty
        hb = half[idx, None]
        near = np.isfinite(z) & (np.abs(across) <= hb + 1.0) & (np.abs(along) <= np.maximum(2.0, hb))
        enough = near.sum(axis=1) >= MIN_POINTS
        if not enough.any():
            continue
        idx, z, near, across, hb = idx[enough], z[enough], near[enough], across[enough], hb[enough, 0]
        surface = _row_median(z, near)
        sil = np.maximum(hb, 0.5) * surface / f
        keep = near & (np.abs(z - surface[:, None]) <= 2.0 * sil[:, None] + 0.01)
        count = keep.sum(axis=1)
        x = np.where(keep, across * z / f, 0.0)
        fit = count >= MIN_ARC_POINTS  # arcs only where there are points enough for one
        centre_z, arc_r, arc_sigma = (np.full(len(idx), np.nan) for _ in range(3))
        if fit.any():
            centre_z[fit], arc_r[fit], arc_sigma[fit] = _arcs(x[fit], np.where(keep, z, 0.0)[fit],
                                                              keep[fit].astype(float))
        sigma_sil = SILHOUETTE_SIGMA_PX * surface / f
        with np.errstate(invalid="ignore"):
            agree = np.abs(arc_r - sil) <= 3.0 * np.hypot(arc_sigma, sigma_sil)
            behind = centre_z > np.where(keep, z, np.inf).min(axis=1)
            arc_ok = fit & np.isfinite(arc_r) & behind & agree & (arc_sigma > 0)
        wa = np.where(arc_ok, 1.0 / np.where(arc_ok, arc_sigma, 1.0) ** 2, 0.0)
        radius = (sil / sigma_sil**2 + np.where(arc_ok, arc_r, 0.0) * wa) / (1.0 / sigma_sil**2 + wa)
        lift = np.sqrt(np.maximum(radius[:, None] ** 2 - x * x, 0.0))
        axis = _row_median(z + lift, keep)
        good = count >= MIN_POINTS
        sel = idx[good]
        out["radius"][sel], out["sil"][sel], out["axis"][sel] = radius[good], sil[good], axis[good]
        out["arc"][sel] = np.where(arc_ok, arc_r, np.nan)[good]
        out["sigma"][sel] = np.where(arc_ok, arc_sigma, np.nan)[good]
        used[sel] = count[good]
    return Sections(out["radius"], out["axis"], out["sil"], out["arc"], out["sigma"], used)


def mask_half_widths(mask: np.ndarray, centre: np.ndarray, tangent: np.ndarray, guess_px: np.ndarray) -> np.ndarray:
    """(k,) half the mask's width (px) across the centre line at ``centre`` (k, 2) (col, row), direction
    ``tangent`` (k, 2): the median over five cuts at -1, -1/2, 0, 1/2 and 1 half-widths (at least a pixel)
    along the line (those whose centre is in the mask, and no wider than 1.5 x the narrowest: next to a
    junction a cut runs along the parent) of the run of mask pixels across each, sampled every half pixel
    out to 3 ``guess_px`` + 3 (the distance transform's half-width). At a piece's end, where the distance
    transform shrinks towards the tip or the mask's edge, the cuts still inside measure the width."""
    h, w = mask.shape
    step = 0.5
    out = np.asarray(guess_px, float).copy()

    def inside(pts: np.ndarray) -> np.ndarray:
        c, r = np.rint(pts[..., 0]).astype(np.int64), np.rint(pts[..., 1]).astype(np.int64)
        ok = (c >= 0) & (c < w) & (r >= 0) & (r < h)
        return ok & mask[np.clip(r, 0, h - 1), np.clip(c, 0, w - 1)]

    limit = np.ceil((3.0 * out + 3.0) / step).astype(np.int64)
    for n in np.unique(limit):
        idx = np.flatnonzero(limit == n)
        t, g = tangent[idx], np.maximum(out[idx], 1.0)
        normal = np.column_stack([-t[:, 1], t[:, 0]])
        base = centre[idx, None] + (g[:, None] * np.array([-1.0, -0.5, 0.0, 0.5, 1.0]))[..., None] * t[:, None]
        cuts = inside(base)  # (k, 5)
        offsets = step * np.arange(1, n + 1)
        width = np.ones(cuts.shape)
        for sign in (1.0, -1.0):
            ok = inside(base[:, :, None] + sign * offsets[None, None, :, None] * normal[:, None, None])
            width += step * np.where(ok.all(axis=2), n, np.argmin(ok, axis=2))
        some = cuts.any(axis=1)
        if some.any():  # a cut near a junction runs along the parent: only cuts up to 1.5 x the narrowest
            narrow = np.where(cuts, width, np.inf).min(axis=1, keepdims=True)
            across = cuts & (width <= 1.5 * narrow)
            out[idx[some]] = _row_median(width[some], across[some]) / 2.0
    return out


def _tangents(px: np.ndarray) -> np.ndarray:
    """(k, 2) unit directions of a polyline (k, 2): central differences, one-sided at the ends."""
    if len(px) < 2:
        return np.tile([1.0, 0.0], (len(px), 1))
    d = np.gradient(px, axis=0)
    n = np.linalg.norm(d, axis=1, keepdims=True)
    return np.where(n > 1e-9, d / np.maximum(n, 1e-9), [1.0, 0.0])


def one_sided_pieces(fitted: list[FittedPiece], depth: np.ndarray, mask: np.ndarray, camera: Pinhole
                     ) -> tuple[list[FittedPiece], Sections]:
    """``stereo.fitting.FittedPiece`` s (camera frame) with their key points and radii from ``cross_sections``
    where the cloud has points across them (all key points at once), and the sections of every key point."""
    keys = [np.asarray(p.key_points, np.float64) for p in fitted]
    radii = [np.asarray(p.key_radii, np.float64) for p in fitted]
    px = [project(k, camera) for k in keys]
    f = 0.5 * (camera.fx + camera.fy)
    radius_px = [r * f / np.maximum(k[:, 2] - r, 1e-6) for k, r in zip(keys, radii)]
    if not fitted:
        return [], cross_sections(np.zeros((0, 2)), np.zeros((0, 2)), np.zeros(0), depth, mask, camera)
    sec = cross_sections(np.concatenate(px), np.concatenate([_tangents(p) for p in px]), np.concatenate(radius_px),
                         depth, mask, camera)
    out, start = [], 0
    for p, k, r, uv in zip(fitted, keys, radii, px):
        stop = start + len(k)
        ok = np.isfinite(sec.radius_m[start:stop])
        new_r = np.where(ok, sec.radius_m[start:stop], r)
        z = np.where(ok, sec.axis_depth_m[start:stop], k[:, 2])
        points = np.column_stack([(uv[:, 0] - camera.cx) * z / camera.fx, (uv[:, 1] - camera.cy) * z / camera.fy, z])
        out.append(replace(p, key_points=points, key_radii=new_r) if ok.any() else p)
        start = stop
    return out, sec
