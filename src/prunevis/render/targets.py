"""Off-screen targets of the renderer: the scene (colour + part-ID + depth), the sky image and the shadow map."""

from __future__ import annotations

import numpy as np
from OpenGL import GL

from ..errors import PrunevisError


def _check(what: str) -> None:
    status = GL.glCheckFramebufferStatus(GL.GL_FRAMEBUFFER)
    if status != GL.GL_FRAMEBUFFER_COMPLETE:
        raise PrunevisError(f"{what} framebuffer is incomplete (status 0x{int(status):x})")


_BLACK = np.array([0, 0, 0, 1], np.float32)
_ZERO_ID = np.zeros(4, np.int32)
_COLOR_AND_IDS = np.array([GL.GL_COLOR_ATTACHMENT0, GL.GL_COLOR_ATTACHMENT1], np.uint32)
_COLOR_ONLY = np.array([GL.GL_COLOR_ATTACHMENT0, GL.GL_NONE], np.uint32)


class SkyTarget:
    """The background image (RGBA8 texture) of ``width`` x ``height`` pixels, kept between frames; ``key``
    says which view it was drawn for."""

    def __init__(self, width: int, height: int) -> None:
        self.width, self.height = width, height
        self.key: bytes | None = None
        self.fbo = int(GL.glGenFramebuffers(1))
        self.color = int(GL.glGenTextures(1))
        GL.glBindTexture(GL.GL_TEXTURE_2D, self.color)
        GL.glTexImage2D(GL.GL_TEXTURE_2D, 0, GL.GL_RGBA8, width, height, 0, GL.GL_RGBA, GL.GL_UNSIGNED_BYTE, None)
        GL.glTexParameteri(GL.GL_TEXTURE_2D, GL.GL_TEXTURE_MIN_FILTER, GL.GL_NEAREST)
        GL.glTexParameteri(GL.GL_TEXTURE_2D, GL.GL_TEXTURE_MAG_FILTER, GL.GL_NEAREST)
        GL.glBindFramebuffer(GL.GL_FRAMEBUFFER, self.fbo)
        GL.glFramebufferTexture2D(GL.GL_FRAMEBUFFER, GL.GL_COLOR_ATTACHMENT0, GL.GL_TEXTURE_2D, self.color, 0)
        GL.glDrawBuffer(GL.GL_COLOR_ATTACHMENT0)
        _check("sky")

    def bind(self) -> None:
        GL.glBindFramebuffer(GL.GL_FRAMEBUFFER, self.fbo)
        GL.glViewport(0, 0, self.width, self.height)

    def release(self) -> None:
        GL.glDeleteFramebuffers(1, [self.fbo])
        GL.glDeleteTextures(1, [self.color])


