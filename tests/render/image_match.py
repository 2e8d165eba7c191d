"""Compare a rendered image with its approved PNG within a tolerance (after vispy's assert_image_match)."""

from __future__ import annotations

import tempfile
from pathlib import Path

import numpy as np

APPROVED = Path(__file__).resolve().parent / "approved"
FAILED = Path(tempfile.gettempdir()) / "prunevis-render-failed"  # outside the repository


def image_difference(a: np.ndarray, b: np.ndarray, level: int = 24) -> tuple[float, float]:
    """(mean absolute difference in levels, fraction of pixels whose largest channel differs by > ``level``)."""
    if a.shape != b.shape:
        raise AssertionError(f"image shapes differ: {a.shape} vs {b.shape}")
    diff = np.abs(a.astype(np.int16) - b.astype(np.int16))
    return float(diff.mean()), float((diff.max(axis=-1) > level).mean())


def assert_image_match(image: np.ndarray, name: str, mean_tol: float = 2.0, fraction_tol: float = 0.01) -> None:
    """Fail unless ``image`` (h, w, 3) uint8 is close to approved/<name>.png; a failing image is saved
    to <tmp>/prunevis-render-failed/<name>.png for a look (regenerate approvals with python -m tests.render.approve)."""
    from PIL import Image

    path = APPROVED / f"{name}.png"
    if not path.exists():
        raise AssertionError(f"{path} is missing: run python -m tests.render.approve")
    approved = np.asarray(Image.open(path).convert("RGB"))
    mean, fraction = image_difference(image, approved)
    if mean > mean_tol or fraction > fraction_tol:
        FAILED.mkdir(exist_ok=True)
        Image.fromarray(image).save(FAILED / f"{name}.png")
        raise AssertionError(f"{name}: differs from {path} (mean {mean:.2f} levels, {fraction:.2%} of pixels "
                             f"off by more than 24; tolerance {mean_tol}, {fraction_tol:.0%}); "
                             f"see {FAILED / (name + '.png')}")
