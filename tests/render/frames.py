"""Drawing a frame in the headless context and reading colours at a branch's pixels."""

from __future__ import annotations

import numpy as np

from prunevis.render.state import ViewState


def draw(ctx, renderer, camera, state=None):  # noqa: ANN001, ANN201
    """One frame of ``renderer`` into the test context; the read-back image (h, w, 3) uint8."""
    renderer.draw(ctx.width, ctx.height, camera, state or ViewState(), ctx.fbo)
    return ctx.read()


def branch_pixels(tree, branch_id, camera, ctx, fractions=(0.4, 0.55, 0.7)):  # noqa: ANN001, ANN201
    """(k, 2) integer pixel positions (x, y) of points along a branch's centre line."""
    c = tree.branch(branch_id).circles.centers
    s = np.linspace(0, 1, len(c))
    points = np.column_stack([np.interp(fractions, s, c[:, k]) for k in range(3)])
    return np.floor(camera.project(points, ctx.width, ctx.height)).astype(int)


def near_color(image, xy, rgb, radius=6, max_distance=60.0):  # noqa: ANN001, ANN201
    """How many pixels within ``radius`` of the positions ``xy`` are within ``max_distance`` of ``rgb``."""
    target = np.array(rgb) * 255.0
    count = 0
    for x, y in xy:
        patch = image[max(y - radius, 0):y + radius + 1, max(x - radius, 0):x + radius + 1].astype(float)
        count += int((np.linalg.norm(patch - target, axis=-1) < max_distance).sum())
    return count
