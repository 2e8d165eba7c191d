"""Small OpenGL 3.3 core helpers: programs loaded by name from ``shaders/``, textures, uniforms.

No context handling here: every function works in whatever context is current (GLX in the window,
EGL or OSMesa headless).
"""

from __future__ import annotations

import contextlib
import re
from collections.abc import Iterator

import numpy as np
from OpenGL import GL

from ..errors import PrunevisError
from ..resources import shader_path


def shader_source(name: str) -> str:
    """Text of ``shaders/<name>`` (e.g. ``"tree.vert.glsl"``)."""
    path = shader_path(name)
    if not path.is_file():
        raise PrunevisError(f"{path}: shader file is missing")
    return path.read_text(encoding="utf-8")


def _with_defines(source: str, defines: dict[str, int] | None) -> str:
    """``source`` with ``#define NAME value`` lines right after its ``#version`` line."""
    if not defines:
        return source
    first, _, rest = source.partition("\n")
    return "\n".join([first, *(f"#define {k} {int(v)}" for k, v in defines.items()), rest])


def _compile(kind: int, name: str, defines: dict[str, int] | None = None) -> int:
    shader = GL.glCreateShader(kind)
    GL.glShaderSource(shader, _with_defines(shader_source(name), defines))
    GL.glCompileShader(shader)
    if not GL.glGetShaderiv(shader, GL.GL_COMPILE_STATUS):
        log = GL.glGetShaderInfoLog(shader).decode(errors="replace").strip()
        GL.glDeleteShader(shader)
        raise PrunevisError(f"{shader_path(name)}: does not compile: {log.splitlines()[0] if log else '?'}")
    return int(shader)


_UNIFORM = re.compile(r"^\s*uniform\s+\w+\s+(\w+)", re.MULTILINE)


def declared_uniforms(source: str) -> frozenset[str]:
    """The names a GLSL source declares as ``uniform TYPE NAME``."""
    return frozenset(_UNIFORM.findall(source))


class Program:
    """One linked program of ``shaders/<name>.vert.glsl`` + ``shaders/<name>.frag.glsl``.

    ``defines`` (e.g. ``{"RADIUS": 3}``) are set in both stages. Uniform locations are looked up once and
    cached; ``set`` takes numpy-friendly values and raises on a name neither stage declares (``uniforms``).
    """

    def __init__(self, name: str, defines: dict[str, int] | None = None) -> None:
        self.name = name
        vert = _compile(GL.GL_VERTEX_SHADER, f"{name}.vert.glsl", defines)
        frag = _compile(GL.GL_FRAGMENT_SHADER, f"{name}.frag.glsl", defines)
        prog = GL.glCreateProgram()
        GL.glAttachShader(prog, vert)
        GL.glAttachShader(prog, frag)
        GL.glLinkProgram(prog)
        GL.glDetachShader(prog, vert)
        GL.glDetachShader(prog, frag)
        GL.glDeleteShader(vert)
        GL.glDeleteShader(frag)
        if not GL.glGetProgramiv(prog, GL.GL_LINK_STATUS):
            log = GL.glGetProgramInfoLog(prog).decode(errors="replace").strip()
            GL.glDeleteProgram(prog)
            raise PrunevisError(f"shaders/{name}.*.glsl: does not link: {log.splitlines()[0] if log else '?'}")
        self.id = int(prog)
        self.uniforms = declared_uniforms(shader_source(f"{name}.vert.glsl") + shader_source(f"{name}.frag.glsl"))
        self._locations: dict[str, int] = {}

    def validate(self) -> None:
        """glValidateProgram (call with a vertex array bound: core profile needs one)."""
        GL.glValidateProgram(self.id)
        if not GL.glGetProgramiv(self.id, GL.GL_VALIDATE_STATUS):
            log = GL.glGetProgramInfoLog(self.id).decode(errors="replace").strip()
            raise PrunevisError(f"shaders/{self.name}.*.glsl: does not validate: {log}")

    def use(self) -> Program:
        GL.glUseProgram(self.id)
        return self

    def location(self, uniform: str) -> int:
        loc = self._locations.get(uniform)
        if loc is None:
            loc = self._locations[uniform] = int(GL.glGetUniformLocation(self.id, uniform))
        return loc

    def set(self, uniform: str, value: object) -> None:
        """Set a uniform of the program in use: int, float, vec2..4 or mat4 (numpy, row-major in).
        Raises ValueError for a name the program's sources do not declare; a declared uniform that the
        compiler optimised away is skipped."""
        if uniform not in self.uniforms:
            raise ValueError(f"shaders/{self.name}.*.glsl: no uniform {uniform!r} is declared")
        loc = self.location(uniform)
        if loc < 0:
            return  # optimised away by the compiler
        if isinstance(value, (bool, int, np.integer)):
            GL.glUniform1i(loc, int(value))
            return
        if isinstance(value, (float, np.floating)):
            GL.glUniform1f(loc, float(value))
            return
        arr = np.asarray(value, dtype=np.float32)
        if arr.shape == (4, 4):
            GL.glUniformMatrix4fv(loc, 1, GL.GL_TRUE, arr)
        elif arr.shape == (2,):
            GL.glUniform2f(loc, *arr)
        elif arr.shape == (3,):
            GL.glUniform3f(loc, *arr)
        elif arr.shape == (4,):
            GL.glUniform4f(loc, *arr)
        else:
            raise ValueError(f"uniform {uniform}: unsupported shape {arr.shape}")

    def delete(self) -> None:
        if self.id:
            GL.glDeleteProgram(self.id)
            self.id = 0


