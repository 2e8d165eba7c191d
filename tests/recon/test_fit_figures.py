"""Fit figures without truth: exact distances to the stacked frusta, coverage, per-branch support."""

from __future__ import annotations

import json

import numpy as np
import pytest

from prunevis.cli import main
from prunevis.errors import TreeFormatError
from prunevis.model import load_tree, read_tree_dir, write_tree_dir
from prunevis.model.fit import TreeFit
from prunevis.recon.fit_figures import _Axes, _side_distance, cylinder_frusta, distances, tree_fit, tree_frusta
from tests.conftest import real_path, simple_tree


def _brute(points: np.ndarray, frusta) -> np.ndarray:
    ax = _Axes.of(frusta, np.zeros(3))
    return np.min([_side_distance(points, ax, np.full(len(points), i))[0] for i in range(len(frusta))], axis=0)


def _on_surface(tree, n: int, offset: float, rng) -> tuple[np.ndarray, np.ndarray]:
    """n points per part at ``offset`` metres outside its circles (between circles 1 and 2), and their part."""
    pts, part = [], []
    for pid, c in [(-1, tree.trunk.circles)] + [(b.id, b.circles) for b in tree.branches]:
        a, b, r0, r1 = c.centers[1], c.centers[2], c.radii[1], c.radii[2]
        t = rng.uniform(0.2, 0.8, n)
        u = (b - a) / np.linalg.norm(b - a)
        e1 = np.cross(u, [0.0, 0.0, 1.0] if abs(u[2]) < 0.9 else [1.0, 0.0, 0.0])
        e1 /= np.linalg.norm(e1)
        e2 = np.cross(u, e1)
        phi = rng.uniform(0, 2 * np.pi, n)
        radial = np.cos(phi)[:, None] * e1 + np.sin(phi)[:, None] * e2
        # outward normal of a cone's side: radial tilted by the taper
        slope = (r1 - r0) / np.linalg.norm(b - a)
        normal = (radial - slope * u) / np.sqrt(1 + slope**2)
        pts.append(a + t[:, None] * (b - a) + (r0 + t * (r1 - r0))[:, None] * radial + offset * normal)
        part.append(np.full(n, pid))
    return np.vstack(pts), np.concatenate(part)


def test_distances_are_exact_and_find_the_part() -> None:
    rng = np.random.default_rng(0)
    tree = simple_tree()
    pts, part = _on_surface(tree, 40, 0.004, rng)
    frusta = tree_frusta(tree)
    d, nearest, _ = distances(pts, frusta)
    assert np.allclose(d, 0.004, atol=1e-9)
    assert np.array_equal(frusta.part[nearest], part)
    scattered = rng.uniform([-0.5, -0.5, 0.0], [0.5, 0.5, 1.6], (3000, 3))
    d, _, _ = distances(scattered, frusta)
    exact = _brute(scattered, frusta)
    close = exact <= 0.25  # exact within 25 cm of the model; an upper bound beyond
    assert close.mean() > 0.3 and np.allclose(d[close], exact[close], atol=1e-12)
    assert np.all(d >= exact - 1e-12)


def test_distances_do_not_move_with_the_tree() -> None:
    rng = np.random.default_rng(1)
    starts = rng.uniform(-1, 1, (60, 3))
    axes = rng.normal(size=(60, 3))
    lengths, radii = rng.uniform(0.02, 0.3, 60), rng.uniform(0.002, 0.2, 60)
    pts = rng.uniform(-1.2, 1.2, (4000, 3))
    d0, _, _ = distances(pts, cylinder_frusta(starts, axes, lengths, radii))
    shift = np.array([512_345.0, 5_432_100.0, 250.0])
    d1, _, _ = distances(pts + shift, cylinder_frusta(starts + shift, axes, lengths, radii))
    assert np.allclose(d0, d1, atol=1e-6)
    close = d0 < 0.25
    assert np.allclose(d0[close], _brute(pts[close], cylinder_frusta(starts, axes, lengths, radii)), atol=1e-12)


