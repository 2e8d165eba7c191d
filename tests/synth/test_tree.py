"""The synthetic tree generator: ranges, geometry of the first circle, ground truth, determinism, samples."""

from __future__ import annotations

import argparse
import json
import shlex
from pathlib import Path

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from prunevis.cli import main
from prunevis.commands import synth as synth_cmd
from prunevis.errors import PrunevisError
from prunevis.model import load_tree, read_tree_dir, write_tree_dir
from prunevis.resources import sample_tree_path
from prunevis.synth.tree import LCSA_OFFSET_M, generate_tree, truth_of

FAST = settings(max_examples=12, deadline=None, suppress_health_check=[HealthCheck.too_slow])
seeds = st.integers(min_value=0, max_value=2**32 - 1)


def _trunk_line(tree, z):
    """Independent trunk centre line at height z: linear interpolation of the centres, np.gradient tangent."""
    c = tree.trunk.circles.centers
    point = np.array([np.interp(z, c[:, 2], c[:, k]) for k in range(3)])
    grad = np.gradient(c, axis=0)
    d = np.array([np.interp(z, c[:, 2], grad[:, k]) for k in range(3)])
    return point, d / np.linalg.norm(d), float(np.interp(z, c[:, 2], tree.trunk.circles.radii))


def _radial(tree, p):
    centre, d, r = _trunk_line(tree, p[2])
    off = p - centre
    return float(np.linalg.norm(off - (off @ d) * d)), r


@FAST
@given(seed=seeds, shoots=st.booleans())
def test_ranges_hold_for_any_seed(seed, shoots):
    tree = generate_tree(seed, secondary_shoots=shoots, sides=5)
    truth = tree.truth
    assert 10 <= len(tree.branches) <= 40
    assert 0.03 <= truth.trunk_diameter_30cm <= 0.09
    assert tree.ground_z == 0.0 and abs(tree.trunk.circles.centers[0, 2]) < 1e-12
    angles = np.degrees([truth.branches[b.id].angle for b in tree.branches])
    assert angles.min() >= 30.0 and angles.max() <= 120.0
    assert angles.max() - angles.min() > 60.0  # spread over the range, not bunched
    for b in tree.branches:
        assert 0.006 - 1e-12 <= b.diameter <= 0.04 + 1e-12
        assert truth.branches[b.id].diameter == pytest.approx(b.diameter)
        assert np.all(np.diff(b.circles.radii) <= 1e-12)  # taper
        assert b.circles.centers[:, 2].min() > 0.05  # above the ground
        assert len(b.mesh.faces) > 0 and b.mesh.uvs is not None and b.mesh.normals is not None


def _min_gap(tree):
    """Smallest surface gap (m) between the circles (as spheres) of any two branches."""
    gap = np.inf
    bs = tree.branches
    for i in range(len(bs)):
        for j in range(i):
            d = (np.linalg.norm(bs[i].circles.centers[:, None] - bs[j].circles.centers[None], axis=2)
                 - bs[i].circles.radii[:, None] - bs[j].circles.radii[None])
            gap = min(gap, float(d.min()))
    return gap


@FAST
@given(seed=seeds, n=st.integers(10, 40), height=st.floats(1.5, 4.0))
def test_requested_sizes_hold(seed, n, height):
    tree = generate_tree(seed, n, height, sides=4)
    assert len(tree.branches) == n and tree.branch_ids == list(range(n))
    assert tree.trunk.circles.centers[-1, 2] == pytest.approx(height)
    assert 0.03 <= tree.truth.trunk_diameter_30cm <= 0.09
    unions = [tree.truth.branches[i].union_height for i in range(n)]
    assert 0.3 < min(unions) and max(unions) < height
    for b in tree.branches:
        assert 0.006 - 1e-12 <= b.diameter <= 0.04 + 1e-12
        assert 30.0 <= np.degrees(tree.truth.branches[b.id].angle) <= 120.0
    assert _min_gap(tree) > 0.0


