"""Headless OpenGL 3.3 core contexts (Mesa EGL surfaceless, OSMesa fallback) and one-call rendering.

PyOpenGL fixes its platform when ``OpenGL`` is first imported, so the backend must be chosen before
that: :func:`choose_backend` probes EGL with ctypes only (no PyOpenGL import) and
:func:`prepare_platform` sets ``PYOPENGL_PLATFORM``. This is the only module of the renderer that
knows about EGL or OSMesa; the renderer itself draws into whatever context is current (GLX in the
window).
"""

from __future__ import annotations

import contextlib
import ctypes
import ctypes.util
import os
import sys
from collections.abc import Generator, Iterable
from typing import TYPE_CHECKING, Any

import numpy as np

from ..errors import PrunevisError

if TYPE_CHECKING:
    from ..model import Tree
    from .camera import OrbitCamera
    from .renderer import TreeRenderer
    from .state import ViewState

BACKENDS = ("auto", "egl", "osmesa")
EGL_PLATFORM_SURFACELESS_MESA = 0x31DD


def _egl_works() -> bool:
    """True when Mesa's surfaceless EGL display initialises (probed with ctypes, no PyOpenGL)."""
    name = ctypes.util.find_library("EGL") or "libEGL.so.1"
    try:
        egl = ctypes.CDLL(name)
    except OSError:
        return False
    egl.eglGetProcAddress.restype = ctypes.c_void_p
    egl.eglGetProcAddress.argtypes = [ctypes.c_char_p]
    addr = egl.eglGetProcAddress(b"eglGetPlatformDisplayEXT")
    if not addr:
        return False
    get_display = ctypes.CFUNCTYPE(ctypes.c_void_p, ctypes.c_uint, ctypes.c_void_p, ctypes.c_void_p)(addr)
    display = get_display(EGL_PLATFORM_SURFACELESS_MESA, None, None)
    if not display:
        return False
    major, minor = ctypes.c_int(), ctypes.c_int()
    egl.eglInitialize.argtypes = [ctypes.c_void_p, ctypes.c_void_p, ctypes.c_void_p]
    ok = bool(egl.eglInitialize(ctypes.c_void_p(display), ctypes.byref(major), ctypes.byref(minor)))
    if ok:
        egl.eglTerminate.argtypes = [ctypes.c_void_p]
        egl.eglTerminate(ctypes.c_void_p(display))
    return ok


def _osmesa_present() -> bool:
    return bool(ctypes.util.find_library("OSMesa"))


def choose_backend(backend: str = "auto") -> str:
    """Resolve ``"auto"`` to ``"egl"`` or ``"osmesa"``; an explicit name is checked, not probed.

    When PyOpenGL is already imported its platform decides (it cannot change inside a process).
    """
    if backend not in BACKENDS:
        raise PrunevisError(f"unknown render backend {backend!r} (choose from {', '.join(BACKENDS)})")
    fixed = os.environ.get("PYOPENGL_PLATFORM", "")
    if "OpenGL" in sys.modules:
        if fixed not in ("egl", "osmesa"):
            raise PrunevisError("OpenGL was imported without PYOPENGL_PLATFORM=egl or osmesa: "
                                "headless rendering needs one of them set before the import")
        if backend != "auto" and backend != fixed:
            raise PrunevisError(f"render backend {backend!r} requested but this process already uses {fixed!r}")
        return fixed
    if backend != "auto":
        return backend
    if fixed in ("egl", "osmesa"):
        return fixed
    if _egl_works():
        return "egl"
    if _osmesa_present():
        return "osmesa"
    raise PrunevisError("no headless OpenGL: neither Mesa EGL (surfaceless) nor OSMesa is available")


def prepare_platform(backend: str = "auto") -> str:
    """Choose the backend and set ``PYOPENGL_PLATFORM`` for it (before OpenGL is imported)."""
    chosen = choose_backend(backend)
    if "OpenGL" not in sys.modules:
        os.environ["PYOPENGL_PLATFORM"] = chosen
    return chosen


