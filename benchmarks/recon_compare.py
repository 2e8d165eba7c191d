"""Do two versions of the reconstruction give the same trees? ``python benchmarks/recon_compare.py OUT.json
[BEFORE.json]`` reconstructs AdTree's tree7 and archi-tree1 (``--units m --up +z``) and two fused two-view
captures of ``generate_tree(1)`` and ``generate_tree(2)``, writes each one's branch count, sorted branch
diameters (mm), first trunk radii (mm) and trunk circle count to OUT.json, and, given BEFORE.json (the same
run on the other version, e.g. with ``PYTHONPATH`` at a ``git archive`` of it), prints the differences.
``--seed N`` reconstructs with ``ReconConfig(seed=N)`` (default 0): the same version at another seed gives the
pipeline's own noise, the yardstick for "the same trees within noise".
"""

from __future__ import annotations

import json
import sys
import tempfile
import time
from pathlib import Path

REAL = Path(__file__).resolve().parents[2] / "shared" / "real" / "clouds"
CLOUDS = (("tree7", REAL / "adtree" / "tree7.xyz"), ("archi-tree1", REAL / "archi-tree1" / "Tree_1_point_cloud.las"))


def figures(source: Path, seed: int = 0) -> dict:
    from prunevis.recon.config import ReconConfig
    from prunevis.recon.pipeline import reconstruct

    args = ("m", "+z") if source.is_file() else (None, None)
    t0 = time.perf_counter()
    tree = reconstruct(source, ReconConfig(seed=seed), *args).tree
    return {"wall_s": time.perf_counter() - t0, "branches": len(tree.branches),
            "diameters_mm": sorted(round(1000 * b.diameter, 3) for b in tree.branches),
            "trunk_radii_mm": [round(1000 * float(r), 3) for r in tree.trunk.circles.radii[:5]],
            "trunk_circles": len(tree.trunk.circles.radii)}


def main(out: Path, before: Path | None, recon_seed: int = 0) -> int:
    from prunevis.synth.kinect import write_capture
    from prunevis.synth.tree import generate_tree

    result = {}
    with tempfile.TemporaryDirectory() as tmp:
        inputs = [(n, p) for n, p in CLOUDS if p.exists()]
        for seed in (1, 2):
            inputs.append((f"capture{seed}", write_capture(generate_tree(seed), Path(tmp) / f"c{seed}",
                                                           ["front", "back"], fusion=8, seed=seed)))
        for name, source in inputs:
            result[name] = figures(Path(source), recon_seed)
            print(f"{name}: {result[name]['branches']} branches, {result[name]['wall_s']:.2f} s", flush=True)
    out.write_text(json.dumps(result, indent=1))
    if before is None:
        return 0
    old = json.loads(before.read_text())
    same = True
    for name in result.keys() & old.keys():
        a, b = old[name], result[name]
        dd = max((abs(x - y) for x, y in zip(a["diameters_mm"], b["diameters_mm"])), default=0.0)
        dr = max((abs(x - y) for x, y in zip(a["trunk_radii_mm"], b["trunk_radii_mm"])), default=0.0)
        ok = a["branches"] == b["branches"] and a["trunk_circles"] == b["trunk_circles"] and dd <= 0.5
        same &= ok
        print(f"{name}: branches {a['branches']} -> {b['branches']}, trunk circles {a['trunk_circles']} -> "
              f"{b['trunk_circles']}, max |diameter change| {dd:.3f} mm, max |trunk radius change| {dr:.3f} mm: "
              + ("same" if ok else "DIFFERENT"))
    return 0 if same else 1


if __name__ == "__main__":
    argv = sys.argv[1:]
    seed = 0
    if "--seed" in argv:
        at = argv.index("--seed")
        seed = int(argv[at + 1])
        del argv[at:at + 2]
    if len(argv) not in (1, 2):
        sys.exit(__doc__)
    sys.exit(main(Path(argv[0]), Path(argv[1]) if len(argv) == 2 else None, seed))
