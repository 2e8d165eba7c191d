"""Why each of TreeQSM's primaries is found or missed on the held-out proxy (benchmarks/qsm_proxy.py).

``python benchmarks/proxy_primaries.py --seed 1``: the proxy cloud is sampled with each point's cylinder
kept, so each point knows its TreeQSM primary (the order-1 branch its cylinder descends from; 0 trunk).
The cloud is reconstructed with the segmentation's inputs to its primary rule recorded; for each TreeQSM
primary the table says how many of its points were sampled, where they went (trunk, unassigned, our
segmented branches), which root segment off the leader holds most of them and what that root's subtree
measured against the rule (points, reach from the trunk surface against the length needed, on the trunk
surface or not), and whether the final tree matched it.
"""

from __future__ import annotations

import argparse
import sys
import tempfile
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))
from qsm_proxy import TREEQSM_MAT, qsm_cylinders, sample_cylinders  # noqa: E402


def cylinder_primary(cyl) -> np.ndarray:
    """(c,) TreeQSM branch number of the order-1 branch each cylinder descends from (0 trunk)."""
    out = np.zeros(len(cyl), np.int64)
    for i in range(len(cyl)):
        j = i
        while cyl.order[j] > 1 and cyl.parent[j] >= 0:
            j = int(cyl.parent[j])
        out[i] = int(cyl.branch[j]) if cyl.order[j] == 1 else 0
    return out


