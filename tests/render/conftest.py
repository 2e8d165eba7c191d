"""Headless GL for the renderer tests: one EGL (or OSMesa) context per module, chosen before OpenGL is imported."""

from __future__ import annotations

import pytest

from prunevis.errors import PrunevisError
from prunevis.render.headless import prepare_platform
from tests.conftest import simple_tree, skip_unless_ci

try:
    BACKEND = prepare_platform("auto")
except PrunevisError as exc:  # OpenGL already imported for a window: these tests need their own process
    BACKEND = None
    REASON = str(exc)

SIZE = (320, 200)


@pytest.fixture(scope="module")
def gl_context():
    if BACKEND is None:
        skip_unless_ci(f"headless GL unavailable in this process: {REASON} (run tests/render with "
                       "PYOPENGL_PLATFORM=egl)")
    from prunevis.render.headless import HeadlessContext

    ctx = HeadlessContext(SIZE, BACKEND)
    yield ctx
    ctx.release()


@pytest.fixture
def renderer(gl_context):
    from prunevis.render.renderer import TreeRenderer

    r = TreeRenderer()
    yield r
    gl_context.make_current()
    r.release()


@pytest.fixture
def tree():  # noqa: ANN201
    """The small exact tree most pixel tests draw."""
    return simple_tree()
