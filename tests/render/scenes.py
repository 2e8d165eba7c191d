"""Scenes with approved images: each returns (tree, camera, state) or skips when its data is absent."""

from __future__ import annotations

from collections.abc import Callable

from prunevis.render.camera import OrbitCamera, default_camera
from prunevis.render.state import ViewState
from tests.conftest import REAL, simple_tree


def simple_selected():
    tree = simple_tree()
    return tree, default_camera(tree, -60.0, 20.0), ViewState(selected=(0, 2), current=2, hover=1)


def synth_rank():
    from prunevis.synth.tree import generate_tree

    tree = generate_tree(5)
    return tree, default_camera(tree, -90.0, 12.0), ViewState(highlight_rank=True, cut=frozenset([tree.branch_ids[0]]))


def tree4_analyze():
    from prunevis.model import load_tree

    tree = load_tree(REAL / "treeviz" / "tree4")
    ids = tree.branch_ids
    return tree, default_camera(tree, 30.0, 15.0), ViewState(selected=(ids[1], ids[4]), current=ids[4], analyze=True)


def tree4_default():
    from prunevis.model import load_tree

    tree = load_tree(REAL / "treeviz" / "tree4")
    return tree, default_camera(tree), ViewState()


SCENES: dict[str, Callable[[], tuple[object, OrbitCamera, ViewState]]] = {
    "simple_selected": simple_selected,
    "synth_rank": synth_rank,
    "tree4_default": tree4_default,
    "tree4_analyze": tree4_analyze,
}
NEEDS_REAL = {"tree4_default", "tree4_analyze"}