@FAST
@given(seed=seeds)
def test_first_circle_is_lcsa_offset_from_trunk_surface(seed):
    tree = generate_tree(seed, sides=5)
    for b in tree.branches:
        c0 = b.circles.centers[0]
        surface = c0 - LCSA_OFFSET_M * b.cylinder.axis
        dist, r = _radial(tree, surface)
        assert dist == pytest.approx(r, abs=5e-4), f"branch {b.id}: {dist} vs trunk radius {r}"
        # and the first circle is outside the trunk, the basal axis pointing away from it
        assert _radial(tree, c0)[0] > _radial(tree, c0)[1]
        assert np.allclose(b.cylinder.base, c0, atol=1e-9)
        assert b.cylinder.radius == pytest.approx(b.circles.radii[0])


@FAST
@given(seed=seeds)
def test_truth_angle_and_union_match_the_definition(seed):
    tree = generate_tree(seed, sides=5)
    c = tree.trunk.circles.centers
    for b in tree.branches:
        bt = tree.truth.branches[b.id]
        # u: where the branch axis (the line through the first circle along the cylinder axis) comes closest to
        # the centre line, segment by segment: 2x2 normal equations for (s, t), t clamped; d: the least-squares
        # line (first right-singular vector) of the centres within 10 cm of u's height (at least 3), up
        p, axis = b.circles.centers[0], b.cylinder.axis
        found = []
        for a, e in zip(c[:-1], c[1:]):
            seg = e - a
            s, t = np.linalg.solve([[axis @ axis, -(axis @ seg)], [axis @ seg, -(seg @ seg)]],
                                   [-(axis @ (p - a)), -(seg @ (p - a))])
            t = np.clip(t, 0.0, 1.0)
            s = axis @ (a + t * seg - p) / (axis @ axis)
            found.append((np.linalg.norm(p + s * axis - a - t * seg), a + t * seg, seg / np.linalg.norm(seg)))
        nearest = min(f[0] for f in found)
        gap, u, d = next(f for f in found if f[0] ** 2 <= nearest**2 + 1e-14)  # ties: the lower segment
        assert gap < 1e-7  # grown straight from a centre-line point: the axis meets the centre line there
        assert np.linalg.norm(np.cross(axis, d)) > np.sin(np.radians(10))  # far from the nearest-point fallback
        assert bt.union_height == pytest.approx(u[2], abs=1e-7)
        dz = np.abs(c[:, 2] - u[2])
        near = c[dz <= max(0.10, np.sort(dz)[2])]
        assert len(near) >= 3  # circles about every 5 cm: the 10 cm window holds 3 to 5 of them
        d = np.linalg.svd(near - near.mean(axis=0))[2][0]
        d = d if d[2] > 0 else -d
        n = b.cylinder.axis if b.cylinder.axis @ (b.mesh.vertices.mean(0) - u) > 0 else -b.cylinder.axis
        expected = np.arccos(np.clip(d @ n, -1, 1))
        assert bt.angle == pytest.approx(expected, abs=1e-7)


def test_truth_equals_the_pruning_engine():
    import prunevis.pruning.measure as measure
    for seed in (0, 7):
        tree = generate_tree(seed, sides=5)
        m = measure.measure_tree(tree)
        assert m.trunk_diameter_30cm == tree.truth.trunk_diameter_30cm
        for bid, bt in tree.truth.branches.items():
            assert (m.branches[bid].angle, m.branches[bid].union_height) == (bt.angle, bt.union_height)
            assert m.branches[bid].diameter == bt.diameter


GOLDEN = json.loads((Path(__file__).parent / "truth_golden.json").read_text())


@pytest.mark.parametrize("case", GOLDEN["trees"], ids=lambda c: f"seed{c['seed']}")
def test_truth_is_what_it_was_for_the_same_seed(case, tmp_path):
    """The truth of a seed, as written to truth.json, is the same as before: diameters and trunk diameter to
    the bit, union heights and angles to rounding (1e-12 m, 1e-11 deg)."""
    tree = generate_tree(case["seed"], sides=5, **case["kwargs"])
    write_tree_dir(tree, tmp_path / "t")
    now = json.loads((tmp_path / "t" / "truth.json").read_text())
    before = case["truth"]
    assert now["trunk_diameter_30cm_m"] == before["trunk_diameter_30cm_m"]
    assert [b["id"] for b in now["branches"]] == [b["id"] for b in before["branches"]]
    for b, a in zip(now["branches"], before["branches"]):
        assert b["diameter_m"] == a["diameter_m"]
        assert b["union_height_m"] == pytest.approx(a["union_height_m"], rel=0, abs=1e-12)
        assert b["angle_deg"] == pytest.approx(a["angle_deg"], rel=0, abs=1e-11)


