"""The overlay picture: missed true branches and spurious ones in their own colours, with a legend.

The picture is rendered by ``render_overlay`` in a child process (``PYOPENGL_PLATFORM=egl``), so this test
process never imports OpenGL."""

from __future__ import annotations

from dataclasses import replace

import numpy as np
import pytest
from PIL import Image

from prunevis.evaluate.overlay import (
    LEGEND_MARGIN_PX,
    MISSED_RGB,
    SPURIOUS_RGB,
    draw_legend,
    legend_entries,
    render_overlay,
)
from prunevis.model import write_tree_dir

from ..conftest import simple_tree, skip_unless_ci
from .helpers import low_branch, without

SIZE = (640, 480)


def _legend_box(image: np.ndarray) -> np.ndarray:
    """The legend's pixels: the dark box from the top-left margin."""
    dark = image.max(axis=2) < 45
    rows = np.flatnonzero(dark[:, LEGEND_MARGIN_PX + 1])
    cols = np.flatnonzero(dark[LEGEND_MARGIN_PX + 1])
    return image[LEGEND_MARGIN_PX:rows.max() + 1, LEGEND_MARGIN_PX:cols.max() + 1]


def _has(image: np.ndarray, rgb: tuple) -> int:
    return int(np.all(image == np.array(rgb, np.uint8), axis=2).sum())


def test_the_legend_names_each_colour_and_its_count():
    entries = legend_entries(truth=True, missed=2, spurious=0)
    assert entries == [("reconstruction", entries[0][1]), ("truth (translucent ghost)", entries[1][1]),
                       ("missed true branch (2)", MISSED_RGB), ("spurious branch (0)", SPURIOUS_RGB)]
    assert legend_entries(False, 3, 1, missed_drawn=False)[1][0] == "missed true branch (3): no geometry to draw"
    image = draw_legend(np.full((300, 400, 3), 200, np.uint8), entries)
    box = _legend_box(image)
    assert _has(box, MISSED_RGB) > 50 and _has(box, SPURIOUS_RGB) > 50
    assert 80 < box.shape[1] < 300 and box.shape[0] < 150  # a box in the corner, not the whole picture
    assert (image[200:, 320:] == 200).all()  # the rest is untouched


def test_missed_and_spurious_branches_are_painted_where_they_are(tmp_path):
    truth = simple_tree(6)
    recon = replace(low_branch(without(truth, {2})), name="recon")
    png = tmp_path / "overlay.png"
    why = render_overlay(write_tree_dir(recon, tmp_path / "recon"), write_tree_dir(truth, tmp_path / "truth"),
                         png, SIZE, missed=[2], spurious=[99])
    if why is not None:
        skip_unless_ci(why)
    image = np.asarray(Image.open(png).convert("RGB"))
    assert image.shape == (SIZE[1], SIZE[0], 3)
    box = _legend_box(image)
    assert _has(box, MISSED_RGB) > 50 and _has(box, SPURIOUS_RGB) > 50

    from prunevis.render.camera import OrbitCamera, tree_bounds

    camera = OrbitCamera()  # the camera the picture was made with
    (lo, hi), (tlo, thi) = tree_bounds(recon), tree_bounds(truth)
    camera.fit(np.minimum(lo, tlo), np.maximum(hi, thi))

    def colours_along(branch) -> np.ndarray:
        xy = camera.project(branch.circles.centers[1:-1], *SIZE).round().astype(int)
        return image[xy[:, 1], xy[:, 0]]

    assert (colours_along(truth.branch(2)) == MISSED_RGB).all()
    assert (colours_along(recon.branch(99)) == SPURIOUS_RGB).all()
    for bid in (0, 1, 3, 4, 5):  # matched branches keep their bark
        along = colours_along(recon.branch(bid))
        assert not (along == MISSED_RGB).all(axis=1).any() and not (along == SPURIOUS_RGB).all(axis=1).any()
    painted = _has(image, MISSED_RGB) + _has(image, SPURIOUS_RGB) - _has(box, MISSED_RGB) - _has(box, SPURIOUS_RGB)
    assert painted > 200


@pytest.mark.parametrize("truth_given", [True, False])
def test_a_legend_whenever_there_is_a_truth(tmp_path, truth_given):
    path = write_tree_dir(simple_tree(4), tmp_path / "tree")
    png = tmp_path / "o.png"
    why = render_overlay(path, path if truth_given else None, png, SIZE)
    if why is not None:
        skip_unless_ci(why)
    image = np.asarray(Image.open(png).convert("RGB"))
    corner = image[:SIZE[1] // 3, :SIZE[0] // 2]
    for rgb in (MISSED_RGB, SPURIOUS_RGB):  # the swatches, in the legend only: nothing is painted
        assert _has(image, rgb) == _has(corner, rgb)
        assert (_has(corner, rgb) > 50) == truth_given
