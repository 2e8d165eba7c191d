"""Programs: a uniform the GLSL does not declare is an error; the passes leave GL state as they found it."""

from __future__ import annotations

import pytest

from prunevis.render.gl import declared_uniforms


def test_declared_uniforms_are_read_from_the_source() -> None:
    source = "#version 330 core\nuniform mat4 u_view_proj;\n  uniform sampler2D u_bark;  // bark\nin vec3 p;\n"
    assert declared_uniforms(source) == {"u_view_proj", "u_bark"}


def test_set_raises_on_an_undeclared_uniform(gl_context) -> None:  # noqa: ANN001
    from OpenGL import GL

    from prunevis.render.gl import Program

    prog = Program("tree")
    try:
        prog.use()
        prog.set("u_view_proj", [[1.0, 0, 0, 0], [0, 1.0, 0, 0], [0, 0, 1.0, 0], [0, 0, 0, 1.0]])
        with pytest.raises(ValueError, match="no uniform 'u_sky_image'"):
            prog.set("u_sky_image", 6)
    finally:
        GL.glUseProgram(0)
        prog.delete()


def test_a_frame_leaves_blend_stencil_scissor_and_offset_off(gl_context, renderer, tree) -> None:  # noqa: ANN001
    from OpenGL import GL

    from prunevis.render.camera import default_camera
    from prunevis.render.state import ViewState

    from .frames import draw

    renderer.set_tree(tree)
    camera = default_camera(tree)
    draw(gl_context, renderer, camera, ViewState(selected=(1,), overlay=tree))
    renderer.pick(gl_context.width // 2, gl_context.height // 2, gl_context.width, gl_context.height, camera,
                  ViewState())
    for cap in (GL.GL_BLEND, GL.GL_STENCIL_TEST, GL.GL_SCISSOR_TEST, GL.GL_POLYGON_OFFSET_FILL):
        assert not GL.glIsEnabled(cap), cap
    assert GL.glGetBooleanv(GL.GL_DEPTH_WRITEMASK)
