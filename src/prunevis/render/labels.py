"""Branch id labels for headless pictures (the window draws its own with Qt text at the same anchors)."""

from __future__ import annotations

from typing import Any

import numpy as np

from ..model import Branch, Tree
from . import colors
from .camera import OrbitCamera
from .state import ViewState


def label_anchor(branch: Branch) -> np.ndarray:
    """(3,) metres where a branch's id label goes, on what is drawn: the mesh vertex nearest the mesh's
    centroid, or (no mesh) the circle centre two thirds of the way along."""
    if branch.mesh is not None and len(branch.mesh.vertices):
        verts = branch.mesh.vertices
        return verts[int(np.argmin(np.linalg.norm(verts - verts.mean(axis=0), axis=1)))]
    centers = branch.circles.centers
    return centers[min(len(centers) - 1, (2 * len(centers)) // 3)]


def visible_labels(tree: Tree, camera: OrbitCamera, state: ViewState, width: int, height: int) -> dict[int, tuple]:
    """{branch id: (x, y) pixels, top-left origin} for the branches drawn (not cut; selected with Analyze)."""
    shown = set(state.selected) | ({state.current} if state.current is not None else set())
    branches = [b for b in tree.branches if b.id not in state.cut and (not state.analyze or b.id in shown)]
    if not branches:
        return {}
    xy = camera.project(np.array([label_anchor(b) for b in branches]), width, height)
    return {b.id: (float(x), float(y)) for b, (x, y) in zip(branches, xy)}


def text_canvas(image: np.ndarray, font_px: int) -> tuple[Any, Any, Any]:
    """A PIL picture of ``image`` (h, w, 3) uint8, an RGBA drawer on it and the default font at ``font_px``
    (at least 10) pixels, for the marks drawn over a rendered frame."""
    from PIL import Image, ImageDraw, ImageFont

    picture = Image.fromarray(image)
    draw = ImageDraw.Draw(picture, "RGBA")
    try:
        font = ImageFont.load_default(size=max(10, font_px))
    except TypeError:  # Pillow without scalable default font
        font = ImageFont.load_default()
    return picture, draw, font


def draw_labels(image: np.ndarray, tree: Tree, camera: OrbitCamera, state: ViewState) -> np.ndarray:
    """A copy of ``image`` (h, w, 3) uint8 with each drawn branch's id in a dark box at its anchor."""
    h, w = image.shape[:2]
    picture, draw, font = text_canvas(image, h // 45)
    ink = tuple(round(c * 255) for c in colors.LABEL)
    for bid, (x, y) in visible_labels(tree, camera, state, w, h).items():
        left, top, right, bottom = draw.textbbox((x, y), str(bid), font=font, anchor="mm")
        draw.rectangle((left - 3, top - 2, right + 3, bottom + 2), fill=(0, 0, 0, 150))
        draw.text((x, y), str(bid), fill=ink, font=font, anchor="mm")
    return np.asarray(picture).copy()
