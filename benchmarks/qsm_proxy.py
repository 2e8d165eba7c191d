"""A proxy of the held-out tree: a TLS-like cloud sampled on TreeQSM's model of it, reconstructed.

The held-out tree (3.7 m, 14,667 TLS points) is kept out of the repository; its TreeQSM model
(../shared/real/qsm-formats/treeqsm_QSM.mat, 1,136 cylinders, 14 primaries) is not. ``sample_cylinders``
draws points on every cylinder's surface, area-weighted, with Gaussian noise along the surface normal,
seeded; ``proxy_figures`` reconstructs that cloud and compares the tree with TreeQSM's trunk and
primaries on the held-out bar's figures. It is a proxy: the real scan has occlusion, uneven density and
bark that is not a cylinder, none of which the sampled cloud has.
"""

from __future__ import annotations

import tempfile
import time
from pathlib import Path

import numpy as np

REAL = Path(__file__).resolve().parents[2] / "shared" / "real"
TREEQSM_MAT = REAL / "qsm-formats" / "treeqsm_QSM.mat"


def qsm_cylinders(path: Path):
    """All cylinders of a TreeQSM .mat file (``prunevis.model.cylinders.CylinderTable``)."""
    from prunevis.errors import TreeFormatError
    from prunevis.model import qsm_mat
    from prunevis.model.qsm import cylinder_table

    contents = qsm_mat._load(path)
    name = next((s for s in qsm_mat.STRUCTS if s in contents), None)
    if name is None:
        raise TreeFormatError(path, "no OptQSM or QSM struct in this MATLAB file")
    qsm = contents[name]
    qsm = qsm.reshape(-1)[0] if isinstance(qsm, np.ndarray) else qsm
    table = qsm_mat._columns(qsm_mat._field(qsm, "cylinder", path, name), path)
    return cylinder_table(table, np.arange(1, len(table) + 1))


def sample_cylinders(start: np.ndarray, axis: np.ndarray, length: np.ndarray, radius: np.ndarray, n: int,
                     noise_m: float, seed: int) -> np.ndarray:
    """(n, 3) metres: points on the lateral surfaces of cylinders (start (c, 3), unit axis (c, 3), length
    (c,), radius (c,), metres), each cylinder drawing in proportion to its area 2 pi r L, uniform over it,
    moved along the surface normal by Gaussian noise of ``noise_m`` (m); the same for the same ``seed``."""
    rng = np.random.default_rng(seed)
    area = 2 * np.pi * radius * length
    which = rng.choice(len(area), size=n, p=area / area.sum())
    a = axis[which]
    helper = np.where(np.abs(a[:, 2:3]) < 0.9, [[0.0, 0.0, 1.0]], [[1.0, 0.0, 0.0]])
    u = np.cross(a, helper)
    u /= np.linalg.norm(u, axis=1, keepdims=True)
    v = np.cross(a, u)
    t = rng.uniform(0.0, 1.0, n) * length[which]
    angle = rng.uniform(0.0, 2 * np.pi, n)
    normal = np.cos(angle)[:, None] * u + np.sin(angle)[:, None] * v
    r = radius[which] + rng.normal(0.0, noise_m, n)
    return start[which] + t[:, None] * a + r[:, None] * normal


def _primary_match(found, truth) -> tuple[int, int, int, float]:
    """(truth primaries, reconstructed, matched, median |diameter difference| m) by ``evaluate.match``."""
    from prunevis.evaluate.match import match_trees

    m = match_trees(found, truth)
    med = float(np.median(np.abs(m.diameter_error_m))) if len(m.diameter_error_m) else float("nan")
    return m.truth_count, m.found_count, len(m.pairs), med


def proxy_figures(say, n: int = 14_667, noise_m: float = 0.003, seed: int = 1, motion_seed: int = 7) -> None:
    """Reconstruct the proxy cloud (``n`` points, ``noise_m`` noise, ``seed``) and say its figures against
    TreeQSM's model: primaries found and precision, median |diameter difference|, trunk diameter 30 cm up,
    LTR band, coverage (points within 1 cm), the primary count after a random rigid motion (a turn about
    a random axis and an offset of up to 10^6 m), and the pipeline's wall time."""
    from scipy.spatial.transform import Rotation

    from prunevis.model import load_tree
    from prunevis.pruning.measure import ltr, measure_tree
    from prunevis.pruning.settings import Settings
    from prunevis.recon.pipeline import reconstruct

    if not TREEQSM_MAT.exists():
        say(f"held-out proxy: {TREEQSM_MAT} is not present")
        return
    truth = load_tree(TREEQSM_MAT)
    cyl = qsm_cylinders(TREEQSM_MAT)
    cloud = sample_cylinders(cyl.start, cyl.axis, cyl.length, cyl.radius, n, noise_m, seed)
    turn = Rotation.random(random_state=motion_seed).as_matrix()
    offset = np.random.default_rng(motion_seed).uniform(-1e6, 1e6, 3)
    with tempfile.TemporaryDirectory() as tmp:
        path, moved = Path(tmp) / "proxy.xyz", Path(tmp) / "proxy_moved.xyz"
        np.savetxt(path, cloud, fmt="%.6f")
        np.savetxt(moved, cloud @ turn.T + offset, fmt="%.6f")
        t0 = time.perf_counter()
        result = reconstruct(path, units="m", up="+z")
        seconds = time.perf_counter() - t0
        after = len(reconstruct(moved).tree.branches)
    tree = result.tree
    true_n, found_n, matched, med = _primary_match(tree, truth)
    ours, theirs = measure_tree(tree), measure_tree(truth)
    settings = Settings()
    band = settings.band(ltr(ours)).name
    true_band = settings.band(ltr(theirs)).name
    trunk = 100 * (ours.trunk_diameter_30cm / theirs.trunk_diameter_30cm - 1)
    cover = result.provenance["fit"]["fraction_within"]
    say(f"held-out proxy ({n} points sampled on {TREEQSM_MAT.name}'s {len(cyl)} cylinders, {1000 * noise_m:.0f} mm "
        f"noise, seed {seed}; no occlusion: a proxy of the real scan): {found_n} primaries, {matched}/{true_n} "
        f"of TreeQSM's found ({100 * matched / true_n:.0f} %, bar 85 %), precision "
        f"{100 * matched / max(found_n, 1):.0f} % (bar 70 %), median |diameter diff| {1000 * med:.1f} mm (bar 3), "
        f"trunk {trunk:+.1f} % (bar 3 %), LTR {ltr(ours):.2f} {band} vs {ltr(theirs):.2f} {true_band}, "
        f"coverage {cover:.2f} (bar 0.55), {after} primaries after a rigid motion (bar: within 1 of {found_n}), "
        f"{seconds:.1f} s (bar 3 s)")
