"""One TreeGeometry on the GPU: vertex array, vertex and index buffers, and the part table texture."""

from __future__ import annotations

import ctypes

import numpy as np
from OpenGL import GL

from .geometry import VERTEX_DTYPE, TreeGeometry, visible_runs
from .gl import texture_2d, update_texture_rgba32f


class GpuMesh:
    """Vertex array, vertex and index buffers, and the (2, p, 4) part table texture of one TreeGeometry;
    ``runs`` are the (byte offset, index count) draws of its visible parts."""

    def __init__(self, geometry: TreeGeometry) -> None:
        self.geometry = geometry
        self.count = len(geometry.indices)
        self.vao = int(GL.glGenVertexArrays(1))
        self.vbo, self.ibo = (int(b) for b in GL.glGenBuffers(2))
        GL.glBindVertexArray(self.vao)
        GL.glBindBuffer(GL.GL_ARRAY_BUFFER, self.vbo)
        GL.glBufferData(GL.GL_ARRAY_BUFFER, geometry.vertices.nbytes, geometry.vertices, GL.GL_STATIC_DRAW)
        GL.glBindBuffer(GL.GL_ELEMENT_ARRAY_BUFFER, self.ibo)
        GL.glBufferData(GL.GL_ELEMENT_ARRAY_BUFFER, geometry.indices.nbytes, geometry.indices, GL.GL_STATIC_DRAW)
        stride = VERTEX_DTYPE.itemsize
        fields = VERTEX_DTYPE.fields
        assert fields is not None
        for loc, name, size in ((0, "position", 3), (1, "normal", 3), (2, "uv", 2)):
            GL.glEnableVertexAttribArray(loc)
            GL.glVertexAttribPointer(loc, size, GL.GL_FLOAT, GL.GL_FALSE, stride,
                                     ctypes.c_void_p(fields[name][1]))
        GL.glEnableVertexAttribArray(4)
        GL.glVertexAttribIPointer(4, 1, GL.GL_INT, stride, ctypes.c_void_p(fields["part"][1]))
        GL.glBindVertexArray(0)
        self.parts = texture_2d(np.zeros((2, max(len(geometry.part_ids), 1), 4), np.float32), mipmap=False,
                                repeat=False)
        self._table_key: bytes | None = None
        self.table = np.zeros((2, len(geometry.part_ids), 4), np.float32)
        self.runs: list[tuple[int, int]] = [(0, self.count)] if self.count else []

    def set_table(self, table: np.ndarray) -> None:
        """Upload the (2, p, 4) part table when it changed, and work out the runs of visible parts."""
        key = table.tobytes()
        if key != self._table_key:
            update_texture_rgba32f(self.parts, table)
            self._table_key = key
            self.table = table
            first, count = visible_runs(self.geometry.index_ranges, table[0, :, 0] > 0.5)
            self.runs = [(int(f) * 4, int(n)) for f, n in zip(first, count)]  # byte offset, index count

    def draw(self, only: np.ndarray | None = None) -> None:
        """Draw the visible parts, or the parts of the (p,) bool mask ``only`` (the program in use decides
        what is written)."""
        runs = self.runs
        if only is not None:
            first, counts = visible_runs(self.geometry.index_ranges, only)
            runs = [(int(f) * 4, int(n)) for f, n in zip(first, counts)]
        GL.glBindVertexArray(self.vao)
        for offset, count in runs:
            GL.glDrawElements(GL.GL_TRIANGLES, count, GL.GL_UNSIGNED_INT, ctypes.c_void_p(offset))

    def release(self) -> None:
        GL.glDeleteVertexArrays(1, [self.vao])
        GL.glDeleteBuffers(2, [self.vbo, self.ibo])
        GL.glDeleteTextures(1, [self.parts])