class HeadlessContext:
    """An off-screen GL 3.3 core context with a colour+depth framebuffer object of ``size`` (w, h).

    ``with HeadlessContext((w, h)) as ctx: renderer.draw(w, h, cam, state, ctx.fbo); img = ctx.read()``.
    """

    def __init__(self, size: tuple[int, int] = (1280, 800), backend: str = "auto") -> None:
        self.backend = prepare_platform(backend)
        self.width, self.height = int(size[0]), int(size[1])
        if self.width < 1 or self.height < 1:
            raise PrunevisError(f"image size {self.width}x{self.height} must be positive")
        self._egl: tuple | None = None
        self._osmesa: tuple | None = None
        self.fbo = 0
        self._rbos: list[int] = []
        if self.backend == "egl":
            self._make_egl()
        else:
            self._make_osmesa()
        self._make_fbo()

    # -- contexts -------------------------------------------------------------------------------
    def _make_egl(self) -> None:
        from OpenGL import EGL

        get_display: Any = EGL.eglGetPlatformDisplayEXT if hasattr(EGL, "eglGetPlatformDisplayEXT") else None
        if get_display is None:
            from OpenGL.EGL.EXT.platform_base import eglGetPlatformDisplayEXT as get_display
        display = get_display(EGL_PLATFORM_SURFACELESS_MESA, EGL.EGL_DEFAULT_DISPLAY, None)
        major, minor = EGL.EGLint(), EGL.EGLint()
        if not display or not EGL.eglInitialize(display, ctypes.pointer(major), ctypes.pointer(minor)):
            raise PrunevisError("EGL: the Mesa surfaceless display does not initialise")
        attrs = (EGL.EGLint * 5)(EGL.EGL_RENDERABLE_TYPE, EGL.EGL_OPENGL_BIT, EGL.EGL_SURFACE_TYPE, 0, EGL.EGL_NONE)
        config = EGL.EGLConfig()
        count = EGL.EGLint()
        if not EGL.eglChooseConfig(display, attrs, ctypes.pointer(config), 1, ctypes.pointer(count)) or not count.value:
            EGL.eglTerminate(display)
            raise PrunevisError("EGL: no OpenGL configuration on the surfaceless display")
        EGL.eglBindAPI(EGL.EGL_OPENGL_API)
        ctx_attrs = (EGL.EGLint * 7)(EGL.EGL_CONTEXT_MAJOR_VERSION, 3, EGL.EGL_CONTEXT_MINOR_VERSION, 3,
                                     EGL.EGL_CONTEXT_OPENGL_PROFILE_MASK, EGL.EGL_CONTEXT_OPENGL_CORE_PROFILE_BIT,
                                     EGL.EGL_NONE)
        context = EGL.eglCreateContext(display, config, EGL.EGL_NO_CONTEXT, ctx_attrs)
        if not context:
            EGL.eglTerminate(display)
            raise PrunevisError("EGL: cannot create an OpenGL 3.3 core context")
        if not EGL.eglMakeCurrent(display, EGL.EGL_NO_SURFACE, EGL.EGL_NO_SURFACE, context):
            EGL.eglDestroyContext(display, context)
            EGL.eglTerminate(display)
            raise PrunevisError("EGL: cannot make the context current without a surface")
        self._egl = (display, context)

    def _make_osmesa(self) -> None:
        from OpenGL import GL, arrays, osmesa

        attrs = arrays.GLintArray.asArray([osmesa.OSMESA_FORMAT, osmesa.OSMESA_RGBA, osmesa.OSMESA_DEPTH_BITS, 24,
                                           osmesa.OSMESA_PROFILE, osmesa.OSMESA_CORE_PROFILE,
                                           osmesa.OSMESA_CONTEXT_MAJOR_VERSION, 3,
                                           osmesa.OSMESA_CONTEXT_MINOR_VERSION, 3, 0])
        context = osmesa.OSMesaCreateContextAttribs(attrs, None)
        if not context:
            raise PrunevisError("OSMesa: cannot create an OpenGL 3.3 core context")
        buffer = arrays.GLubyteArray.zeros((self.height, self.width, 4))
        if not osmesa.OSMesaMakeCurrent(context, buffer, GL.GL_UNSIGNED_BYTE, self.width, self.height):
            osmesa.OSMesaDestroyContext(context)
            raise PrunevisError("OSMesa: cannot make the context current")
        self._osmesa = (context, buffer)

    def make_current(self) -> None:
        """Make this context current again (after another context was used in this thread)."""
        if self._egl is not None:
            from OpenGL import EGL

            EGL.eglMakeCurrent(self._egl[0], EGL.EGL_NO_SURFACE, EGL.EGL_NO_SURFACE, self._egl[1])
        elif self._osmesa is not None:
            from OpenGL import GL, osmesa

            osmesa.OSMesaMakeCurrent(self._osmesa[0], self._osmesa[1], GL.GL_UNSIGNED_BYTE, self.width, self.height)

    # -- framebuffer ----------------------------------------------------------------------------
    def _make_fbo(self) -> None:
        from OpenGL import GL

        self.fbo = int(GL.glGenFramebuffers(1))
        GL.glBindFramebuffer(GL.GL_FRAMEBUFFER, self.fbo)
        colour, depth = (int(r) for r in GL.glGenRenderbuffers(2))
        GL.glBindRenderbuffer(GL.GL_RENDERBUFFER, colour)
        GL.glRenderbufferStorage(GL.GL_RENDERBUFFER, GL.GL_RGBA8, self.width, self.height)
        GL.glFramebufferRenderbuffer(GL.GL_FRAMEBUFFER, GL.GL_COLOR_ATTACHMENT0, GL.GL_RENDERBUFFER, colour)
        GL.glBindRenderbuffer(GL.GL_RENDERBUFFER, depth)
        GL.glRenderbufferStorage(GL.GL_RENDERBUFFER, GL.GL_DEPTH24_STENCIL8, self.width, self.height)
        GL.glFramebufferRenderbuffer(GL.GL_FRAMEBUFFER, GL.GL_DEPTH_STENCIL_ATTACHMENT, GL.GL_RENDERBUFFER, depth)
        if GL.glCheckFramebufferStatus(GL.GL_FRAMEBUFFER) != GL.GL_FRAMEBUFFER_COMPLETE:
            raise PrunevisError("headless framebuffer is incomplete")
        self._rbos = [colour, depth]

    def read(self) -> np.ndarray:
        """(h, w, 3) uint8 RGB of the framebuffer object, top row first."""
        from OpenGL import GL

        GL.glBindFramebuffer(GL.GL_READ_FRAMEBUFFER, self.fbo)
        GL.glPixelStorei(GL.GL_PACK_ALIGNMENT, 1)
        data = GL.glReadPixels(0, 0, self.width, self.height, GL.GL_RGB, GL.GL_UNSIGNED_BYTE)
        image = np.frombuffer(data, dtype=np.uint8).reshape(self.height, self.width, 3)
        return np.ascontiguousarray(image[::-1])

    def release(self) -> None:
        """Free the framebuffer and destroy the context (idempotent)."""
        if self._egl is None and self._osmesa is None:
            return
        from OpenGL import GL

        if self.fbo:
            GL.glDeleteFramebuffers(1, [self.fbo])
            GL.glDeleteRenderbuffers(len(self._rbos), self._rbos)
            self.fbo, self._rbos = 0, []
        if self._egl is not None:
            from OpenGL import EGL

            display, context = self._egl
            EGL.eglMakeCurrent(display, EGL.EGL_NO_SURFACE, EGL.EGL_NO_SURFACE, EGL.EGL_NO_CONTEXT)
            EGL.eglDestroyContext(display, context)
            self._egl = None
        if self._osmesa is not None:
            from OpenGL import osmesa

            osmesa.OSMesaDestroyContext(self._osmesa[0])
            self._osmesa = None

    def __enter__(self) -> HeadlessContext:
        return self

    def __exit__(self, *exc: object) -> None:
        self.release()


