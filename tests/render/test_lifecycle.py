"""GL resources: created lazily, freed by release(), no growth over 1,000 frames."""

from __future__ import annotations

import numpy as np
from OpenGL import GL

from prunevis.render.camera import default_camera
from prunevis.render.state import ViewState
from tests.conftest import simple_tree


def _rss_bytes() -> int:
    with open("/proc/self/statm") as f:
        return int(f.read().split()[1]) * 4096


def test_release_frees_and_draw_recreates(gl_context):
    from prunevis.render.renderer import TreeRenderer

    tree = simple_tree()
    camera = default_camera(tree)
    r = TreeRenderer()
    r.set_tree(tree)
    assert r._mesh is None  # nothing is created before the first draw
    r.draw(gl_context.width, gl_context.height, camera, ViewState(), gl_context.fbo)
    first = gl_context.read()
    names = [r._mesh.vbo, r._mesh.ibo]
    textures = [r._bark, r._sky, r._mesh.parts]
    programs = [p.id for p in r._programs.values()]
    r.release()
    assert not any(GL.glIsBuffer(b) for b in names)
    assert not any(GL.glIsTexture(t) for t in textures)
    assert not any(GL.glIsProgram(p) for p in programs)
    r.draw(gl_context.width, gl_context.height, camera, ViewState(), gl_context.fbo)
    assert np.array_equal(gl_context.read(), first)
    r.release()
    r.release()  # twice is harmless


def test_thousand_frames_do_not_grow_memory(gl_context):
    from prunevis.render.headless import HeadlessContext
    from prunevis.render.renderer import TreeRenderer

    tree = simple_tree()
    camera = default_camera(tree)
    with HeadlessContext((64, 40), gl_context.backend) as ctx:
        r = TreeRenderer(shadow_map_size=256)
        r.set_tree(tree)
        states = [ViewState(selected=(k % 4,), current=k % 4, hover=(k + 1) % 4, highlight_rank=k % 2 == 0,
                            cut=frozenset([k % 4]) if k % 3 == 0 else frozenset()) for k in range(12)]

        def frames(n: int, start: int) -> None:
            for k in range(start, start + n):
                camera.orbit(3.0, 0.0)
                r.draw(ctx.width, ctx.height, camera, states[k % len(states)], ctx.fbo)
                ctx.read()
                if k % 50 == 0:
                    r.pick(32, 20, ctx.width, ctx.height, camera, states[k % len(states)])

        frames(100, 0)
        before = _rss_bytes()
        frames(1000, 100)
        grown = _rss_bytes() - before
        r.release()
    gl_context.make_current()
    assert grown < 8 * 1024 * 1024, f"resident memory grew by {grown / 1e6:.1f} MB over 1,000 frames"
