"""Colours of the renderer (linear 0..1 RGB): outlines, diameter rank, background, ground, bark."""

from __future__ import annotations

import numpy as np

CURRENT = (1.0, 0.62, 0.0)  # yellow-orange outline of the current branch
SELECTED = (0.0, 0.62, 1.0)  # cyan-blue outline of the other selected branches
HOVER = (1.0, 1.0, 1.0)  # white outline of the branch under the mouse
REFERENCE = (1.0, 0.0, 0.85)  # magenta outline of a reference cut (training) that is not also selected
REFERENCE_AGREED = (0.1, 0.9, 0.25)  # green outline of a reference cut that is also selected (the trainee's)
RANK_THICKEST = (1.0, 0.0, 0.0)  # red: the thickest branch with "highlight diameter rank"
RANK_THINNEST = (0.0, 0.85, 0.0)  # green: the thinnest

SKY_TOP = (0.22, 0.38, 0.66)  # cube-map background: zenith ...
SKY_HORIZON = (0.80, 0.86, 0.93)  # ... horizon ...
SKY_BOTTOM = (0.30, 0.30, 0.32)  # ... and nadir
GROUND = (0.52, 0.47, 0.38)  # lit ground
BARK_DARK = (0.20, 0.14, 0.10)
BARK_LIGHT = (0.50, 0.40, 0.31)
LABEL = (1.0, 1.0, 1.0)


def rank_colors(diameters: np.ndarray) -> np.ndarray:
    """(n, 3) colours by diameter rank: thickest red, thinnest green, linear in rank between.

    diameters : (n,) metres. Ties keep their input order (a stable sort), so the result is deterministic.
    """
    d = np.asarray(diameters, dtype=np.float64).reshape(-1)
    n = len(d)
    if n == 0:
        return np.zeros((0, 3))
    order = np.argsort(-d, kind="stable")
    rank = np.empty(n)
    rank[order] = np.arange(n)
    t = (rank / max(n - 1, 1))[:, None]
    return (1 - t) * np.array(RANK_THICKEST) + t * np.array(RANK_THINNEST)
