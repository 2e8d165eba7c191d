"""Pruning engine over many trees: measurements, criteria and the LTR algorithm in one batch (numpy),
beside a plain-Python loop baseline (per tree, per branch, ``math`` only) measured in the same run.

The trees are random stacked arrays (T trees, 16 trunk circles, 40 branches each). The baseline runs on
the first ``BASELINE_TREES`` trees and is scaled linearly; its results are checked against the batch's.
"""

from __future__ import annotations

import math
import sys
import time

import numpy as np

from prunevis.pruning.algorithms import batch_ltr_algorithm
from prunevis.pruning.criteria import Criteria, batch_criteria_mask
from prunevis.pruning.measure import TreeBatch, measure_batch

N_TREES = 10_000
N_BRANCHES = 40
N_TRUNK = 16
BASELINE_TREES = 300
TARGET = 1.25
RANGES = {"diameter_cm": (1.0, 3.0), "angle_deg": (30.0, 80.0), "ratio": (0.0, 0.5)}


def random_batch(n_trees: int, seed: int = 0) -> TreeBatch:
    rng = np.random.default_rng(seed)
    z = np.linspace(0.0, 2.5, N_TRUNK)[None, :] * rng.uniform(0.8, 1.2, (n_trees, 1))
    lean = rng.normal(0, 0.05, (n_trees, 1, 2))
    centers = np.concatenate([lean * z[..., None], z[..., None]], axis=2)
    r0 = rng.uniform(0.02, 0.045, (n_trees, 1))
    radii = r0 * np.linspace(1.0, 0.4, N_TRUNK)[None, :]
    h = rng.uniform(0.3, 2.3, (n_trees, N_BRANCHES))
    az = rng.uniform(0, 2 * np.pi, (n_trees, N_BRANCHES))
    el = rng.uniform(-0.5, 1.2, (n_trees, N_BRANCHES))
    direction = np.stack([np.cos(az) * np.cos(el), np.sin(az) * np.cos(el), np.sin(el)], axis=2)
    axis_at = lean * h[..., None]
    first = np.concatenate([axis_at, h[..., None]], axis=2) + direction * 0.06
    far = first + direction * rng.uniform(0.3, 1.0, (n_trees, N_BRANCHES, 1))
    diam = rng.uniform(0.006, 0.03, (n_trees, N_BRANCHES))
    ids = np.broadcast_to(np.arange(N_BRANCHES), (n_trees, N_BRANCHES)).copy()
    valid = np.ones((n_trees, N_BRANCHES), dtype=bool)
    return TreeBatch(centers, radii, np.zeros(n_trees), ids, valid, first, direction, far, diam)


def engine(batch: TreeBatch) -> tuple[np.ndarray, np.ndarray]:
    bm = measure_batch(batch)
    picked = batch_criteria_mask(bm, Criteria(**RANGES, combine="and"))
    return picked, batch_ltr_algorithm(bm, TARGET)


def _dot(a: list, b: list) -> float:
    return a[0] * b[0] + a[1] * b[1] + a[2] * b[2]


def _union(tc: list, p: list, n: list) -> tuple[int, float, list]:
    """Union point: the trunk centre-line point closest to the branch axis line (nearest-point rule for axes
    within 10 deg of the winning segment), as prunevis.pruning.measure defines it; (segment, t, point)."""
    ln = math.sqrt(_dot(n, n))
    nu = [x / ln for x in n]
    best_pt = best_ln = None
    for k in range(len(tc) - 1):
        a, b = tc[k], tc[k + 1]
        e = [b[i] - a[i] for i in range(3)]
        w = [p[i] - a[i] for i in range(3)]
        ee = _dot(e, e)
        t = 0.0 if ee == 0 else max(0.0, min(1.0, _dot(w, e) / ee))
        dist = sum((w[i] - t * e[i]) ** 2 for i in range(3))
        if best_pt is None or dist < best_pt[0] - 1e-14:
            best_pt = (dist, k, t)
        wp = [w[i] - _dot(w, nu) * nu[i] for i in range(3)]
        sp = [e[i] - _dot(e, nu) * nu[i] for i in range(3)]
        cross2 = _dot(sp, sp)
        tl = max(0.0, min(1.0, _dot(wp, sp) / cross2)) if cross2 > 1e-12 * ee else t
        dist_l = sum((wp[i] - tl * sp[i]) ** 2 for i in range(3))
        if best_ln is None or dist_l < best_ln[0] - 1e-14:
            best_ln = (dist_l, k, tl, cross2 / ee if ee else 0.0)
    _, k, t = best_pt
    if best_ln[3] >= math.sin(math.radians(10.0)) ** 2:
        _, k, t, _ = best_ln
    a, b = tc[k], tc[k + 1]
    return k, t, [a[i] + t * (b[i] - a[i]) for i in range(3)]


