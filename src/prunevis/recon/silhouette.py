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


def _arc(x: np.ndarray, z: np.ndarray) -> tuple[float, float, float]:
    """Circle through points (x, z) (n,) metres: (centre depth, radius, radius standard error), algebraic
    fit then three Gauss-Newton steps on the geometric distance; NaN where it is degenerate."""
    mx, mz = x.mean(), z.mean()
    u, v = x - mx, z - mz
    a = np.column_stack([u, v, np.ones_like(u)])
    sol, *_ = np.linalg.lstsq(a, u * u + v * v, rcond=None)
    c = np.array([sol[0] / 2, sol[1] / 2, 0.0])
    c[2] = np.sqrt(max(sol[2] + c[0] ** 2 + c[1] ** 2, 0.0))
    for _ in range(3):
        du, dv = u - c[0], v - c[1]
        d = np.maximum(np.hypot(du, dv), 1e-12)
        jac = np.column_stack([-du / d, -dv / d, -np.ones_like(d)])
        step, *_ = np.linalg.lstsq(jac, -(d - c[2]), rcond=None)
        c += step
    du, dv = u - c[0], v - c[1]
    d = np.maximum(np.hypot(du, dv), 1e-12)
    jac = np.column_stack([-du / d, -dv / d, -np.ones_like(d)])
    resid = d - c[2]
    noise = float(resid @ resid) / max(len(x) - 3, 1)
    try:
        cov = np.linalg.inv(jac.T @ jac) * noise
    except np.linalg.LinAlgError:
        return np.nan, np.nan, np.nan
    # the depth noise of neighbouring pixels is not independent (millimetre steps, the sensor's smoothing):
    # the radius is known no better than one point's residual
    return float(c[1] + mz), float(c[2]), float(np.sqrt(max(cov[2, 2], noise)))


def cross_sections(centre_px: np.ndarray, tangent: np.ndarray, radius_px: np.ndarray, depth: np.ndarray,
                   mask: np.ndarray, camera: Pinhole) -> Sections:
    """The one-sided sections at key points: centre_px (k, 2) float (col, row), tangent (k, 2) unit image
    direction (col, row) of the centre line there, radius_px (k,) the silhouette's half-width; depth (h, w)
    metres (NaN: none), the cloud's (``cloud_depth``); mask (h, w) bool. Points are the mask pixels with depth
    within the half-width + 1 px across and max(2, half-width) px along the key point, within 2 radii + 1 cm
    of their median depth (another branch crossing in front or behind is not this one's surface)."""
    k = len(centre_px)
    out = {name: np.full(k, np.nan) for name in ("radius", "axis", "sil", "arc", "sigma")}
    used = np.zeros(k, np.int64)
    f = 0.5 * (camera.fx + camera.fy)
    h, w = depth.shape
    for i in range(k):
        half = mask_half_width(mask, centre_px[i], tangent[i], float(radius_px[i]))
        reach = int(np.ceil(half + 2.0))
        c0, r0 = int(round(centre_px[i, 0])), int(round(centre_px[i, 1]))
        rs, cs = slice(max(r0 - reach, 0), min(r0 + reach + 1, h)), slice(max(c0 - reach, 0), min(c0 + reach + 1, w))
        z = depth[rs, cs]
        ok = mask[rs, cs] & np.isfinite(z)
        if not ok.any():
            continue
        rows, cols = np.nonzero(ok)
        dc, dr = cols + cs.start - centre_px[i, 0], rows + rs.start - centre_px[i, 1]
        along = dc * tangent[i, 0] + dr * tangent[i, 1]
        across = dr * tangent[i, 0] - dc * tangent[i, 1]
        near = (np.abs(across) <= half + 1.0) & (np.abs(along) <= max(2.0, half))
        zs = z[ok][near]
        if len(zs) < MIN_POINTS:
            continue
        surface = float(np.median(zs))
        sil = max(half, 0.5) * surface / f
        keep = np.abs(zs - surface) <= 2.0 * sil + 0.01
        zs, xs = zs[keep], across[near][keep] * zs[keep] / f
        if len(zs) < MIN_POINTS:
            continue
        weight_sum = 1.0 / (SILHOUETTE_SIGMA_PX * surface / f) ** 2
        weighted = sil * weight_sum
        if len(zs) >= MIN_ARC_POINTS:
            centre_z, arc_r, arc_sigma = _arc(xs, zs)
            agree = abs(arc_r - sil) <= 3.0 * np.hypot(arc_sigma, SILHOUETTE_SIGMA_PX * surface / f)
            if np.isfinite(arc_r) and centre_z > zs.min() and agree and arc_sigma > 0:
                out["arc"][i], out["sigma"][i] = arc_r, arc_sigma
                weighted += arc_r / arc_sigma**2
                weight_sum += 1.0 / arc_sigma**2
        radius = weighted / weight_sum
        out["radius"][i], out["sil"][i] = radius, sil
        out["axis"][i] = float(np.median(zs + np.sqrt(np.maximum(radius**2 - xs**2, 0.0))))
        used[i] = len(zs)
    return Sections(out["radius"], out["axis"], out["sil"], out["arc"], out["sigma"], used)


