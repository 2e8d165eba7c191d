"""TreeQSM cylinder tables: the real one in shared/real/qsm and hand-made defects."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from prunevis.errors import TreeFormatError
from prunevis.model import load_tree
from prunevis.model.layouts import detect_layout
from prunevis.model.qsm import branch_circles, read
from prunevis.model.sniff import sniff

from ..conftest import real_path

ROW = "{r} {l} {x} {y} {z} {ax} {ay} {az} {parent} 0 0 {r} {branch} {order} {pos}"


def _row(r, l, start, axis, parent, branch, order, pos):
    return ROW.format(r=r, l=l, x=start[0], y=start[1], z=start[2], ax=axis[0], ay=axis[1], az=axis[2],
                      parent=parent, branch=branch, order=order, pos=pos)


def _table(tmp_path: Path, extra: str = "", header: bool = False) -> Path:
    lines = ["radius length start_x start_y start_z axis_x axis_y axis_z parent extension added "
             "UnmodRadius branch BranchOrder PositionInBranch"] if header else []
    lines += [_row(0.05, 0.5, (0, 0, 0), (0, 0, 1), 0, 1, 0, 1),
              _row(0.04, 0.5, (0, 0, 0.5), (0, 0, 1), 1, 1, 0, 2),
              # branch 2 leaves the first trunk cylinder's surface along +x: 2 cm then 3 cm cylinders
              _row(0.012, 0.02, (0.05, 0, 0.3), (1, 0, 0), 1, 2, 1, 1),
              _row(0.008, 0.03, (0.07, 0, 0.3), (1, 0, 0), 3, 2, 1, 2),
              # a second-order twig is not a primary branch
              _row(0.004, 0.1, (0.08, 0, 0.3), (0, 1, 0), 4, 3, 2, 1)]
    path = tmp_path / "qsm.txt"
    path.write_text("\n".join(lines) + "\n" + extra)
    return path


def test_hand_made_table_reads_trunk_and_primary_branches(tmp_path):
    for header in (False, True):
        tree = load_tree(_table(tmp_path, header=header))
        assert detect_layout(tmp_path / "qsm.txt").name == "treeqsm"
        np.testing.assert_allclose(tree.trunk.circles.centers[:, 2], [0, 0.5, 1.0])
        np.testing.assert_allclose(tree.trunk.circles.radii, [0.05, 0.04, 0.04])
        assert tree.branch_ids == [2]
        b = tree.branch(2)
        # 2.5 cm along the chain lies in the second cylinder, between the mid-points 1 cm (r 12 mm) and
        # 3.5 cm (r 8 mm): r = 12 - 4 * 1.5 / 2.5 = 9.6 mm
        np.testing.assert_allclose(b.circles.centers[0], [0.075, 0, 0.3])
        assert b.diameter == pytest.approx(2 * 0.0096)
        np.testing.assert_allclose(b.circles.centers[-1], [0.10, 0, 0.3])
        assert b.cylinder is not None and b.cylinder.radius == pytest.approx(0.012)
        np.testing.assert_allclose(b.cylinder.axis, [1, 0, 0])


def test_branch_shorter_than_offset_uses_its_end():
    c = branch_circles(np.zeros((1, 3)), np.array([[0.0, 0, 1]]), np.array([0.01]), np.array([0.003]))
    assert len(c) == 1 and c.centers[0, 2] == pytest.approx(0.01) and c.radii[0] == pytest.approx(0.003)


@pytest.mark.parametrize("extra, line, reason", [
    ("1 2 3\n", 6, "expected 15 numbers"),
    (_row(0.01, 0.1, (0, 0, 0), (0, 0, 1), 1, 4, 1, 1).replace("0.01 ", "abc ", 1) + "\n", 6, "not a number"),
    (_row(-0.01, 0.1, (0, 0, 0), (0, 0, 1), 1, 4, 1, 1) + "\n", 6, "radius must be positive"),
    (_row(0.01, 0.0, (0, 0, 0), (0, 0, 1), 1, 4, 1, 1) + "\n", 6, "length must be positive"),
    (_row(0.01, 0.1, (0, 0, 0), (0, 0, 0), 1, 4, 1, 1) + "\n", 6, "axis has zero length"),
    (_row(0.01, 0.1, (0, 0, 0), (0, 0, 1), 1, 4, 1.5, 1) + "\n", 6, "integers"),
])
def test_bad_rows_name_file_and_line(tmp_path, extra, line, reason):
    path = _table(tmp_path, extra)
    with pytest.raises(TreeFormatError) as err:
        read(path)
    assert err.value.line == line and reason in err.value.reason and err.value.path == path
    assert f"qsm.txt:{line}" in str(err.value)


def test_table_without_trunk_and_non_tables(tmp_path):
    path = tmp_path / "twigs.txt"
    path.write_text(_row(0.01, 0.1, (0, 0, 0), (0, 0, 1), 0, 2, 1, 1) + "\n")
    with pytest.raises(TreeFormatError, match="no trunk"):
        read(path)
    (tmp_path / "notes.txt").write_text("hello world\n")
    assert sniff(tmp_path / "notes.txt") != "treeqsm" and sniff(tmp_path) is None
    (tmp_path / "empty.txt").write_text("")
    with pytest.raises(TreeFormatError, match="no cylinders"):
        read(tmp_path / "empty.txt")


def test_real_treeqsm_table_opens():
    path = real_path("qsm", "Tree_1_TreeQSM.txt")
    tree = load_tree(path)
    table = np.loadtxt(path)
    assert len(table) == 2271
    assert len(tree.trunk.circles) == int((table[:, 13] == 0).sum()) + 1
    assert tree.branch_ids == sorted(np.unique(table[table[:, 13] == 1, 12]).astype(int).tolist())
    assert len(tree.branches) == 9
    assert tree.ground_z == pytest.approx(table[0, 4])
    for b in tree.branches:
        rows = table[(table[:, 12] == b.id)]
        rows = rows[np.argsort(rows[:, 14])]
        # the first circle is 2.5 cm from the union along the branch (or at its end when shorter)
        along = float(np.linalg.norm(b.circles.centers[0] - rows[0, 2:5]))
        assert along == pytest.approx(min(0.025, rows[:, 1].sum()), abs=1e-4)
        assert rows[:, 0].min() - 1e-9 <= b.diameter / 2 <= rows[:, 0].max() + 1e-9


def test_real_table_through_info_verb(capsys):
    from prunevis.cli import main

    assert main(["info", str(real_path("qsm", "Tree_1_TreeQSM.txt"))]) == 0
    out = capsys.readouterr().out
    assert "9 primary branches" in out