def _trunk_direction(tc: list, uz: float) -> list:
    """Principal axis of the trunk centres within 10 cm of the union's height (at least the 3 nearest), up."""
    near = sorted(range(len(tc)), key=lambda i: (abs(tc[i][2] - uz), i))
    chosen = [i for i in near if abs(tc[i][2] - uz) <= 0.10]
    pts = [tc[i] for i in (chosen if len(chosen) >= 3 else near[:3])]
    mean = [sum(q[i] for q in pts) / len(pts) for i in range(3)]
    cov = [[sum((q[i] - mean[i]) * (q[j] - mean[j]) for q in pts) for j in range(3)] for i in range(3)]
    v = [0.0, 0.0, 1.0]
    for _ in range(200):  # power iteration: the largest-variance axis
        w = [_dot(cov[i], v) for i in range(3)]
        lw = math.sqrt(_dot(w, w))
        if lw == 0:
            return [0.0, 0.0, 1.0]
        v = [x / lw for x in w]
    return v if v[2] >= 0 else [-x for x in v]


def _python_tree(tc: list, tr: list, first: list, dirs: list, far: list, diam: list) -> tuple[list, list]:
    """One tree, plain Python: the same definitions as prunevis.pruning.measure."""
    zs = [c[2] for c in tc]
    d = [2 * r for r in tr]
    h = 0.30
    d30 = d[-1]
    for k in range(1, len(zs)):
        if zs[k] >= h:
            t = (h - zs[k - 1]) / (zs[k] - zs[k - 1])
            d30 = d[k - 1] + max(0.0, min(1.0, t)) * (d[k] - d[k - 1])
            break
    tcsa = math.pi * d30 * d30 / 4
    picked, lcsa = [], []
    for p, n, c, bd in zip(first, dirs, far, diam):
        k, t, u = _union(tc, p, n)
        dv = _trunk_direction(tc, u[2])
        ln = math.sqrt(sum(x * x for x in n))
        nv = [x / ln for x in n]
        if sum(nv[i] * (c[i] - u[i]) for i in range(3)) < 0:
            nv = [-x for x in nv]
        angle = math.degrees(math.acos(max(-1.0, min(1.0, sum(dv[i] * nv[i] for i in range(3))))))
        ratio = bd / (d[k] + t * (d[k + 1] - d[k]))
        ok = [RANGES["diameter_cm"][0] <= bd * 100 <= RANGES["diameter_cm"][1],
              RANGES["angle_deg"][0] <= angle <= RANGES["angle_deg"][1],
              RANGES["ratio"][0] <= ratio <= RANGES["ratio"][1]]
        picked.append(all(ok))
        lcsa.append(math.pi * bd * bd / 4)
    order = sorted(range(len(diam)), key=lambda i: (-diam[i], i))
    total, cut = sum(lcsa), [False] * len(diam)
    for i in order:
        if total / tcsa <= TARGET:
            break
        cut[i] = True
        total -= lcsa[i]
    return picked, cut


def baseline(batch: TreeBatch, n: int) -> tuple[np.ndarray, np.ndarray]:
    out_p, out_c = [], []
    for i in range(n):
        p, c = _python_tree(batch.trunk_centers[i].tolist(), batch.trunk_radii[i].tolist(),
                            batch.first_centers[i].tolist(), batch.directions[i].tolist(), batch.far_ends[i].tolist(),
                            batch.diameters[i].tolist())
        out_p.append(p)
        out_c.append(c)
    return np.array(out_p), np.array(out_c)


def say(text: str) -> None:
    sys.stdout.write(text + "\n")
    sys.stdout.flush()


def main() -> int:
    batch = random_batch(N_TREES)
    engine(random_batch(50, seed=1))  # warm-up
    best = math.inf
    for _ in range(3):
        t0 = time.perf_counter()
        picked, cut = engine(batch)
        best = min(best, time.perf_counter() - t0)
    t0 = time.perf_counter()
    base_p, base_c = baseline(batch, BASELINE_TREES)
    base_s = (time.perf_counter() - t0) * N_TREES / BASELINE_TREES
    agree = np.array_equal(base_c, cut[:BASELINE_TREES]) and \
        np.mean(base_p == picked[:BASELINE_TREES]) > 0.9999  # range edges may differ by rounding
    say(f"trees {N_TREES} x {N_BRANCHES} branches: measurements + criteria (3 ranges, and) + LTR algorithm")
    say(f"  engine (numpy batch): {best:.3f} s (best of 3); target < 1 s: {'met' if best < 1 else 'NOT met'}")
    say(f"  baseline (plain Python loop, {BASELINE_TREES} trees scaled to {N_TREES}): {base_s:.2f} s")
    say(f"  speed-up: {base_s / best:.1f}x; results agree with the baseline: {agree}")
    say(f"  mean cuts per tree {cut.sum(1).mean():.2f}, mean picked by criteria {picked.sum(1).mean():.2f}")
    return 0 if agree else 1


if __name__ == "__main__":
    sys.exit(main())
