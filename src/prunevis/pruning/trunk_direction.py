"""The trunk direction d at branch unions (see docs/pruning.md), vectorized over (T trees, B branches).

d is the principal direction (largest-variance axis: the least-squares line) of the trunk circle centres
within ``TRUNK_DIRECTION_WINDOW_M`` in height of the union, at least the ``TRUNK_DIRECTION_MIN_CIRCLES``
nearest in height, pointing up. The synthetic ground truth is measured with it too (``synth.tree.truth_of``).
"""

from __future__ import annotations

import numpy as np

TRUNK_DIRECTION_WINDOW_M = 0.10  # d: principal direction of the trunk circle centres within +-10 cm of u_z
TRUNK_DIRECTION_MIN_CIRCLES = 3  # ... or of the 3 nearest in height where fewer fall inside
_VAR_EPS_M2 = 1e-20  # window centres spread less than this (m^2): no direction, take +z


def _principal_axis(a00: np.ndarray, a01: np.ndarray, a02: np.ndarray, a11: np.ndarray, a12: np.ndarray,
                    a22: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Unit eigenvector (x, y, z components, each the inputs' shape) of the largest eigenvalue of the
    symmetric 3x3 matrices with entries a00 .. a22, in closed form. Zero where A is a multiple of the
    identity (no principal direction). Sign arbitrary.

    lambda from the trigonometric formula; every row of adj(A - lambda I) = mu2 mu3 v v^T is a multiple of v
    (its i-th row, a cross product of two rows of A - lambda I, has length |mu2 mu3| |v_i|), so the row
    whose diagonal entry mu2 mu3 v_i^2 is largest gives v. For a trunk that is row z (one cross product);
    the other rows are worked out only where they win.
    """
    q = (a00 + a11 + a22) / 3.0
    d0, d1, d2 = a00 - q, a11 - q, a22 - q
    p = np.sqrt((d0 * d0 + d1 * d1 + d2 * d2 + 2.0 * (a01 * a01 + a02 * a02 + a12 * a12)) / 6.0)
    inv = 1.0 / np.where(p > 0.0, p, 1.0)
    det = (d0 * (d1 * d2 - a12 * a12) - a01 * (a01 * d2 - a12 * a02) + a02 * (a01 * a12 - d1 * a02)) * inv**3
    lam = q + 2.0 * p * np.cos(np.arccos(np.clip(det / 2.0, -1.0, 1.0)) / 3.0)
    m00, m11, m22 = a00 - lam, a11 - lam, a22 - lam
    adj00, adj11, adj22 = m11 * m22 - a12 * a12, m00 * m22 - a02 * a02, m00 * m11 - a01 * a01
    x, y, z = a01 * a12 - a02 * m11, a02 * a01 - m00 * a12, adj22.copy()  # row z: (row 0 of A - lambda I) x (row 1)
    other = (np.abs(adj00) > np.abs(adj22)) | (np.abs(adj11) > np.abs(adj22))
    if np.any(other):
        k = np.nonzero(other)
        b01, b02, b12, c00, c11, c22 = a01[k], a02[k], a12[k], m00[k], m11[k], m22[k]
        use_x = np.abs(adj00[k]) >= np.abs(adj11[k])
        x[k] = np.where(use_x, adj00[k], b02 * b12 - b01 * c22)  # row x: row 1 x row 2; row y: row 2 x row 0
        y[k] = np.where(use_x, b12 * b02 - b01 * c22, adj11[k])
        z[k] = np.where(use_x, b01 * b12 - c11 * b02, b02 * b01 - c00 * b12)
    length = np.sqrt(x * x + y * y + z * z)
    scale = np.where((length > 0.0) & (p > 0.0), 1.0 / np.where(length > 0.0, length, 1.0), 0.0)
    return x * scale, y * scale, z * scale


_FAR_M = 1e300  # a finite "every circle" reach: padding (at +inf) stays out


def trunk_directions(centers: np.ndarray, count: np.ndarray, union_z: np.ndarray) -> np.ndarray:
    """(T, B, 3) unit trunk direction d at each union, pointing up (+z).

    centers : (T, m, 3) m, trunk circle centres ordered by height, the first ``count`` (T,) of each row real;
    union_z : (T, B) m, the union heights. d is the principal direction (largest-variance axis, i.e. the
    least-squares line) of the real centres whose height lies within h of union_z, with h the larger of
    ``TRUNK_DIRECTION_WINDOW_M`` and the height distance of the 3rd nearest circle (so at least 3 circles;
    every circle where the trunk has fewer); +z where those centres coincide. The 3 nearest of sorted
    heights are 3 consecutive circles, so the 3rd nearest distance is the smallest over consecutive triples
    of the farther end's. Works on (T, m, B) arrays: a 0/1 window mask and one matrix product for the
    count, first and second moments of the centres in the window.
    """
    n_trees, m, _ = centers.shape
    real = np.arange(m)[None, :] < count[:, None]  # (T, m)
    z = np.where(real, centers[:, :, 2], np.inf)  # padding never in a window
    dz = z[:, :, None] - union_z[:, None, :]  # (T, m, B), circles before branches: reductions run along B
    np.abs(dz, out=dz)  # the big array is reused in place
    k = TRUNK_DIRECTION_MIN_CIRCLES
    third = np.maximum(dz[:, :m - k + 1], dz[:, k - 1:]).min(axis=1) if m >= k else np.inf
    reach = np.maximum(TRUNK_DIRECTION_WINDOW_M, np.minimum(third, _FAR_M))
    window = np.less_equal(dz, np.broadcast_to(reach, union_z.shape)[:, None, :], out=dz)  # 0/1 floats
    origin = np.einsum("tm,tmk->tk", real.astype(np.float64), centers) / np.maximum(count, 1)[:, None]
    c = centers - origin[:, None, :]  # per-tree origin: smaller second moments, less cancellation
    x, y, zc = c[..., 0], c[..., 1], c[..., 2]
    moments = np.stack([np.ones_like(x), x, y, zc, x * x, x * y, x * zc, y * y, y * zc, zc * zc], axis=1)
    s = np.matmul(moments, window).transpose(1, 0, 2)  # (10, T, B): count, sums, sums of products
    inv_n = 1.0 / np.maximum(s[0], 1.0)
    mx, my, mz = s[1] * inv_n, s[2] * inv_n, s[3] * inv_n
    cxx, cxy, cxz = s[4] * inv_n - mx * mx, s[5] * inv_n - mx * my, s[6] * inv_n - mx * mz
    cyy, cyz, czz = s[7] * inv_n - my * my, s[8] * inv_n - my * mz, s[9] * inv_n - mz * mz
    vx, vy, vz = _principal_axis(cxx, cxy, cxz, cyy, cyz, czz)
    spread = (cxx + cyy + czz > _VAR_EPS_M2) & (vx * vx + vy * vy + vz * vz > 0.0)
    sign = np.where(vz < 0.0, -1.0, 1.0)
    return np.stack([np.where(spread, sign * vx, 0.0), np.where(spread, sign * vy, 0.0),
                     np.where(spread, sign * vz, 1.0)], axis=2)