class SceneTarget:
    """Colour (RGBA8 texture), part ID (R32I texture) and depth-stencil of ``width`` x ``height`` pixels;
    ``outline_fbo`` has the same colour and depth-stencil without the IDs."""

    def __init__(self, width: int, height: int) -> None:
        self.width, self.height = width, height
        self.fbo = int(GL.glGenFramebuffers(1))
        self.color, self.ids = (int(t) for t in GL.glGenTextures(2))
        self.depth = int(GL.glGenRenderbuffers(1))
        GL.glBindFramebuffer(GL.GL_FRAMEBUFFER, self.fbo)
        for tex, internal, fmt, kind in ((self.color, GL.GL_RGBA8, GL.GL_RGBA, GL.GL_UNSIGNED_BYTE),
                                         (self.ids, GL.GL_R32I, GL.GL_RED_INTEGER, GL.GL_INT)):
            GL.glBindTexture(GL.GL_TEXTURE_2D, tex)
            GL.glTexImage2D(GL.GL_TEXTURE_2D, 0, internal, width, height, 0, fmt, kind, None)
            GL.glTexParameteri(GL.GL_TEXTURE_2D, GL.GL_TEXTURE_MIN_FILTER, GL.GL_NEAREST)
            GL.glTexParameteri(GL.GL_TEXTURE_2D, GL.GL_TEXTURE_MAG_FILTER, GL.GL_NEAREST)
        GL.glFramebufferTexture2D(GL.GL_FRAMEBUFFER, GL.GL_COLOR_ATTACHMENT0, GL.GL_TEXTURE_2D, self.color, 0)
        GL.glFramebufferTexture2D(GL.GL_FRAMEBUFFER, GL.GL_COLOR_ATTACHMENT1, GL.GL_TEXTURE_2D, self.ids, 0)
        GL.glBindRenderbuffer(GL.GL_RENDERBUFFER, self.depth)
        GL.glRenderbufferStorage(GL.GL_RENDERBUFFER, GL.GL_DEPTH24_STENCIL8, width, height)
        GL.glFramebufferRenderbuffer(GL.GL_FRAMEBUFFER, GL.GL_DEPTH_STENCIL_ATTACHMENT, GL.GL_RENDERBUFFER,
                                     self.depth)
        GL.glDrawBuffers(2, _COLOR_AND_IDS)
        _check("scene")
        # the same colour and depth-stencil without the IDs: the contour passes draw here while reading IDs
        self.outline_fbo = int(GL.glGenFramebuffers(1))
        GL.glBindFramebuffer(GL.GL_FRAMEBUFFER, self.outline_fbo)
        GL.glFramebufferTexture2D(GL.GL_FRAMEBUFFER, GL.GL_COLOR_ATTACHMENT0, GL.GL_TEXTURE_2D, self.color, 0)
        GL.glFramebufferRenderbuffer(GL.GL_FRAMEBUFFER, GL.GL_DEPTH_STENCIL_ATTACHMENT, GL.GL_RENDERBUFFER,
                                     self.depth)
        GL.glDrawBuffer(GL.GL_COLOR_ATTACHMENT0)
        _check("outline")

    def bind(self) -> None:
        GL.glBindFramebuffer(GL.GL_FRAMEBUFFER, self.fbo)
        GL.glViewport(0, 0, self.width, self.height)

    def clear(self, color: bool = True) -> None:
        """Clear IDs and depth, and the colour unless ``color`` is False (a sky image is copied in instead)."""
        if color:
            GL.glClearBufferfv(GL.GL_COLOR, 0, _BLACK)
        GL.glClearBufferiv(GL.GL_COLOR, 1, _ZERO_ID)
        GL.glClearBufferfi(GL.GL_DEPTH_STENCIL, 0, 1.0, 0)

    def copy_color_from(self, fbo: int) -> None:
        """Colour attachment 0 of framebuffer ``fbo`` (same size) into this colour image, IDs untouched."""
        GL.glBindFramebuffer(GL.GL_READ_FRAMEBUFFER, fbo)
        GL.glBindFramebuffer(GL.GL_DRAW_FRAMEBUFFER, self.fbo)
        GL.glDrawBuffers(2, _COLOR_ONLY)  # a blit writes every draw buffer, and IDs are integers
        GL.glBlitFramebuffer(0, 0, self.width, self.height, 0, 0, self.width, self.height, GL.GL_COLOR_BUFFER_BIT,
                             GL.GL_NEAREST)
        GL.glDrawBuffers(2, _COLOR_AND_IDS)
        GL.glBindFramebuffer(GL.GL_FRAMEBUFFER, self.fbo)

    def read_id(self, x: int, y_gl: int) -> int:
        """Part index + 1 at GL pixel (x, y_gl) (origin bottom-left); 0 = background or ground."""
        GL.glBindFramebuffer(GL.GL_READ_FRAMEBUFFER, self.fbo)
        GL.glReadBuffer(GL.GL_COLOR_ATTACHMENT1)
        GL.glPixelStorei(GL.GL_PACK_ALIGNMENT, 4)
        data = GL.glReadPixels(x, y_gl, 1, 1, GL.GL_RED_INTEGER, GL.GL_INT)
        GL.glReadBuffer(GL.GL_COLOR_ATTACHMENT0)
        return int(np.frombuffer(data, dtype=np.int32)[0])

    def read_ids(self) -> np.ndarray:
        """(h, w) int32 part index + 1 of every pixel, top row first."""
        GL.glBindFramebuffer(GL.GL_READ_FRAMEBUFFER, self.fbo)
        GL.glReadBuffer(GL.GL_COLOR_ATTACHMENT1)
        GL.glPixelStorei(GL.GL_PACK_ALIGNMENT, 4)
        data = GL.glReadPixels(0, 0, self.width, self.height, GL.GL_RED_INTEGER, GL.GL_INT)
        GL.glReadBuffer(GL.GL_COLOR_ATTACHMENT0)
        return np.frombuffer(data, dtype=np.int32).reshape(self.height, self.width)[::-1].copy()

    def release(self) -> None:
        GL.glDeleteFramebuffers(2, [self.fbo, self.outline_fbo])
        GL.glDeleteTextures(2, [self.color, self.ids])
        GL.glDeleteRenderbuffers(1, [self.depth])


class ShadowTarget:
    """A square depth texture (compare mode on, for sampler2DShadow) seen from the light."""

    def __init__(self, size: int = 2048) -> None:
        self.size = size
        self.fbo = int(GL.glGenFramebuffers(1))
        self.depth = int(GL.glGenTextures(1))
        GL.glBindTexture(GL.GL_TEXTURE_2D, self.depth)
        GL.glTexImage2D(GL.GL_TEXTURE_2D, 0, GL.GL_DEPTH_COMPONENT24, size, size, 0, GL.GL_DEPTH_COMPONENT,
                        GL.GL_FLOAT, None)
        for pname, value in ((GL.GL_TEXTURE_MIN_FILTER, GL.GL_LINEAR), (GL.GL_TEXTURE_MAG_FILTER, GL.GL_LINEAR),
                             (GL.GL_TEXTURE_WRAP_S, GL.GL_CLAMP_TO_EDGE), (GL.GL_TEXTURE_WRAP_T, GL.GL_CLAMP_TO_EDGE),
                             (GL.GL_TEXTURE_COMPARE_MODE, GL.GL_COMPARE_REF_TO_TEXTURE),
                             (GL.GL_TEXTURE_COMPARE_FUNC, GL.GL_LEQUAL)):
            GL.glTexParameteri(GL.GL_TEXTURE_2D, pname, value)
        GL.glBindFramebuffer(GL.GL_FRAMEBUFFER, self.fbo)
        GL.glFramebufferTexture2D(GL.GL_FRAMEBUFFER, GL.GL_DEPTH_ATTACHMENT, GL.GL_TEXTURE_2D, self.depth, 0)
        GL.glDrawBuffer(GL.GL_NONE)
        GL.glReadBuffer(GL.GL_NONE)
        _check("shadow")

    def bind(self) -> None:
        GL.glBindFramebuffer(GL.GL_FRAMEBUFFER, self.fbo)
        GL.glViewport(0, 0, self.size, self.size)
        GL.glClear(GL.GL_DEPTH_BUFFER_BIT)

    def release(self) -> None:
        GL.glDeleteFramebuffers(1, [self.fbo])
        GL.glDeleteTextures(1, [self.depth])
