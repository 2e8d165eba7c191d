"""Turntables: frames all round a tree, as PNG files, a GIF or an MP4."""

from __future__ import annotations

import contextlib
import importlib.util
import os
import tempfile
from collections.abc import Iterator
from pathlib import Path

from ..errors import PrunevisError
from ..model import Tree
from ..model.atomic import write_bytes_atomic
from ..model.images import encode_png
from .camera import OrbitCamera, default_camera
from .headless import render_frames
from .labels import draw_labels
from .state import ViewState


def turntable_frames(tree: Tree, frames: int, size: tuple[int, int] = (640, 400), state: ViewState | None = None,
                     elevation_deg: float | None = None, backend: str = "auto", azimuth_deg: float | None = None):
    """Yield ``frames`` (h, w, 3) uint8 images, the camera turning 360/frames degrees counter-clockwise
    each, starting at ``azimuth_deg`` (default -90: seen from -y)."""
    if frames < 1:
        raise PrunevisError("a turntable needs at least one frame")
    camera = default_camera(tree, -90.0 if azimuth_deg is None else azimuth_deg, elevation_deg, size[0] / size[1])
    state = state or ViewState()

    def turns() -> Iterator[OrbitCamera]:
        for _ in range(frames):
            yield camera
            camera.orbit(360.0 / frames, 0.0)

    with contextlib.closing(render_frames(tree, turns(), state, size, backend)) as images:
        for image, _ in images:
            yield draw_labels(image, tree, camera, state) if state.show_ids else image


def write_turntable(tree: Tree, out: Path, frames: int, size: tuple[int, int], state: ViewState | None = None,
                    elevation_deg: float | None = None, fps: float = 12.0, backend: str = "auto",
                    azimuth_deg: float | None = None) -> list[Path]:
    """Write a turntable: ``out`` ending in .gif/.mp4 is one animation, anything else a folder of
    frame_0000.png ... Returns the paths written. Each file appears complete or not at all."""
    out = Path(out)
    suffix = out.suffix.lower()
    images = turntable_frames(tree, frames, size, state, elevation_deg, backend, azimuth_deg)
    if suffix in (".gif", ".mp4"):
        return [_write_animation(out, images, fps)]
    if out.exists() and not out.is_dir():
        raise PrunevisError(f"{out}: exists and is not a folder (a turntable writes frame_NNNN.png into it)")
    out.mkdir(parents=True, exist_ok=True)
    paths = []
    for k, image in enumerate(images):
        path = out / f"frame_{k:04d}.png"
        write_bytes_atomic(path, encode_png(image, compress_level=3))
        paths.append(path)
    return paths


def _write_animation(out: Path, images, fps: float) -> Path:
    import imageio.v2 as imageio

    if fps <= 0:
        raise PrunevisError("--fps must be positive")
    mp4 = out.suffix.lower() == ".mp4"
    if mp4 and importlib.util.find_spec("imageio_ffmpeg") is None:
        raise PrunevisError(f"{out}: writing MP4 needs the imageio-ffmpeg package (pip install imageio-ffmpeg); "
                            "a .gif or a folder of PNGs works without it")
    out.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(prefix=".prunevis-tmp-", suffix=out.suffix, dir=out.parent)
    os.close(fd)
    try:
        if mp4:
            writer = imageio.get_writer(tmp, format="FFMPEG", fps=fps, codec="libx264", macro_block_size=8)
        else:
            writer = imageio.get_writer(tmp, format="GIF", mode="I", duration=1000.0 / fps, loop=0)
        with writer:
            for image in images:
                writer.append_data(image)
        os.replace(tmp, out)
        tmp = ""
    finally:
        if tmp and os.path.exists(tmp):
            os.unlink(tmp)
    return out
