"""Table 1 of the citrus paper, measured: building frustum modules from key-point datasets.

    scripts/bench modules                # or: python benchmarks/bench_modules.py [--quick]

The paper built 194 key-point datasets in 258, 341, 451, 516, 1121 and 2371 ms at 6, 8, 10, 12, 24 and
50 sides (Intel i3-4160). In one run this prints, for the same 194 modules:
- ours: prunevis.stereo.modules.paper_frustum_modules (the paper's transformation, all modules at once),
  and the project's shared builder prunevis.model.frustum.frustum_modules;
- baseline: a Python loop building each module with its own 4x4 matrices, as the paper describes
  (prunevis.stereo.modules.paper_module), faces offset and concatenated;
- trimesh route: each module from trimesh's primitives (trimesh.creation.revolve of the frustum's
  profile, moved with trimesh.geometry.align_vectors), arrays concatenated (no Trimesh object at the end);
with the ratios, then ours scaled to 1e5 and 1e6 modules at 12 sides (float32 vertices, int32 faces):
best time, peak traced memory, ns per module, and the time this machine takes merely to write the same
number of bytes (the memory floor), measured in the same run. Timings are best-of-N wall times.
"""

from __future__ import annotations

import argparse
import sys
import time
import tracemalloc
from collections.abc import Callable

import numpy as np

from prunevis.model.frustum import frustum_modules
from prunevis.stereo.modules import module_faces, paper_frustum_modules, paper_module
from prunevis.stereo.obstacle import ObstacleModel

PAPER_MS = {6: 258, 8: 341, 10: 451, 12: 516, 24: 1121, 50: 2371}


def say(text: str) -> None:
    sys.stdout.write(text + "\n")
    sys.stdout.flush()


def datasets(m: int, seed: int = 0) -> tuple[np.ndarray, ...]:
    """m key-point datasets {(P', R'), (P'', R'')}: a random walk of branch segments, metres."""
    rng = np.random.default_rng(seed)
    p0 = rng.uniform(-1.0, 1.0, (m, 3))
    p1 = p0 + rng.normal(size=(m, 3)) * 0.05
    r0 = rng.uniform(0.003, 0.04, m)
    return p0, r0, p1, r0 * rng.uniform(0.7, 1.0, m)


def best(fn: Callable[[], object], repeats: int, budget_s: float = 3.0) -> float:
    """Best wall time in seconds over up to ``repeats`` calls (stops after ``budget_s``)."""
    times: list[float] = []
    start = time.perf_counter()
    while len(times) < repeats and (not times or time.perf_counter() - start < budget_s):
        t = time.perf_counter()
        fn()
        times.append(time.perf_counter() - t)
    return min(times)


def per_module_loop(p0: np.ndarray, r0: np.ndarray, p1: np.ndarray, r1: np.ndarray, sides: int):
    verts, faces = [], []
    one = module_faces(1, sides)
    for i in range(len(r0)):
        verts.append(paper_module(p0[i], r0[i], p1[i], r1[i], sides))
        faces.append(one + i * 2 * sides)
    return np.concatenate(verts), np.concatenate(faces)


def trimesh_route(p0: np.ndarray, r0: np.ndarray, p1: np.ndarray, r1: np.ndarray, sides: int):
    import trimesh

    verts, faces, offset = [], [], 0
    for i in range(len(r0)):
        d = p1[i] - p0[i]
        height = float(np.linalg.norm(d))
        part = trimesh.creation.revolve([[r0[i], 0.0], [r1[i], height]], sections=sides)
        move = trimesh.geometry.align_vectors([0.0, 0.0, 1.0], d / height)
        move[:3, 3] = p0[i]
        v = trimesh.transformations.transform_points(part.vertices, move)
        verts.append(v)
        faces.append(part.faces + offset)
        offset += len(v)
    return np.concatenate(verts), np.concatenate(faces)


def table1(quick: bool) -> None:
    p0, r0, p1, r1 = datasets(194)
    say("Table 1, 194 modules (ms; ratios = other / ours)")
    say(f"{'sides':>5} {'paper':>7} {'loop':>8} {'trimesh':>8} {'ours':>7} {'shared':>7} {'loop/ours':>9} "
          f"{'trimesh/ours':>12} {'paper/ours':>10} {'ours us/side':>12}")
    for sides, paper_ms in PAPER_MS.items():
        ours = best(lambda s=sides: paper_frustum_modules(p0, r0, p1, r1, s), 30 if quick else 300)
        shared = best(lambda s=sides: frustum_modules(p0, r0, p1, r1, s), 30 if quick else 300)
        loop = best(lambda s=sides: per_module_loop(p0, r0, p1, r1, s), 3 if quick else 15)
        tm = best(lambda s=sides: trimesh_route(p0, r0, p1, r1, s), 2 if quick else 5)
        say(f"{sides:>5} {paper_ms:>7} {loop * 1e3:>8.2f} {tm * 1e3:>8.2f} {ours * 1e3:>7.3f} {shared * 1e3:>7.3f} "
              f"{loop / ours:>9.0f} {tm / ours:>12.0f} {paper_ms / 1e3 / ours:>10.0f} {ours * 1e6 / sides:>12.2f}")
    say("targets: 194 modules at 12 sides < 0.5 ms; trimesh/ours >= 100")


def scaling(quick: bool) -> None:
    sizes = [10**3, 10**4, 10**5] + ([] if quick else [10**6])
    say("\nScaling of ours at 12 sides (float32 vertices, int32 faces)")
    say(f"{'modules':>9} {'best s':>8} {'ns/module':>10} {'output MB':>10} {'peak MB':>8} {'write-floor s':>13}")
    for m in sizes:
        p0, r0, p1, r1 = datasets(m, 1)
        t = best(lambda p0=p0, r0=r0, p1=p1, r1=r1: paper_frustum_modules(p0, r0, p1, r1, 12, np.float32),
                 3 if m >= 10**6 else 10, budget_s=20.0)
        tracemalloc.start()
        v, f = paper_frustum_modules(p0, r0, p1, r1, 12, np.float32)
        peak = tracemalloc.get_traced_memory()[1]
        tracemalloc.stop()
        out_bytes = v.nbytes + f.nbytes
        del v, f
        floor = best(lambda n=out_bytes: np.ones(n // 4, np.int32), 3)
        say(f"{m:>9} {t:>8.4f} {t / m * 1e9:>10.0f} {out_bytes / 1e6:>10.0f} {peak / 1e6:>8.0f} {floor:>13.3f}")
    say("target: 1e6 modules < 2 s. As parameters (obstacle model) 1e6 frusta take "
          f"{10**6 * 8 * 8 / 1e6:.0f} MB (p0, p1, r0, r1 in float64).")


def queries() -> None:
    p0, r0, p1, r1 = datasets(10**4, 2)
    model = ObstacleModel(p0, r0, p1, r1, np.arange(10**4))
    rng = np.random.default_rng(3)
    path = np.cumsum(rng.normal(size=(51, 3)) * 0.05, axis=0)
    t = best(lambda: model.path_clearance(path), 3)
    pts = rng.uniform(-1, 1, (1000, 3))
    tp = best(lambda: model.point_clearance(pts), 3)
    say(f"\nObstacle queries on 1e4 modules: a 50-segment arm path {t * 1e3:.1f} ms, 1000 points {tp * 1e3:.1f} ms")


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--quick", action="store_true", help="fewer repeats, no 1e6 run")
    args = parser.parse_args()
    table1(args.quick)
    scaling(args.quick)
    queries()


if __name__ == "__main__":
    main()
