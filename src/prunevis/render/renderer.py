"""TreeRenderer: background, shadow, tree, ground and contour passes in OpenGL 3.3 core (no Qt, no EGL).

GL objects are created lazily in the current context at the first ``draw``; ``set_tree`` only marks
the geometry dirty and the upload happens at draw time (vispy's ``_prepare_draw``). The whole tree
is one vertex buffer with a part index per vertex; visible parts are drawn as runs of its index buffer
(one draw call while nothing is cut) writing colour and part ID at once (two attachments), so the
part-ID buffer gives the contours of all branches in one edge pass.

What does not change from frame to frame is kept: the shadow map (redrawn when geometry, visibility or
light change), the sky image (redrawn when the elevation, field of view or size change: the gradient runs
along world z), the part table and the draw runs (when the view state changes).
"""

from __future__ import annotations

import math
from dataclasses import replace

import numpy as np
from OpenGL import GL

from ..model import Tree
from . import colors
from .camera import OrbitCamera
from .geometry import TRIPLANAR_SCALE, TreeGeometry, build_geometry, part_screen_boxes, screen_rect
from .gl import Program, cube_map, gl_state, texture_2d
from .gpu_mesh import GpuMesh
from .lightspace import light_view_proj, shadow_rect
from .state import ViewState, part_table
from .targets import SceneTarget, ShadowTarget, SkyTarget
from .textures import bark_texture, sky_cube_faces

PASSES = ("background", "shadow", "tree")
_ONES3, _ONES4 = np.ones(3), np.ones(4)
_ZERO1 = np.zeros(1, np.int32)
_GROUND = np.array(colors.GROUND)
UNIT_BARK, UNIT_SKY, UNIT_PARTS, UNIT_SHADOW, UNIT_COLOR, UNIT_IDS = range(6)
SAMPLERS = (("u_bark", UNIT_BARK), ("u_sky", UNIT_SKY), ("u_parts", UNIT_PARTS), ("u_shadow_map", UNIT_SHADOW),
            ("u_scene_color", UNIT_COLOR), ("u_ids", UNIT_IDS))