def mask_half_width(mask: np.ndarray, centre: np.ndarray, tangent: np.ndarray, guess_px: float) -> float:
    """Half the mask's width (px) across the centre line at ``centre`` (2,) (col, row), direction ``tangent``
    (2,): the median over cuts up to a half-width either way along the line (those whose centre is in the
    mask) of the run of mask pixels across each, sampled every half pixel out to 3 ``guess_px`` + 3.
    At a piece's end, where the distance transform ``guess_px`` shrinks towards the tip or the mask's edge,
    the cuts still inside the mask measure the whole width."""
    h, w = mask.shape
    step = 0.5
    out = np.arange(step, 3.0 * guess_px + 3.0, step)
    along = np.arange(-max(1.0, guess_px), max(1.0, guess_px) + 0.5, 1.0)
    normal = np.array([-tangent[1], tangent[0]])

    def inside(pts: np.ndarray) -> np.ndarray:
        c, r = np.rint(pts[..., 0]).astype(np.int64), np.rint(pts[..., 1]).astype(np.int64)
        ok = (c >= 0) & (c < w) & (r >= 0) & (r < h)
        return ok & mask[np.clip(r, 0, h - 1), np.clip(c, 0, w - 1)]

    base = centre[None] + along[:, None] * tangent[None]
    cuts = inside(base)
    if not cuts.any():
        return guess_px
    base = base[cuts]
    runs = []
    for sign in (1.0, -1.0):
        ok = inside(base[:, None] + sign * out[None, :, None] * normal)
        first_out = np.where(ok.all(axis=1), len(out), np.argmin(ok, axis=1))
        runs.append(first_out * step)
    return float(np.median(runs[0] + runs[1] + 1.0)) / 2.0


def _tangents(px: np.ndarray) -> np.ndarray:
    """(k, 2) unit directions of a polyline (k, 2): central differences, one-sided at the ends."""
    if len(px) < 2:
        return np.tile([1.0, 0.0], (len(px), 1))
    d = np.gradient(px, axis=0)
    n = np.linalg.norm(d, axis=1, keepdims=True)
    return np.where(n > 1e-9, d / np.maximum(n, 1e-9), [1.0, 0.0])


def one_sided_piece(fitted: FittedPiece, depth: np.ndarray, mask: np.ndarray, camera: Pinhole
                    ) -> tuple[FittedPiece, Sections]:
    """A ``stereo.fitting.FittedPiece`` (camera frame) with its key points and radii from ``cross_sections``
    where the cloud has points across them, and the section figures: (piece, Sections)."""
    keys = np.asarray(fitted.key_points, np.float64)
    radii = np.asarray(fitted.key_radii, np.float64)
    px = project(keys, camera)
    surface = np.maximum(keys[:, 2] - radii, 1e-6)
    radius_px = radii * 0.5 * (camera.fx + camera.fy) / surface
    sec = cross_sections(px, _tangents(px), radius_px, depth, mask, camera)
    ok = np.isfinite(sec.radius_m)
    if not ok.any():
        return fitted, sec
    new_r = np.where(ok, sec.radius_m, radii)
    z = np.where(ok, sec.axis_depth_m, keys[:, 2])
    points = np.column_stack([(px[:, 0] - camera.cx) * z / camera.fx, (px[:, 1] - camera.cy) * z / camera.fy, z])
    return replace(fitted, key_points=points, key_radii=new_r), sec