def test_support_counts_the_first_10_cm_and_flags_low_support() -> None:
    tree = simple_tree(n_branches=2)
    b0, b1 = tree.branches
    rng = np.random.default_rng(2)

    def along(branch, s_lo: float, s_hi: float, n: int) -> np.ndarray:
        c = branch.circles.centers
        u = (c[-1] - c[0]) / np.linalg.norm(c[-1] - c[0])
        side = np.cross(u, [0, 0, 1.0])
        side /= np.linalg.norm(side)
        s = rng.uniform(s_lo, s_hi, n)
        r = np.interp(s, np.r_[0, np.cumsum(np.linalg.norm(np.diff(c, axis=0), axis=1))], branch.circles.radii)
        return c[0] + s[:, None] * u + (r + 0.001)[:, None] * side

    pts = np.vstack([along(b0, 0.0, 0.1, 50), along(b0, 0.12, 0.35, 80), along(b1, 0.0, 0.1, 10),
                     along(b1, 0.12, 0.35, 200)])
    fit = tree_fit(pts, tree, min_points=30)
    assert (fit.branches[0].points, fit.branches[0].first_points, fit.branches[0].low) == (130, 50, False)
    assert (fit.branches[1].points, fit.branches[1].first_points, fit.branches[1].low) == (210, 10, True)
    assert fit.fraction_within == 1.0 and fit.median_distance_m == pytest.approx(0.001, abs=2e-4)
    assert fit.low_support_ids == [1]


def test_fit_travels_with_the_tree_directory(tmp_path) -> None:
    from dataclasses import replace

    tree = simple_tree(n_branches=3)
    pts, _ = _on_surface(tree, 30, 0.002, np.random.default_rng(3))
    tree = replace(tree, fit=tree_fit(pts, tree))
    back = read_tree_dir(write_tree_dir(tree, tmp_path / "t"))
    assert isinstance(back.fit, TreeFit) and back.fit == tree.fit
    doc = json.loads((tmp_path / "t" / "fit.json").read_text())
    doc["branches"][0]["id"] = 99
    (tmp_path / "t" / "fit.json").write_text(json.dumps(doc))
    with pytest.raises(TreeFormatError, match=r"fit.json: branches\[0\] needs the id"):
        read_tree_dir(tmp_path / "t")
    doc["branches"][0] |= {"id": 0, "points": -3}
    (tmp_path / "t" / "fit.json").write_text(json.dumps(doc))
    with pytest.raises(TreeFormatError, match="points must be a non-negative integer"):
        read_tree_dir(tmp_path / "t")


def test_info_measures_a_qsm_on_its_own_cloud(capsys) -> None:
    """TreeQSM's trunk and primaries on aRchi's tree 1, measured as any reconstruction is."""
    qsm = real_path("qsm", "Tree_1_TreeQSM.txt")
    cloud = real_path("clouds", "archi-tree1", "Tree_1_point_cloud.las")
    assert main(["info", str(qsm), "--cloud", str(cloud), "--json", "-"]) == 0
    doc = json.loads(capsys.readouterr().out)
    fit = doc["fit"]
    assert fit["points"] == 20198 and 0.0 < fit["fraction_within"] < 1.0
    assert {b["id"] for b in fit["branches"]} == {b["id"] for b in doc["branches"]}
    assert main(["info", str(qsm), "--cloud", str(cloud), "--low-support", "0"]) == 0
    out = capsys.readouterr().out
    assert "% of 20198 points within 1 cm of the model" in out and "0 low-support" in out
    # all of TreeQSM's cylinders explain more of the cloud than its trunk and primaries alone
    from prunevis.model.qsm import read_table
    from prunevis.recon.clouds import read_cloud

    table, _ = read_table(qsm)
    d_all, _, _ = distances(read_cloud(cloud), cylinder_frusta(table[:, 2:5], table[:, 5:8], table[:, 1], table[:, 0]))
    assert np.mean(d_all <= 0.01) > fit["fraction_within"] + 0.1


def test_info_cloud_errors_are_one_line(tmp_path, capsys) -> None:
    tree = tmp_path / "t"
    write_tree_dir(simple_tree(), tree)
    (tmp_path / "c.xyz").write_text("0 0 0\n1 2\n")
    assert main(["info", str(tree), "--cloud", str(tmp_path / "c.xyz")]) == 2
    assert "c.xyz:2" in capsys.readouterr().err
    assert load_tree(tree).fit is None