@FAST
@given(seed=seeds)
def test_same_seed_same_tree(seed):
    a, b = generate_tree(seed, sides=5), generate_tree(seed, sides=5)
    assert a.source == b.source
    assert np.array_equal(a.trunk.circles.centers, b.trunk.circles.centers)
    for x, y in zip(a.branches, b.branches, strict=True):
        assert np.array_equal(x.circles.centers, y.circles.centers)
        assert np.array_equal(x.mesh.vertices, y.mesh.vertices)
    assert a.truth == b.truth


def test_different_seeds_differ():
    a, b = generate_tree(1, sides=5), generate_tree(2, sides=5)
    assert a.truth != b.truth


def test_requested_size_and_shoots_are_part_of_the_branch_mesh():
    with_shoots = generate_tree(5, n_branches=18, height_m=2.0, sides=6)
    bare = generate_tree(5, n_branches=18, height_m=2.0, sides=6, secondary_shoots=False)
    assert len(with_shoots.branches) == len(bare.branches) == 18
    assert with_shoots.trunk.circles.centers[-1, 2] == pytest.approx(2.0)
    extra = 0
    for x, y in zip(with_shoots.branches, bare.branches):
        assert np.array_equal(x.circles.centers, y.circles.centers)  # shoots are not branches
        extra += len(x.mesh.vertices) - len(y.mesh.vertices)
    assert extra > 0


def test_lengths_grow_with_diameter_and_branches_keep_clear():
    for seed in range(4):
        tree = generate_tree(seed, sides=5)
        d = np.array([b.diameter for b in tree.branches])
        length = np.array([np.linalg.norm(np.diff(b.circles.centers, axis=0), axis=1).sum() for b in tree.branches])
        rank = np.corrcoef(np.argsort(np.argsort(d)), np.argsort(np.argsort(length)))[0, 1]
        assert rank > 0.6
        assert _min_gap(tree) > 0.0, f"seed {seed}: branches touch"


@pytest.mark.parametrize("kwargs", [dict(seed=-1), dict(seed=1, n_branches=0), dict(seed=1, height_m=0.1),
                                    dict(seed=1, sides=2), dict(seed=1.5)])
def test_bad_parameters_raise(kwargs):
    with pytest.raises(PrunevisError):
        generate_tree(**kwargs)


def test_truth_of_a_written_tree_matches(tmp_path):
    tree = generate_tree(9, n_branches=12, height_m=1.6, sides=6)
    main(["synth", str(tmp_path / "t"), "--seed", "9", "--branches", "12", "--height", "1.6", "--sides", "6"])
    back = read_tree_dir(tmp_path / "t")
    assert back.truth.trunk_diameter_30cm == pytest.approx(tree.truth.trunk_diameter_30cm, rel=1e-9)
    recomputed = truth_of(back)
    for bid, bt in tree.truth.branches.items():
        assert back.truth.branches[bid].angle == pytest.approx(bt.angle, abs=1e-9)
        assert recomputed.branches[bid].angle == pytest.approx(bt.angle, abs=1e-5)
        assert recomputed.branches[bid].union_height == pytest.approx(bt.union_height, abs=1e-5)
        assert recomputed.branches[bid].diameter == pytest.approx(bt.diameter, rel=1e-6)


def test_cli_refuses_missing_extras_before_writing(tmp_path, monkeypatch, capsys):
    monkeypatch.setitem(synth_cmd.EXTRAS, "stereo", ("prunevis.synth.no_such_module", "f", "the stereo simulator"))
    code = main(["synth", str(tmp_path / "t"), "--seed", "1", "--stereo"])
    err = capsys.readouterr().err.strip()
    assert code == 2 and "stereo simulator" in err and "\n" not in err
    assert not (tmp_path / "t").exists()


