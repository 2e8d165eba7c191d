"""The TreeViz reader on small hand-made directories: repairs, placement, and every malformed case."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from prunevis.errors import PrunevisWarning, TreeFormatError
from prunevis.model import load_tree
from prunevis.model.treeviz import detect, read
from prunevis.model.treeviz_text import read_cylinder, read_paralayer, read_values

TRUNK_XY = (0.26, -1.79)


def _write(path: Path, values: list[float] | str) -> None:
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text(values if isinstance(values, str) else "\n".join(str(v) for v in values))


def make_treeviz(root: Path, trunk_layers: int = 6, branches: dict[int, int] | None = None) -> Path:
    """A TreeViz directory without meshes: a vertical trunk and branches with ``n`` circles each."""
    branches = {0: 4, 1: 3} if branches is None else branches
    for k in range(trunk_layers):
        _write(root / "TrunkCircles" / f"paralayer_{k}.txt", [TRUNK_XY[0], TRUNK_XY[1], 0.03 - 0.001 * k])
    (root / "BranchCircles").mkdir(parents=True, exist_ok=True)
    for bid, n in branches.items():
        for k in range(n):  # a per-branch frame: x, y far away, z stepping 3 cm
            _write(root / "BranchCircles" / f"layers{bid}" / f"paralayer_{k}.txt",
                   [1.6, -0.5 + 0.001 * k, 0.012 - 0.001 * k, 0.7 + 0.03 * k])
        axis = np.array([1.0, 0.5 * bid, 0.3])
        axis /= np.linalg.norm(axis)
        _write(root / "Cylinder" / f"cylinderpara_{bid}.txt",
               [TRUNK_XY[0] + 0.03, TRUNK_XY[1], 0.2 + 0.3 * bid, *axis.round(4), 0.012, 0.1])
    return root


def test_minimal_directory_loads_in_one_frame(tmp_path: Path) -> None:
    root = make_treeviz(tmp_path / "t")
    (root / "BranchCircles" / "layers0" / "paralayer_restored_0.txt").write_text("junk that must be ignored")
    (root / "BranchCircles" / "layers0" / "paralayer_1_original.txt").write_text("more junk")
    assert detect(root) and not detect(tmp_path)
    with pytest.warns(PrunevisWarning, match="no mesh for the trunk and branches"):
        tree = load_tree(root)
    assert tree.source == "treeviz" and tree.branch_ids == [0, 1]
    trunk = tree.trunk.circles
    # layer k of n at k * H / (n - 1) above the lowest; H from the highest cylinder base (0.5 m) here
    np.testing.assert_allclose(trunk.centers[:, 2], np.arange(6) * 0.5 / 5)
    assert tree.ground_z == trunk.centers[0, 2] == 0.0
    b = tree.branch(0)
    np.testing.assert_allclose(b.circles.centers[0], b.cylinder.base)  # first circle at the base
    along = (b.circles.centers - b.cylinder.base) @ b.cylinder.axis
    np.testing.assert_allclose(along, [0, 0.03, 0.06, 0.09], atol=1e-9)  # 3 cm layer steps on the axis
    np.testing.assert_allclose(b.circles.radii, [0.012, 0.011, 0.010, 0.009])  # radii exact
    assert b.diameter == pytest.approx(0.024)
    assert tree.trunk.mesh is not None and all(br.mesh is not None for br in tree.branches)


def test_cylinder_lines_are_base_axis_radius_height(tmp_path: Path) -> None:
    root = make_treeviz(tmp_path / "t", branches={3: 2})
    _write(root / "Cylinder" / "cylinderpara_3.txt", [0.1, -1.8, 0.4, 0.0, 0.0, 2.0, 0.011, 0.12])
    with pytest.warns(PrunevisWarning):
        cyl = read(root).branch(3).cylinder
    np.testing.assert_allclose(cyl.base, [0.1, -1.8, 0.4])
    np.testing.assert_allclose(cyl.axis, [0, 0, 1])
    assert (cyl.radius, cyl.height) == (0.011, 0.12)


def test_dropped_circles_warn_once_per_file(tmp_path: Path) -> None:
    root = make_treeviz(tmp_path / "t", branches={0: 5})
    _write(root / "BranchCircles" / "layers0" / "paralayer_0.txt", "-nan\n-nan\n-nan\n0.7")
    _write(root / "BranchCircles" / "layers0" / "paralayer_3.txt", [2.7, -5.9, 6.38, 0.79])
    _write(root / "TrunkCircles" / "paralayer_5.txt", [-1.98, -3.53, 2.83])
    with pytest.warns(PrunevisWarning) as record:
        tree = read(root)
    messages = [str(w.message) for w in record]
    assert sum("layers0/paralayer_0.txt: circle dropped (non-finite" in m for m in messages) == 1
    assert sum("layers0/paralayer_3.txt: circle dropped (radius 6.38 m" in m for m in messages) == 1
    assert sum("TrunkCircles/paralayer_5.txt: circle dropped" in m for m in messages) == 1
    assert any("first circle was dropped; its diameter comes from paralayer_1.txt" in m for m in messages)
    assert set(messages) == set(tree.warnings)
    b = tree.branch(0)
    assert len(b.circles) == 3 and b.diameter == pytest.approx(0.022)
    np.testing.assert_allclose(b.circles.centers[0], b.cylinder.base)
    assert len(tree.trunk.circles) == 5


def test_photos_are_a_turntable_with_gaps(tmp_path: Path) -> None:
    root = make_treeviz(tmp_path / "t")
    (root / "Pictures").mkdir()
    for n in (1, 2, 73, 288):
        (root / "Pictures" / f"new{n:03d}.png").write_bytes(b"png")
    (root / "Pictures" / "empty.png").write_bytes(b"png")
    with pytest.warns(PrunevisWarning):
        tree = read(root)
    assert [p.path.name for p in tree.photos] == ["new001.png", "new002.png", "new073.png", "new288.png"]
    np.testing.assert_allclose([p.azimuth_deg for p in tree.photos], [0.0, 1.25, 90.0, 358.75])


def _break(root: Path, case: str) -> Path:
    """Damage a good directory in one way; return the file the error must name."""
    trunk, layers, cyl = root / "TrunkCircles", root / "BranchCircles", root / "Cylinder"
    if case == "no trunk files":
        for f in trunk.iterdir():
            f.unlink()
        return trunk
    if case == "text in a trunk number":
        _write(trunk / "paralayer_2.txt", "0.26\nabc\n0.03")
        return trunk / "paralayer_2.txt"
    if case == "text in a branch number":
        _write(layers / "layers1" / "paralayer_1.txt", "1.6\n-0.5\n0.01\nzero point seven")
        return layers / "layers1" / "paralayer_1.txt"
    if case == "too few numbers":
        _write(layers / "layers0" / "paralayer_2.txt", "1.6\n-0.5")
        return layers / "layers0" / "paralayer_2.txt"
    if case == "too many numbers":
        _write(trunk / "paralayer_0.txt", "1 2 3 4")
        return trunk / "paralayer_0.txt"
    if case == "all branch circles dropped":
        for f in (layers / "layers1").iterdir():
            _write(f, "nan\nnan\nnan\nnan")
        return layers / "layers1"
    if case == "all trunk circles dropped":
        for f in trunk.iterdir():
            _write(f, "0\n0\n-1")
        return trunk
    if case == "empty BranchCircles":
        for d in layers.iterdir():
            for f in d.iterdir():
                f.unlink()
            d.rmdir()
        return layers
    if case == "empty branch folder":
        for f in (layers / "layers0").iterdir():
            f.unlink()
        return layers / "layers0"
    if case == "cylinder with 3 lines":
        _write(cyl / "cylinderpara_1.txt", [0.3, -1.8, 0.2])
        return cyl / "cylinderpara_1.txt"
    if case == "cylinder missing":
        (cyl / "cylinderpara_0.txt").unlink()
        return cyl / "cylinderpara_0.txt"
    if case == "cylinder nan":
        _write(cyl / "cylinderpara_0.txt", "0.3\n-1.8\n0.2\nnan\n0\n1\n0.01\n0.1")
        return cyl / "cylinderpara_0.txt"
    if case == "cylinder zero axis":
        _write(cyl / "cylinderpara_0.txt", [0.3, -1.8, 0.2, 0, 0, 0, 0.01, 0.1])
        return cyl / "cylinderpara_0.txt"
    if case == "junk tree.obj":
        (root / "tree.obj").write_bytes(b"\x00\x01garbage" * 100)
        return root / "tree.obj"
    if case == "tree.obj without faces":
        (root / "tree.obj").write_text("o trunk\nv 0 0 0\nv 1 0 0\n")
        return root / "tree.obj"
    if case == "tree.obj bad index":
        (root / "tree.obj").write_text("o trunk\nv 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 9\n")
        return root / "tree.obj"
    if case == "junk ply":
        (root / "PLY").mkdir()
        (root / "PLY" / "cluster_0_mesh.ply").write_text("ply\nformat ascii 1.0\nelement vertex 2\nend_header\nx\n")
        return root / "PLY" / "cluster_0_mesh.ply"
    if case == "binary paralayer":
        (trunk / "paralayer_1.txt").write_bytes(b"\x00\xff\x00")
        return trunk / "paralayer_1.txt"
    raise AssertionError(case)


CASES = ["no trunk files", "text in a trunk number", "text in a branch number", "too few numbers",
         "too many numbers", "all branch circles dropped", "all trunk circles dropped", "empty BranchCircles",
         "empty branch folder", "cylinder with 3 lines", "cylinder missing", "cylinder nan", "cylinder zero axis",
         "junk tree.obj", "tree.obj without faces", "tree.obj bad index", "junk ply", "binary paralayer"]
LINE = {"text in a trunk number": 2, "text in a branch number": 4, "too many numbers": 1, "cylinder nan": 4,
        "cylinder zero axis": 4, "tree.obj bad index": 5}


@pytest.mark.parametrize("case", CASES)
def test_malformed_directory_names_file_and_line(tmp_path: Path, case: str) -> None:
    root = make_treeviz(tmp_path / "t")
    culprit = _break(root, case)
    with pytest.raises(TreeFormatError) as info:
        load_tree(root)
    err = info.value
    assert err.path == culprit, str(err)
    assert str(err).startswith(str(culprit)) and "\n" not in str(err)
    if case in LINE:
        assert err.line == LINE[case], str(err)


@settings(max_examples=150, deadline=None)
@given(st.text(max_size=80) | st.binary(max_size=80).map(lambda b: b.decode("latin-1")))
def test_parsers_take_any_junk(tmp_path_factory: pytest.TempPathFactory, text: str) -> None:
    path = tmp_path_factory.mktemp("junk") / "paralayer_0.txt"
    path.write_bytes(text.encode("utf-8", "surrogatepass"))
    for parse in (lambda p: read_paralayer(p, 3), lambda p: read_paralayer(p, 4), read_cylinder):
        try:
            values = parse(path)
        except TreeFormatError as err:
            assert err.path == path and "\n" not in str(err)
        else:
            assert values.shape in ((3,), (4,), (8,))


@settings(max_examples=100, deadline=None)
@given(st.lists(st.floats(allow_nan=True, allow_infinity=True), min_size=0, max_size=10),
       st.sampled_from(["\n", " ", "\r\n", ",  "]))
def test_values_parse_back_exactly(tmp_path_factory: pytest.TempPathFactory, values: list[float], sep: str) -> None:
    path = tmp_path_factory.mktemp("vals") / "v.txt"
    path.write_text(sep.join(repr(v) for v in values))
    if len(values) == 4:
        got = read_values(path, 4)[0]
        np.testing.assert_array_equal(got, np.array(values))
    else:
        with pytest.raises(TreeFormatError, match="expected 4 numbers"):
            read_values(path, 4)