@contextlib.contextmanager
def gl_state(enable: tuple[int, ...] = (), disable: tuple[int, ...] = (), depth_write: bool | None = None
             ) -> Iterator[None]:
    """Within the block the capabilities ``enable`` are on, ``disable`` off and (unless None) depth writes
    as ``depth_write``; afterwards each is as it was before."""
    caps = (*enable, *disable)
    before = [bool(GL.glIsEnabled(cap)) for cap in caps]
    mask = bool(GL.glGetBooleanv(GL.GL_DEPTH_WRITEMASK)) if depth_write is not None else None
    for cap in enable:
        GL.glEnable(cap)
    for cap in disable:
        GL.glDisable(cap)
    if depth_write is not None:
        GL.glDepthMask(GL.GL_TRUE if depth_write else GL.GL_FALSE)
    try:
        yield
    finally:
        for cap, was in zip(caps, before):
            (GL.glEnable if was else GL.glDisable)(cap)
        if mask is not None:
            GL.glDepthMask(GL.GL_TRUE if mask else GL.GL_FALSE)


def texture_2d(image: np.ndarray, *, mipmap: bool = True, repeat: bool = True) -> int:
    """A GL texture from (h, w, 3|4) uint8 or (h, w, 4) float32 ``image`` (row 0 at t = 0)."""
    image = np.ascontiguousarray(image)
    h, w, c = image.shape
    tex = int(GL.glGenTextures(1))
    GL.glBindTexture(GL.GL_TEXTURE_2D, tex)
    GL.glPixelStorei(GL.GL_UNPACK_ALIGNMENT, 1)
    if image.dtype == np.float32:
        GL.glTexImage2D(GL.GL_TEXTURE_2D, 0, GL.GL_RGBA32F, w, h, 0, GL.GL_RGBA, GL.GL_FLOAT, image)
    else:
        fmt = GL.GL_RGB if c == 3 else GL.GL_RGBA
        GL.glTexImage2D(GL.GL_TEXTURE_2D, 0, GL.GL_RGB8 if c == 3 else GL.GL_RGBA8, w, h, 0, fmt,
                        GL.GL_UNSIGNED_BYTE, image)
    wrap = GL.GL_REPEAT if repeat else GL.GL_CLAMP_TO_EDGE
    GL.glTexParameteri(GL.GL_TEXTURE_2D, GL.GL_TEXTURE_WRAP_S, wrap)
    GL.glTexParameteri(GL.GL_TEXTURE_2D, GL.GL_TEXTURE_WRAP_T, wrap)
    if mipmap:
        GL.glGenerateMipmap(GL.GL_TEXTURE_2D)
        GL.glTexParameteri(GL.GL_TEXTURE_2D, GL.GL_TEXTURE_MIN_FILTER, GL.GL_LINEAR_MIPMAP_NEAREST)
        GL.glTexParameteri(GL.GL_TEXTURE_2D, GL.GL_TEXTURE_MAG_FILTER, GL.GL_LINEAR)
    else:
        GL.glTexParameteri(GL.GL_TEXTURE_2D, GL.GL_TEXTURE_MIN_FILTER, GL.GL_NEAREST)
        GL.glTexParameteri(GL.GL_TEXTURE_2D, GL.GL_TEXTURE_MAG_FILTER, GL.GL_NEAREST)
    return tex


def cube_map(faces: np.ndarray) -> int:
    """A cube-map texture from (6, s, s, 3) uint8 faces in GL order +x, -x, +y, -y, +z, -z."""
    tex = int(GL.glGenTextures(1))
    GL.glBindTexture(GL.GL_TEXTURE_CUBE_MAP, tex)
    GL.glPixelStorei(GL.GL_UNPACK_ALIGNMENT, 1)
    size = faces.shape[1]
    for k in range(6):
        GL.glTexImage2D(GL.GL_TEXTURE_CUBE_MAP_POSITIVE_X + k, 0, GL.GL_RGB8, size, size, 0, GL.GL_RGB,
                        GL.GL_UNSIGNED_BYTE, np.ascontiguousarray(faces[k]))
    for pname, value in ((GL.GL_TEXTURE_MIN_FILTER, GL.GL_LINEAR), (GL.GL_TEXTURE_MAG_FILTER, GL.GL_LINEAR),
                         (GL.GL_TEXTURE_WRAP_S, GL.GL_CLAMP_TO_EDGE), (GL.GL_TEXTURE_WRAP_T, GL.GL_CLAMP_TO_EDGE),
                         (GL.GL_TEXTURE_WRAP_R, GL.GL_CLAMP_TO_EDGE)):
        GL.glTexParameteri(GL.GL_TEXTURE_CUBE_MAP, pname, value)
    return tex


def update_texture_rgba32f(tex: int, data: np.ndarray) -> None:
    """Replace the whole (h, w, 4) float32 texture ``tex`` (same size as when created)."""
    GL.glBindTexture(GL.GL_TEXTURE_2D, tex)
    h, w = data.shape[:2]
    GL.glTexSubImage2D(GL.GL_TEXTURE_2D, 0, 0, 0, w, h, GL.GL_RGBA, GL.GL_FLOAT,
                       np.ascontiguousarray(data, dtype=np.float32))