@pytest.mark.parametrize("fusion", [[], ["--fusion", "1"]])
def test_cli_refuses_a_fusion_method_without_frames_to_fuse(tmp_path, capsys, fusion):
    code = main(["synth", str(tmp_path / "t"), "--seed", "1", "--fusion-method", "tsdf", *fusion])
    err = capsys.readouterr().err.strip()
    assert code == 2 and "--fusion N with N >= 2" in err and "\n" not in err
    assert not (tmp_path / "t").exists()


def test_cli_replaces_a_tree_but_not_other_folders(tmp_path, capsys):
    (tmp_path / "docs").mkdir()
    (tmp_path / "docs" / "keep.txt").write_text("mine")
    assert main(["synth", str(tmp_path / "docs"), "--seed", "1", "--sides", "4"]) == 2
    assert (tmp_path / "docs" / "keep.txt").read_text() == "mine"
    assert "not a tree directory" in capsys.readouterr().err
    out = tmp_path / "tree"
    assert main(["synth", str(out), "--seed", "1", "--branches", "10", "--sides", "4"]) == 0
    assert main(["synth", str(out), "--seed", "2", "--branches", "11", "--sides", "4"]) == 0
    assert len(read_tree_dir(out).branches) == 11


def test_cli_calls_extras_after_the_tree(tmp_path, monkeypatch):
    calls = []

    def fake(kind):
        def write(tree, out, **kw):
            assert (tmp_path / "t" / "tree.json").exists()
            calls.append((kind, out, kw))
        return write

    monkeypatch.setattr(synth_cmd, "_extra", fake)
    code = main(["synth", str(tmp_path / "t"), "--seed", "2", "--branches", "10", "--sides", "5",
                 "--views", "front,back", "--fusion", "3", "--fusion-method", "tsdf", "--noise", "hard", "--stereo",
                 "--photos", "4"])
    assert code == 0
    assert calls[0] == ("capture", tmp_path / "t" / "capture",
                        dict(views=["front", "back"], fusion=3, fusion_method="tsdf", noise="hard", seed=2))
    assert calls[1] == ("stereo", tmp_path / "t" / "stereo", dict(seed=2))
    assert calls[2] == ("photos", tmp_path / "t", dict(n=4))


@pytest.mark.parametrize("name, n, height", [("indoor1", 15, 1.5), ("orchard", 30, 2.5)])
def test_bundled_sample_matches_a_fresh_generation(name, n, height):
    path = sample_tree_path(name)
    bundled = load_tree(path)
    assert len(bundled.branches) == n
    assert bundled.trunk.circles.centers[-1, 2] == pytest.approx(height)
    parser = argparse.ArgumentParser()
    synth_cmd.add_arguments(parser)
    manifest = json.loads((path / "tree.json").read_text())
    words = shlex.split(manifest["source"])
    assert words[:2] == ["prunevis", "synth"]
    args = parser.parse_args(["out"] + words[2:])
    fresh = generate_tree(args.seed, args.branches, args.height, not args.no_shoots, args.sides)
    assert fresh.truth.trunk_diameter_30cm == pytest.approx(bundled.truth.trunk_diameter_30cm, abs=1e-4)
    for b, f in zip(bundled.branches, fresh.branches, strict=True):
        assert b.id == f.id
        bt, ft = bundled.truth.branches[b.id], fresh.truth.branches[f.id]
        assert bt.diameter == pytest.approx(ft.diameter, abs=2e-4)
        assert bt.union_height == pytest.approx(ft.union_height, abs=5e-3)
        assert np.degrees(bt.angle) == pytest.approx(np.degrees(ft.angle), abs=1.0)
        assert np.allclose(b.circles.centers[0], f.circles.centers[0], atol=5e-3)
        assert b.cylinder is not None and np.allclose(b.cylinder.axis, f.cylinder.axis, atol=0.02)
