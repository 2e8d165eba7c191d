"""Shared fixtures: real data in ../shared/real (read in place) and synthetic trees."""

from __future__ import annotations

import os
from pathlib import Path

import numpy as np
import pytest

from prunevis.model import Branch, Cylinder, StackedCircles, Tree, Trunk

REAL = Path(__file__).resolve().parents[1].parent / "shared" / "real"
TREEVIZ_SMALL = Path(__file__).resolve().parent / "fixtures" / "treeviz-small"  # trimmed TreeViz tree1 (MIT)


def real_path(*parts: str) -> Path:
    """A path under ../shared/real, read in place. Missing: a skip on a clone of the repository alone, a
    failure under CI (which has the data beside every checkout), so missing data never passes as skipped."""
    path = REAL.joinpath(*parts)
    if not path.exists():
        reason = f"real data {path} is not present (it lives outside the repository, in shared/real)"
        if os.environ.get("CI"):
            pytest.fail(f"{reason}; CI must have it")
        pytest.skip(reason)
    return path


@pytest.fixture
def treeviz_small() -> Path:
    """A TreeViz directory inside the repository (tests/fixtures/treeviz-small: tree1 trimmed, 15 branches
    with circles, cylinders and decimated meshes, 3 photos), for tests that need any real TreeViz tree."""
    return TREEVIZ_SMALL


@pytest.fixture
def tree4() -> Path:
    return real_path("treeviz", "tree4")


@pytest.fixture
def tree1() -> Path:
    return real_path("treeviz", "tree1")


def simple_tree(n_branches: int = 4, trunk_radius: float = 0.03) -> Tree:
    """A vertical trunk (1.5 m) with horizontal-ish branches around it; exact geometry for tests."""
    z = np.linspace(0.0, 1.5, 16)
    trunk = Trunk(StackedCircles(np.column_stack([np.zeros_like(z), np.zeros_like(z), z]),
                                 np.linspace(trunk_radius, trunk_radius * 0.5, len(z))))
    branches = []
    for i in range(n_branches):
        az = 2 * np.pi * i / n_branches
        d = np.array([np.cos(az), np.sin(az), 0.3])
        d /= np.linalg.norm(d)
        start = np.array([0, 0, 0.4 + 0.2 * i]) + d * (trunk_radius + 0.025)
        t = np.linspace(0, 0.4, 6)[:, None]
        r = 0.004 + 0.002 * i
        branches.append(Branch(i, StackedCircles(start + t * d, np.linspace(r, r * 0.4, 6)),
                               Cylinder(start, d, r, 0.2)))
    return Tree("simple", trunk, branches)


@pytest.fixture
def small_tree() -> Tree:
    return simple_tree()


def skip_unless_ci(reason: str) -> None:
    """Skip for a missing system capability (headless GL) on a developer's machine; fail in CI, where
    scripts/setup installs it, so a broken install can never pass as skipped tests."""
    import os

    if os.environ.get("CI"):
        pytest.fail(f"{reason} (CI must have it: scripts/setup installs Mesa EGL and OSMesa)")
    pytest.skip(reason)
