from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from prunevis.errors import TreeFormatError
from prunevis.model import load_tree, read_tree_dir, write_tree_dir
from tests.conftest import simple_tree


def test_write_then_read_gives_back_the_same_tree(tmp_path: Path) -> None:
    tree = simple_tree()
    write_tree_dir(tree, tmp_path / "t")
    back = load_tree(tmp_path / "t")
    assert back.branch_ids == tree.branch_ids
    np.testing.assert_array_equal(back.trunk.circles.centers, tree.trunk.circles.centers)  # exact: lossless
    for a, b in zip(tree.branches, back.branches):
        np.testing.assert_allclose(a.circles.radii, b.circles.radii, rtol=1e-6)
        np.testing.assert_allclose(a.cylinder.axis, b.cylinder.axis, atol=1e-6)
        assert b.mesh is not None and len(b.mesh.faces) > 0
    assert back.trunk.mesh is not None


def test_rewrite_is_atomic_and_keeps_no_temporaries(tmp_path: Path) -> None:
    target = tmp_path / "t"
    write_tree_dir(simple_tree(3), target)
    write_tree_dir(simple_tree(5), target)
    assert len(read_tree_dir(target).branches) == 5
    assert sorted(p.name for p in tmp_path.iterdir()) == ["t"]


def test_interrupted_swap_is_repaired_on_open(tmp_path: Path) -> None:
    target = tmp_path / "t"
    write_tree_dir(simple_tree(3), target)
    target.rename(tmp_path / "t.prunevis-old")  # crash after moving the old one aside
    assert len(read_tree_dir(target).branches) == 3


def _broken(tmp_path: Path, edit) -> Path:
    target = tmp_path / "t"
    write_tree_dir(simple_tree(), target)
    edit(target)
    return target


@pytest.mark.parametrize("edit, file, line, words", [
    (lambda t: (t / "trunk/circles.txt").write_text("0 0 0 0.1\n0 0 1 nan\n"), "circles.txt", 2, "not finite"),
    (lambda t: (t / "trunk/circles.txt").write_text("0 0 0 -0.1\n"), "circles.txt", 1, "positive"),
    (lambda t: (t / "trunk/circles.txt").write_text("0 0 0 0.1\n0 0 x 0.1\n"), "circles.txt", 2, "not a number"),
    (lambda t: (t / "branches/1/circles.txt").write_text("# nothing\n"), "circles.txt", None, "no circles"),
    (lambda t: (t / "branches/1/circles.txt").unlink(), "circles.txt", None, "missing"),
    (lambda t: (t / "tree.json").write_text("{"), "tree.json", 1, "invalid JSON"),
    (lambda t: (t / "branches/2/cylinder.txt").write_text("base 0 0 0\naxis 0 0 0\nradius 1\nheight 1\n"),
     "cylinder.txt", None, "zero length"),
    (lambda t: (t / "tree.obj").write_text("v 0 0 0\nv 1 0 0\no trunk\nf 1 2 9\n"), "tree.obj", 4, "out of range"),
    (lambda t: (t / "trunk/circles.txt").write_bytes(b"\x00" * 1000), "circles.txt", None, "binary"),
])
def test_bad_input_names_file_line_and_reason(tmp_path, edit, file, line, words) -> None:
    target = _broken(tmp_path, edit)
    with pytest.raises(TreeFormatError) as info:
        load_tree(target)
    assert info.value.path.name == file
    assert info.value.line == line
    assert words in str(info.value)
    assert "\n" not in str(info.value)


def test_photo_names_cannot_leave_the_directory(tmp_path: Path) -> None:
    def edit(t: Path) -> None:
        m = json.loads((t / "tree.json").read_text())
        m["photos"] = [{"file": "../../etc/passwd", "azimuth_deg": 0}]
        (t / "tree.json").write_text(json.dumps(m))
    with pytest.raises(TreeFormatError, match="outside"):
        load_tree(_broken(tmp_path, edit))


def test_empty_and_missing_directories(tmp_path: Path) -> None:
    with pytest.raises(TreeFormatError, match="empty"):
        load_tree(tmp_path)
    with pytest.raises(TreeFormatError, match="no such"):
        load_tree(tmp_path / "nope")


def test_a_100_mb_junk_file_is_refused_without_reading_it(tmp_path: Path) -> None:
    target = _broken(tmp_path, lambda t: None)
    with open(target / "trunk" / "circles.txt", "wb") as handle:
        handle.truncate(100 * 1024 * 1024)  # sparse: no 100 MB is written or read
    with pytest.raises(TreeFormatError, match="circles.txt: file is 105 MB, larger than"):
        load_tree(target)


def test_a_mesh_object_with_no_faces_and_a_wrong_layout(tmp_path: Path) -> None:
    target = _broken(tmp_path, lambda t: (t / "tree.obj").write_text("o trunk\nv 0 0 0\n"))
    with pytest.raises(TreeFormatError, match="tree.obj: no faces"):
        load_tree(target)
    wrong = tmp_path / "wrong"
    (wrong / "some" / "folder").mkdir(parents=True)
    (wrong / "notes.txt").write_text("hello")
    with pytest.raises(TreeFormatError, match="not a tree"):
        load_tree(wrong)


@settings(max_examples=60, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(name=st.sampled_from(["tree.json", "trunk/circles.txt", "branches/1/circles.txt", "branches/1/cylinder.txt",
                             "tree.obj", "truth.json"]),
       junk=st.one_of(st.binary(max_size=300), st.text(max_size=300).map(str.encode),
                      st.lists(st.sampled_from(["0", "1", "-1", "nan", "inf", "1e308", "x", " ", "\n", "#", "{",
                                                "}", '"', ":", "[", "]", ",", "f", "v", "o", "/"]),
                               max_size=80).map(lambda parts: "".join(parts).encode())))
def test_generated_junk_in_any_file_gives_only_tree_format_errors(tmp_path_factory, name: str, junk: bytes) -> None:
    target = tmp_path_factory.mktemp("junk") / "t"
    write_tree_dir(simple_tree(2), target, sides=4)
    (target / name).write_bytes(junk)
    try:
        tree = load_tree(target)
    except TreeFormatError as exc:
        assert "\n" not in str(exc) and exc.path.name in (Path(name).name, "tree.json", "truth.json", "t")
    else:  # junk that happens to be valid must still give a sound tree
        assert all(np.isfinite(b.circles.radii).all() and (b.circles.radii > 0).all() for b in tree.branches)