def main() -> int:
    from scipy.spatial import cKDTree

    from prunevis.evaluate.match import match_trees
    from prunevis.model import load_tree
    from prunevis.recon import pipeline, topology
    from prunevis.recon.config import ReconConfig

    parser = argparse.ArgumentParser()
    parser.add_argument("--seed", type=int, default=1)
    parser.add_argument("--n", type=int, default=14_667)
    parser.add_argument("--noise", type=float, default=0.003)
    parser.add_argument("--set", action="append", default=[], help="KEY=VALUE config override")
    args = parser.parse_args()

    cyl = qsm_cylinders(TREEQSM_MAT)
    rng = np.random.default_rng(args.seed)  # the draw sample_cylinders makes first: each point's cylinder
    area = 2 * np.pi * cyl.radius * cyl.length
    which = rng.choice(len(area), size=args.n, p=area / area.sum())
    cloud = sample_cylinders(cyl.start, cyl.axis, cyl.length, cyl.radius, args.n, args.noise, args.seed)
    prim = cylinder_primary(cyl)[which]
    truth = load_tree(TREEQSM_MAT)

    seen: dict = {}
    real_primaries = topology.primaries

    def spy(tree, path, surface, on_trunk, min_length, lowest, near, cfg, radii=None):
        roots, bark = real_primaries(tree, path, surface, on_trunk, min_length, lowest, near, cfg, radii)
        seen.update(tree=tree, path=path, surface=surface, on_trunk=on_trunk, min_length=min_length,
                    roots=roots, bark=bark, cfg=cfg)
        return roots, bark

    topology.primaries = spy
    cfg = ReconConfig()
    for kv in args.set:
        k, v = kv.split("=", 1)
        cfg = cfg.replace(**{k: type(getattr(cfg, k))(v)})
    with tempfile.TemporaryDirectory() as tmp:
        path = Path(tmp) / "proxy.xyz"
        np.savetxt(path, cloud, fmt="%.6f")
        result = pipeline.reconstruct(path, cfg, units="m", up="+z")
    seg = result.segmentation
    pts, labels = seg["points"], seg["labels"]
    # the segmentation's frame is the recentred one: undo the shift, then take each point's nearest sample
    shift = np.median(cloud, axis=0) - np.median(pts, axis=0)
    gap, idx = cKDTree(cloud).query(pts + shift)
    shift += np.median(cloud[idx] - (pts + shift), axis=0)
    gap, idx = cKDTree(cloud).query(pts + shift)
    p_of = prim[idx]
    tree = seen["tree"]
    seg_of_point = tree.segment_of_voxel[seg["voxel_of_point"]]
    on_path = np.zeros(len(tree.parent), bool)
    on_path[seen["path"]] = True
    root_of = np.full(len(tree.parent), -1)  # each segment off the leader: the leader child it descends from
    children = tree.children()
    for s in seen["path"]:
        for c in children[s]:
            if on_path[c]:
                continue
            stack = [c]
            while stack:
                x = stack.pop()
                root_of[x] = c
                stack.extend(k for k in children[x] if not on_path[k])
    m = match_trees(result.tree, truth)
    matched = {int(t): int(r) for t, r in m.pairs}  # TreeQSM's id -> ours
    reach = seen["surface"].copy()
    for s in np.argsort(-tree.start, kind="stable"):
        p = tree.parent[s]
        if p >= 0:
            reach[p] = max(reach[p], reach[s])
    print(f"seed {args.seed}: {len(pts)} points segmented (median gap to a sample {1000 * np.median(gap):.1f} mm), "
          f"{len(seen['roots'])} primary roots, {len(result.tree.branches)} branches fitted, "
          f"{len(matched)}/{len(truth.branches)} of TreeQSM's matched; trunk {np.mean(p_of == 0):.0%} of points")
    print(f"{'qsm':>4} {'pts':>5} {'trunk':>6} {'none':>5} {'ours (label:pts)':<22} {'root':>5} {'rootpts':>7} "
          f"{'reach':>6} {'need':>6} {'bark':>4} {'primary':>7} {'matched':>7}")
    for b in sorted(set(prim.tolist()) - {0}):
        mine = p_of == b
        lab = labels[mine]
        ours = np.unique(lab[lab >= 2], return_counts=True)
        ours_text = " ".join(f"{k - 2}:{c}" for k, c in sorted(zip(*ours), key=lambda x: -x[1])[:3])
        roots = root_of[seg_of_point[mine & (seg_of_point >= 0)]]
        roots = roots[roots >= 0]
        if len(roots):
            r = int(np.bincount(roots).argmax())
            need = seen["min_length"][r]
            root_text = (f"{r:>5} {int(tree.weight[r]):>7} {100 * reach[r]:>5.1f}c {100 * need:>5.1f}c "
                         f"{'yes' if seen['on_trunk'][r] else 'no':>4} {'yes' if r in seen['roots'] else 'no':>7}")
        else:
            root_text = f"{'-':>5} {'':>7} {'':>6} {'':>6} {'':>4} {'':>7}"
        print(f"{b:>4} {int(mine.sum()):>5} {np.mean(lab == 1):>6.0%} {np.mean(lab == 0):>5.0%} {ours_text:<22} "
              f"{root_text} {matched.get(b, '-'):>7}")
    extra = sorted({b.id for b in result.tree.branches} - set(matched.values()))
    print(f"our branches matched to none of TreeQSM's: {extra}")
    for k in range(2, int(labels.max()) + 1):
        ids, counts = np.unique(p_of[labels == k], return_counts=True)
        print(f"  label {k - 2}: {int(counts.sum())} points, TreeQSM primaries (0 trunk) "
              + " ".join(f"{i}:{c}" for i, c in sorted(zip(ids, counts), key=lambda x: -x[1])[:4]))
    from prunevis.evaluate.truth import tree_side
    ts, rs = tree_side(truth).by_id, tree_side(result.tree, use_truth=False).by_id
    for b in sorted(set(ts) - set(matched)):
        f = ts[b]
        near = sorted(rs.values(), key=lambda r: float(np.linalg.norm(r.union_point - f.union_point)))[:2]
        print(f"  TreeQSM {b} missed: union {np.round(f.union_point, 3)} dir {np.round(f.direction, 2)}; nearest ours "
              + "; ".join(f"{r.id} at {100 * np.linalg.norm(r.union_point - f.union_point):.1f} cm, "
                          f"{np.degrees(np.arccos(np.clip(r.direction @ f.direction, -1, 1))):.0f} deg" for r in near))
    for br in result.tree.branches:
        print(f"  ours {br.id}: union {np.round(br.circles.centers[0], 3)}, d {1000 * br.diameter:.1f} mm, "
              f"{len(br.circles.radii)} circles")
    return 0


if __name__ == "__main__":
    sys.exit(main())