class TreeRenderer:
    """Draws a tree with the view state's contours into the current GL context.

    ``light_direction`` (3,) points towards the light (world, +z up); the shadow follows it.
    """

    def __init__(self, shadow_map_size: int = 2048, sides: int = 12) -> None:
        self.shadow_map_size = shadow_map_size
        self.sides = sides
        self.light_direction = np.array([0.45, -0.55, 0.70])
        self.ambient = 0.32
        self.shadow_strength = 0.6
        self.triplanar_scale = TRIPLANAR_SCALE  # bark repeats per metre where a mesh has no UVs (at set_tree)
        self.outline_px: int | None = None  # contour width in pixels (1..3); None: 2, or 3 from 1000 px up
        self._tree: Tree | None = None
        self._overlay_tree: Tree | None = None
        self._geometry: TreeGeometry | None = None
        self._diameters = np.zeros(0)
        self._dirty = False
        self._programs: dict[str, Program] = {}
        self._mesh: GpuMesh | None = None
        self._overlay: GpuMesh | None = None
        self._empty_vao = 0
        self._bark = self._sky = 0
        self._scene: SceneTarget | None = None
        self._sky_image: SkyTarget | None = None
        self._shadow: ShadowTarget | None = None
        self._single_sampled: dict[tuple[int, int, int], bool] = {}  # (framebuffer, w, h): can take a blit
        self._shadow_key: bytes | None = None  # the shadow map depends on geometry, visibility and light only
        self._ids_key: bytes | None = None  # what the part-ID buffer holds (see _frame_key)
        self._uploads = 0  # counts mesh uploads, so a key never matches another tree's frame
        self.redraws = {"shadow": 0, "sky": 0}  # how often the kept images were drawn again (tests, benchmarks)

    # -- data -----------------------------------------------------------------------------------
    def set_tree(self, tree: Tree | None) -> None:
        """Show ``tree`` (None: nothing); builds the vertex arrays now (no GL: any thread), uploads at the
        next draw. Setting the tree already shown does nothing."""
        if tree is self._tree and (tree is None or self._geometry is not None):
            return
        self._tree = tree
        self._geometry = build_geometry(tree, self.sides, self.triplanar_scale) if tree is not None else None
        self._diameters = np.array([0.0] + [b.diameter for b in tree.branches]) if tree is not None else np.zeros(0)
        self._dirty = True

    @property
    def geometry(self) -> TreeGeometry | None:
        return self._geometry

    def set_light_direction(self, direction: np.ndarray) -> None:
        """Direction towards the light (3,), any length; the shadow follows at the next draw."""
        d = np.asarray(direction, np.float64).reshape(3)
        if not np.isfinite(d).all() or np.linalg.norm(d) < 1e-9:
            raise ValueError("light direction must be a finite non-zero vector")
        self.light_direction = d / np.linalg.norm(d)

    # -- GL objects -----------------------------------------------------------------------------
    def _program(self, name: str, **defines: int) -> Program:
        key = name + "".join(f":{k}={v}" for k, v in sorted(defines.items()))
        prog = self._programs.get(key)
        if prog is None:
            prog = self._programs[key] = Program(name, defines)
            GL.glBindVertexArray(self._empty_vao)
            prog.use()
            for uniform, unit in SAMPLERS:
                if uniform in prog.uniforms:
                    prog.set(uniform, unit)
            prog.validate()
        return prog

    def _prepare(self, width: int, height: int, state: ViewState) -> None:
        if not self._empty_vao:
            self._empty_vao = int(GL.glGenVertexArrays(1))
            self._bark = texture_2d(bark_texture())
            self._sky = cube_map(sky_cube_faces())
            GL.glEnable(GL.GL_TEXTURE_CUBE_MAP_SEAMLESS)
            for name in PASSES:
                self._program(name)
        if self._dirty:
            if self._mesh is not None:
                self._mesh.release()
            self._mesh = GpuMesh(self._geometry) if self._geometry is not None else None
            self._uploads += 1
            self._shadow_key = self._ids_key = None
            self._dirty = False
        if state.overlay is not self._overlay_tree:
            if self._overlay is not None:
                self._overlay.release()
            self._overlay_tree = state.overlay
            self._overlay = (GpuMesh(build_geometry(state.overlay, self.sides, self.triplanar_scale))
                             if state.overlay else None)
            if self._overlay is not None:
                table = np.zeros((2, len(self._overlay.geometry.part_ids), 4), np.float32)
                table[0, :, 0] = 1.0
                self._overlay.set_table(table)
        if self._scene is None or (self._scene.width, self._scene.height) != (width, height):
            for target in (self._scene, self._sky_image):
                if target is not None:
                    target.release()
            self._scene = SceneTarget(width, height)
            self._sky_image = SkyTarget(width, height)
        if self._shadow is None:
            self._shadow = ShadowTarget(self.shadow_map_size)
            self._shadow_key = None
        if self._mesh is not None:
            self._mesh.set_table(part_table(self._mesh.geometry.part_ids, self._diameters, state))
        GL.glActiveTexture(GL.GL_TEXTURE0 + UNIT_BARK)
        GL.glBindTexture(GL.GL_TEXTURE_2D, self._bark)
        GL.glActiveTexture(GL.GL_TEXTURE0 + UNIT_SKY)
        GL.glBindTexture(GL.GL_TEXTURE_CUBE_MAP, self._sky)
        if self._mesh is not None:
            GL.glActiveTexture(GL.GL_TEXTURE0 + UNIT_PARTS)
            GL.glBindTexture(GL.GL_TEXTURE_2D, self._mesh.parts)

    # -- passes ---------------------------------------------------------------------------------
    def _bounds(self) -> tuple[np.ndarray, np.ndarray]:
        if self._geometry is not None:
            return self._geometry.bounds
        return np.array([-0.5, -0.5, 0.0]), np.array([0.5, 0.5, 1.0])

    def _ground(self) -> tuple[np.ndarray, float]:
        lo, hi = self._bounds()
        z = self._tree.ground_z if self._tree is not None else float(lo[2])
        center = np.array([(lo[0] + hi[0]) / 2.0, (lo[1] + hi[1]) / 2.0, z])
        return center, 1.6 * max(float(np.linalg.norm(hi - lo)) / 2.0, 0.25)

    def _draw_shadow(self, light_vp: np.ndarray) -> None:
        assert self._shadow is not None and self._mesh is not None
        key = self._mesh.table[0].tobytes() + light_vp.tobytes()
        if key == self._shadow_key:
            return
        self._shadow_key = key
        self.redraws["shadow"] += 1
        self._shadow.bind()
        GL.glEnable(GL.GL_DEPTH_TEST)
        GL.glPolygonOffset(1.5, 2.0)
        with gl_state(enable=(GL.GL_POLYGON_OFFSET_FILL,)):
            prog = self._program("shadow").use()
            prog.set("u_light_view_proj", light_vp)
            self._mesh.draw()

    def _draw_sky(self, view: np.ndarray, proj: np.ndarray) -> None:
        """Copy the sky image into the scene's colour, redrawing it first when the view ray of some pixel
        changed its height: the gradient runs along world z, so turning about z, zooming or panning keep it."""
        assert self._sky_image is not None and self._scene is not None
        rot = view.copy()
        rot[:3, 3] = 0.0
        inverse = np.linalg.inv(proj @ rot)
        # the ray of NDC (x, y) is x c0 + y c1 + c2 up to scale; what survives a turn about z and a change of
        # scale (near/far follow the distance): the columns' heights and their Gram matrix, over |c2|
        cols = np.column_stack([inverse[:3, 0], inverse[:3, 1], inverse[:3, 2] + inverse[:3, 3]])
        scale = max(float(np.linalg.norm(cols[:, 2])), 1e-30)
        invariant = np.concatenate([cols[2] / scale, (cols.T @ cols).ravel() / scale**2, [self._scene.width,
                                                                                         self._scene.height]])
        key = (np.round(invariant, 7) + 0.0).tobytes()  # + 0.0: a rounded -0.0 becomes plain 0.0
        if key != self._sky_image.key:
            self._sky_image.bind()
            GL.glDisable(GL.GL_DEPTH_TEST)
            prog = self._program("background").use()
            prog.set("u_inv_view_rot_proj", inverse)
            GL.glBindVertexArray(self._empty_vao)
            GL.glDrawArrays(GL.GL_TRIANGLES, 0, 3)
            self._sky_image.key = key
            self.redraws["sky"] += 1
        self._scene.copy_color_from(self._sky_image.fbo)
        self._scene.bind()

    def _draw_scene(self, camera: OrbitCamera, view_proj: np.ndarray, state: ViewState, light_vp: np.ndarray,
                    overlay: bool = True, only: np.ndarray | None = None) -> None:
        """Tree (its visible parts, or the parts of the (p,) bool mask ``only``), then the ground where the
        tree does not hide it, then the overlay ghost."""
        eye = camera.eye()
        light = self.light_direction
        GL.glEnable(GL.GL_DEPTH_TEST)
        GL.glDepthFunc(GL.GL_LEQUAL)
        if self._mesh is not None:  # nearest first, so the ground skips what the tree hides
            prog = self._program("tree").use()
            for name, value in (("u_view_proj", view_proj), ("u_light_dir", light), ("u_light_color", _ONES3),
                                ("u_eye", eye), ("u_ambient", self.ambient), ("u_tint", _ONES4)):
                prog.set(name, value)
            self._mesh.draw(only)
        self._draw_ground(view_proj, light_vp, state.shadow and self._mesh is not None)
        if overlay and self._overlay is not None:
            with gl_state(enable=(GL.GL_BLEND,), depth_write=False):
                GL.glBlendFunc(GL.GL_SRC_ALPHA, GL.GL_ONE_MINUS_SRC_ALPHA)
                GL.glColorMaski(1, GL.GL_FALSE, GL.GL_FALSE, GL.GL_FALSE, GL.GL_FALSE)  # the ghost has no part IDs
                prog = self._program("tree").use()
                prog.set("u_tint", np.array([0.7, 1.3, 0.7, 0.35]))
                self._overlay.draw()
                GL.glColorMaski(1, GL.GL_TRUE, GL.GL_TRUE, GL.GL_TRUE, GL.GL_TRUE)

    def _shadow_rect(self, square: np.ndarray) -> np.ndarray | None:
        """(x0, y0, x1, y1) metres of ground inside ``square`` the tree's shadow can fall on (see shadow_rect)."""
        lo, hi = self._bounds()
        z = self._tree.ground_z if self._tree is not None else float(lo[2])
        return shadow_rect(lo, hi, z, self.light_direction, square)

    def _draw_ground(self, view_proj: np.ndarray, light_vp: np.ndarray, shadow: bool) -> None:
        """The ground square, its rim blended into the sky already in the colour buffer. With ``shadow``, the
        part the shadow can fall on is drawn first with the shadow lookups and marked in the stencil; the rest
        of the square is drawn without them (each pixel shaded once)."""
        center, half = self._ground()
        square = np.concatenate([center[:2] - half, center[:2] + half])
        rect = self._shadow_rect(square) if shadow else None
        with gl_state(enable=(GL.GL_BLEND, *((GL.GL_STENCIL_TEST,) if rect is not None else ()))):
            self._draw_ground_squares(view_proj, light_vp, center, half, square, rect)

    def _draw_ground_squares(self, view_proj: np.ndarray, light_vp: np.ndarray, center: np.ndarray, half: float,
                             square: np.ndarray, rect: np.ndarray | None) -> None:
        GL.glBlendFuncSeparate(GL.GL_SRC_ALPHA, GL.GL_ONE_MINUS_SRC_ALPHA, GL.GL_ZERO, GL.GL_ONE)
        GL.glBindVertexArray(self._empty_vao)
        GL.glActiveTexture(GL.GL_TEXTURE0 + UNIT_SHADOW)
        GL.glBindTexture(GL.GL_TEXTURE_2D, self._shadow.depth if self._shadow else 0)
        if rect is not None:
            GL.glStencilFunc(GL.GL_ALWAYS, 1, 0xFF)
            GL.glStencilOp(GL.GL_KEEP, GL.GL_KEEP, GL.GL_REPLACE)
        diffuse = 0.9 * max(float(self.light_direction[2]), 0.0)  # the ground is flat: one light level
        lit = _GROUND * (self.ambient + diffuse)
        shaded = _GROUND * (self.ambient + diffuse * (1.0 - self.shadow_strength))
        for variant, area in (((1, rect),) if rect is not None else ()) + ((0, square),):
            prog = self._program("ground", SHADOW=variant).use()
            for name, value in (("u_view_proj", view_proj), ("u_center", center), ("u_half", half),
                                ("u_rect", area), ("u_lit", lit), ("u_shaded", shaded),
                                ("u_light_view_proj", light_vp)):
                prog.set(name, value)
            GL.glDrawArrays(GL.GL_TRIANGLE_STRIP, 0, 4)
            if rect is not None:  # the rest of the square: where the shadow pass did not draw
                GL.glStencilFunc(GL.GL_NOTEQUAL, 1, 0xFF)
                GL.glStencilOp(GL.GL_KEEP, GL.GL_KEEP, GL.GL_KEEP)

    def _outline_rect(self, view_proj: np.ndarray, width: int, height: int) -> tuple[float, float, float, float]:
        """GL pixel rectangle holding every visible outlined part (the edge search runs only there)."""
        if self._mesh is None:
            return (0.0, 0.0, -1.0, -1.0)
        table = self._mesh.table
        wanted = (table[0, :, 0] > 0.5) & (table[1, :, 3] > 0.0)
        if not wanted.any():
            return (0.0, 0.0, -1.0, -1.0)
        g = self._mesh.geometry
        return screen_rect(g.part_lo[wanted], g.part_hi[wanted], view_proj, width, height)

    def _draw_composite(self, framebuffer: int, width: int, height: int, view_proj: np.ndarray) -> None:
        """Contours into the scene's colour, then the scene to ``framebuffer`` (a blit where it can take one,
        i.e. not multisampled, else a copy pass). Contours are two passes inside the outlined parts' screen
        box: the first marks, in the stencil, the pixels with another part within reach (ID taps only); the
        second works out the colour on those pixels only (the stencil test skips the rest before shading)."""
        assert self._scene is not None
        scene = self._scene
        rect = self._outline_rect(view_proj, width, height)
        x0, y0 = max(int(rect[0]), 0), max(int(rect[1]), 0)
        x1, y1 = min(int(math.ceil(rect[2])) + 1, width), min(int(math.ceil(rect[3])) + 1, height)
        GL.glDisable(GL.GL_DEPTH_TEST)
        GL.glBindVertexArray(self._empty_vao)
        if x1 > x0 and y1 > y0:
            radius = int(np.clip(self.outline_px or (3 if min(width, height) >= 1000 else 2), 1, 3))
            GL.glBindFramebuffer(GL.GL_FRAMEBUFFER, scene.outline_fbo)
            GL.glViewport(0, 0, width, height)
            GL.glEnable(GL.GL_SCISSOR_TEST)
            GL.glScissor(x0, y0, x1 - x0, y1 - y0)
            GL.glClearBufferiv(GL.GL_STENCIL, 0, _ZERO1)
            GL.glActiveTexture(GL.GL_TEXTURE0 + UNIT_IDS)
            GL.glBindTexture(GL.GL_TEXTURE_2D, scene.ids)
            GL.glEnable(GL.GL_STENCIL_TEST)
            GL.glStencilFunc(GL.GL_ALWAYS, 1, 0xFF)
            GL.glStencilOp(GL.GL_KEEP, GL.GL_KEEP, GL.GL_REPLACE)
            GL.glColorMask(GL.GL_FALSE, GL.GL_FALSE, GL.GL_FALSE, GL.GL_FALSE)
            self._program("composite", PASS=0, RADIUS=radius).use()
            GL.glDrawArrays(GL.GL_TRIANGLES, 0, 3)
            GL.glColorMask(GL.GL_TRUE, GL.GL_TRUE, GL.GL_TRUE, GL.GL_TRUE)
            GL.glStencilFunc(GL.GL_EQUAL, 1, 0xFF)
            GL.glStencilOp(GL.GL_KEEP, GL.GL_KEEP, GL.GL_KEEP)
            GL.glEnable(GL.GL_BLEND)  # alpha 0 where no outlined part is in reach: the scene stays
            GL.glBlendFuncSeparate(GL.GL_SRC_ALPHA, GL.GL_ONE_MINUS_SRC_ALPHA, GL.GL_ZERO, GL.GL_ONE)
            self._program("composite", PASS=1, RADIUS=radius).use()
            GL.glDrawArrays(GL.GL_TRIANGLES, 0, 3)
            GL.glDisable(GL.GL_BLEND)
            GL.glDisable(GL.GL_STENCIL_TEST)
            GL.glDisable(GL.GL_SCISSOR_TEST)
        GL.glBindFramebuffer(GL.GL_FRAMEBUFFER, framebuffer)
        blit = self._single_sampled.get((framebuffer, width, height))
        if blit is None:  # asked once per target: a state query stalls the pipeline
            blit = self._single_sampled[(framebuffer, width, height)] = int(GL.glGetIntegerv(GL.GL_SAMPLE_BUFFERS)) == 0
        if blit:
            GL.glBindFramebuffer(GL.GL_READ_FRAMEBUFFER, scene.fbo)
            GL.glBlitFramebuffer(0, 0, width, height, 0, 0, width, height, GL.GL_COLOR_BUFFER_BIT, GL.GL_NEAREST)
            GL.glBindFramebuffer(GL.GL_FRAMEBUFFER, framebuffer)
        else:
            GL.glViewport(0, 0, width, height)
            GL.glActiveTexture(GL.GL_TEXTURE0 + UNIT_COLOR)
            GL.glBindTexture(GL.GL_TEXTURE_2D, scene.color)
            self._program("composite", PASS=2, RADIUS=1).use()
            GL.glDrawArrays(GL.GL_TRIANGLES, 0, 3)
        GL.glEnable(GL.GL_DEPTH_TEST)

    # -- public ---------------------------------------------------------------------------------
    def draw(self, width: int, height: int, camera: OrbitCamera, state: ViewState | None = None,
             framebuffer: int = 0) -> None:
        """Draw one frame of ``width`` x ``height`` pixels into ``framebuffer`` (0: the default one)."""
        state = state or ViewState()
        width, height = max(int(width), 1), max(int(height), 1)
        self._prepare(width, height, state)
        light_vp = light_view_proj(self._bounds(), self.light_direction)
        if state.shadow and self._mesh is not None:
            self._draw_shadow(light_vp)
        assert self._scene is not None
        view, proj = camera.view_matrix(), camera.projection_matrix(width / height)
        view_proj = proj @ view
        self._draw_sky(view, proj)
        self._scene.clear(color=False)
        self._draw_scene(camera, view_proj, state, light_vp)
        self._draw_composite(framebuffer, width, height, view_proj)
        self._ids_key = self._frame_key(width, height, view_proj)
        GL.glBindVertexArray(0)

    def _frame_key(self, width: int, height: int, view_proj: np.ndarray) -> bytes:
        """What the part-ID buffer depends on: size, camera matrices, visibility, the uploaded mesh."""
        table = self._mesh.table[0] if self._mesh is not None else np.zeros(0)
        return np.array([width, height, self._uploads], np.int64).tobytes() + view_proj.tobytes() + table.tobytes()

    def pick(self, x: float, y: float, width: int, height: int, camera: OrbitCamera,
             state: ViewState | None = None) -> int | None:
        """Branch id drawn at pixel (x, y) (origin top-left), None for trunk, ground or sky.

        Reads one pixel of the part-ID buffer: the last frame's when it was drawn with this camera, size
        and visibility (hover between redraws), else after drawing ground and tree with a one-pixel scissor
        (only the visible parts whose screen box holds the pixel).
        """
        state = state or ViewState()
        width, height = max(int(width), 1), max(int(height), 1)
        px, py = int(math.floor(x)), height - 1 - int(math.floor(y))
        if self._geometry is None or not (0 <= px < width and 0 <= py < height):
            return None
        previous = int(GL.glGetIntegerv(GL.GL_FRAMEBUFFER_BINDING))
        self._prepare(width, height, state)
        assert self._scene is not None
        view_proj = camera.projection_matrix(width / height) @ camera.view_matrix()
        if self._frame_key(width, height, view_proj) != self._ids_key:  # the last frame's IDs are stale
            self._scene.bind()
            with gl_state(enable=(GL.GL_SCISSOR_TEST,)):
                GL.glScissor(px, py, 1, 1)
                self._scene.clear()
                g = self._geometry
                boxes = part_screen_boxes(g.part_lo, g.part_hi, view_proj, width, height)
                with np.errstate(invalid="ignore"):
                    under = ((boxes[:, 0] <= px + 1) & (boxes[:, 2] >= px) & (boxes[:, 1] <= py + 1)
                             & (boxes[:, 3] >= py))
                only = under & (self._mesh.table[0, :, 0] > 0.5) if self._mesh is not None else None
                self._draw_scene(camera, view_proj, replace(state, shadow=False), np.eye(4), overlay=False, only=only)
            self._ids_key = None
        part = self._scene.read_id(px, py) - 1
        GL.glBindVertexArray(0)
        GL.glBindFramebuffer(GL.GL_FRAMEBUFFER, previous)
        ids = self._geometry.part_ids
        if part < 1 or part >= len(ids):
            return None
        return int(ids[part])

    def branch_id_image(self) -> np.ndarray:
        """(h, w) int64 branch id of every pixel of the last ``draw`` (top row first): -1 trunk, -2 nothing.

        Reads the whole part-ID buffer back (for tests and tools; ``pick`` is the fast path)."""
        if self._scene is None or self._geometry is None:
            raise RuntimeError("nothing drawn yet")
        part = self._scene.read_ids().astype(np.int64) - 1
        lookup = np.concatenate([[-2], self._geometry.part_ids])
        return lookup[np.clip(part + 1, 0, len(lookup) - 1)]

    def release(self) -> None:
        """Free every GL object (the context that created them must be current); drawing again recreates them."""
        if self._programs:
            GL.glUseProgram(0)  # a program in use is only flagged for deletion
            GL.glBindVertexArray(0)
        for prog in self._programs.values():
            prog.delete()
        self._programs.clear()
        for mesh in (self._mesh, self._overlay):
            if mesh is not None:
                mesh.release()
        self._mesh = self._overlay = None
        self._overlay_tree = None
        for target in (self._scene, self._sky_image, self._shadow):
            if target is not None:
                target.release()
        self._scene = self._sky_image = self._shadow = None
        self._single_sampled.clear()
        self._shadow_key = self._ids_key = None
        if self._empty_vao:
            GL.glDeleteVertexArrays(1, [self._empty_vao])
            GL.glDeleteTextures(2, [self._bark, self._sky])
            self._empty_vao = self._bark = self._sky = 0
        self._dirty = self._geometry is not None
