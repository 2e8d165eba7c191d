"""A cloud with no woody structure is one line; real trees and simulated captures pass; big clouds thin."""

from __future__ import annotations

import json

import numpy as np
import pytest

from prunevis.cli import main
from prunevis.errors import PrunevisError
from prunevis.recon.clouds import read_cloud
from prunevis.recon.depth import thin
from prunevis.recon.woody import require_woody, woodiness
from tests.conftest import real_path


def test_the_scanned_house_is_not_a_tree(capsys, tmp_path) -> None:
    house = real_path("clouds", "adtree", "house.xyz")
    with pytest.raises(PrunevisError, match="no woody structure found: looked for branch-like neighbourhoods and "
                       "a trunk column at the base; found branch-like"):
        require_woody(read_cloud(house), house)
    assert main(["reconstruct", str(house), "--out", str(tmp_path / "h")]) == 2
    err = [line for line in capsys.readouterr().err.splitlines() if not line.startswith("reconstruct: [")]
    assert len(err) == 1 and "house.xyz: no woody structure found" in err[0] and "no trunk" in err[0]
    assert not (tmp_path / "h").exists()


@pytest.mark.parametrize("parts", [("clouds", "adtree", "tree1.xyz"), ("clouds", "adtree", "tree7.xyz"),
                                   ("clouds", "archi-tree1", "Tree_1_point_cloud.las")])
def test_real_trees_are_woody(parts) -> None:
    points = read_cloud(real_path(*parts))
    w = require_woody(points, parts[-1])
    assert w.linear >= 0.5 and w.base_width < 0.2 * w.width
    turned = points @ np.array([[0.0, -1.0, 0.0], [1.0, 0.0, 0.0], [0.0, 0.0, 1.0]]).T + [4e5, 5e6, 100.0]
    assert woodiness(turned, seed=3).woody  # about z and at UTM-sized coordinates


def test_a_simulated_capture_is_woody(tmp_path, monkeypatch) -> None:
    import prunevis.recon.pipeline as pipeline
    from prunevis.synth.kinect import write_capture
    from prunevis.synth.tree import generate_tree

    seen = []
    monkeypatch.setattr(pipeline, "require_woody", lambda *a, **k: seen.append(require_woody(*a, **k)))
    tree = generate_tree(3, n_branches=12, height_m=1.6)
    pipeline.reconstruct(write_capture(tree, tmp_path / "capture", ["front"], seed=3))
    assert len(seen) == 1 and seen[0].linear >= 0.4 and seen[0].has_trunk


def test_planes_boxes_and_blobs_are_not_trees() -> None:
    rng = np.random.default_rng(4)
    wall = np.column_stack([rng.uniform(0, 4, 20000), rng.normal(0, 0.003, 20000), rng.uniform(0, 2.5, 20000)])
    blob = rng.normal(size=(20000, 3))
    blob = blob / np.linalg.norm(blob, axis=1, keepdims=True) * 0.6 + [0, 0, 0.6]
    for name, pts in (("wall", wall), ("blob", blob)):
        with pytest.raises(PrunevisError, match=f"{name}: no woody structure found"):
            require_woody(pts, name)


def test_large_clouds_thin_to_the_budget_with_millimetres_kept() -> None:
    rng = np.random.default_rng(5)
    z = rng.uniform(0, 2, 400_000)
    phi = rng.uniform(0, 2 * np.pi, len(z))
    trunk = np.column_stack([0.05 * np.cos(phi), 0.05 * np.sin(phi), z]) + [512_000.0, 5_400_000.0, 30.0]
    out = thin(trunk, 0.001, max_points=20_000)
    assert 5_000 < len(out) <= 20_000
    radius = np.hypot(out[:, 0] - 512_000.0, out[:, 1] - 5_400_000.0)
    assert np.median(np.abs(radius - 0.05)) < 0.002  # voxel means of a 5 cm trunk stay on it
    assert len(thin(trunk, 0.01)) == len(thin(trunk, 0.01, max_points=10**9))


def test_reconstruction_records_its_fit(tmp_path, capsys) -> None:
    cloud = real_path("clouds", "adtree", "tree7.xyz")
    out = tmp_path / "t7"
    assert main(["reconstruct", str(cloud), "--out", str(out)]) == 0
    capsys.readouterr()
    prov = json.loads((out / "reconstruction.json").read_text())
    fit = prov["fit"]
    assert fit["measured_on"] == "input" and fit["points"] == 15130 and 0 < fit["fraction_within"] <= 1
    stored = json.loads((out / "fit.json").read_text())
    assert stored["fraction_within"] == fit["fraction_within"]
    assert main(["info", str(out)]) == 0
    assert f"{100 * fit['fraction_within']:.1f} % of 15130 points within 1 cm" in capsys.readouterr().out