def render_frames(tree: Tree, cameras: Iterable[OrbitCamera], state: ViewState | None = None,
                  size: tuple[int, int] = (1280, 800), backend: str = "auto"
                  ) -> Generator[tuple[np.ndarray, TreeRenderer], None, None]:
    """The one headless frame loop: draw ``tree`` through each camera in turn (a camera may be changed
    between frames) in one off-screen context; yields the (h, w, 3) uint8 RGB image and the renderer that
    drew it (its ``branch_id_image()`` reads that frame's ids). Close the generator to free the context."""
    from .renderer import TreeRenderer
    from .state import ViewState

    with HeadlessContext(size, backend) as ctx:
        renderer = TreeRenderer()
        try:
            renderer.set_tree(tree)
            state = state or ViewState()
            for camera in cameras:
                renderer.draw(ctx.width, ctx.height, camera, state, framebuffer=ctx.fbo)
                yield ctx.read(), renderer
        finally:
            renderer.release()


def render_image(tree: Tree, camera: OrbitCamera | None = None, state: ViewState | None = None,
                 size: tuple[int, int] = (1280, 800), backend: str = "auto") -> np.ndarray:
    """Render ``tree`` off-screen: (h, w, 3) uint8 RGB. The camera defaults to one fitted to the tree."""
    from .camera import default_camera

    if camera is None:
        camera = default_camera(tree, aspect=size[0] / size[1])
    with contextlib.closing(render_frames(tree, [camera], state, size, backend)) as frames:
        return next(frames)[0]
