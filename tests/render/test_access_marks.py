"""Access marks: the discs (green reachable, red blocked) at the projected cut points, the tool along the
current cut's path, and ``prunevis render --access`` drawing them headless."""

from __future__ import annotations

import numpy as np
from PIL import Image

from prunevis.cli import main
from prunevis.model import write_tree_dir
from prunevis.render.access_marks import BLOCKED, REACHABLE, TOOL, access_caption, draw_access, tool_outline
from prunevis.render.camera import default_camera
from tests.geometry.access_trees import shield_tree


def _cut(branch, point, approach, order, reachable, blocked=()):
    return {"branch": branch, "cut_point_m": point, "approach": approach,
            "access": {"order": order, "reachable": reachable, "clearance_m": 0.01 if reachable else -0.01,
                       "blocked_by": list(blocked)}}


def _near(image, xy, colour, radius=2):
    x, y = (int(round(v)) for v in xy)
    patch = image[y - radius:y + radius + 1, x - radius:x + radius + 1].reshape(-1, 3).astype(int)
    return (np.abs(patch - np.array(colour)).max(axis=1) < 40).any()


def test_marks_and_tool_land_where_the_cuts_project():
    tree = shield_tree()
    camera = default_camera(tree, -90, 10)
    cuts = [_cut(1, [0.06, 0, 1.0], [-1, 0, 0], 1, True), _cut(3, [-0.02, 0, 0.6], [1, 0, 0], 2, False, ["trunk"])]
    tool = {"radius_m": 0.015, "standoff_m": 0.3}
    blank = np.full((400, 600, 3), 128, np.uint8)
    image = draw_access(blank, camera, cuts, tool, current=1)
    xy = camera.project(np.array([c["cut_point_m"] for c in cuts]), 600, 400)
    assert _near(image, xy[0], REACHABLE) and _near(image, xy[1], BLOCKED)
    start, tip = tool_outline(cuts[0], tool)
    mid = camera.project(0.5 * (start + tip), 600, 400)[0]
    colour = 0.67 * np.array(TOOL) + 0.33 * 128  # drawn at alpha 170 over grey
    assert _near(image, mid, colour.astype(int))
    assert access_caption(cuts[1]) == "2: branch 3 blocked by trunk" and access_caption(cuts[0]) == "1: branch 1"
    assert access_caption(_cut(4, [0, 0, 1], [1, 0, 0], 3, False, ["trunk", 7])) == \
        "3: branch 4 blocked by trunk, branch 7"
    assert (image == blank).all(axis=2).mean() > 0.9  # marks, not a repaint


def test_render_access_cli(gl_context, tmp_path, capsys):
    tree_dir = write_tree_dir(shield_tree(), tmp_path / "shield")
    out, plain = tmp_path / "acc.png", tmp_path / "plain.png"
    args = ["render", str(tree_dir), "--size", "240x160", "--azimuth", "-90", "--elevation", "10"]
    assert main([*args, "--out", str(out), "--access", "--select", "1,2,3"]) == 0
    assert main([*args, "--out", str(plain)]) == 0
    a, b = np.asarray(Image.open(out)), np.asarray(Image.open(plain))
    changed = np.abs(a.astype(int) - b.astype(int)).max(axis=2) > 30
    assert changed.any()
    reds = (np.abs(a.astype(int) - np.array(BLOCKED)).max(axis=2) < 40) & changed
    assert reds.any()  # branch 3 is blocked by the trunk
