"""Turntable photos of a tree and colour-labelled branch images, rendered by our renderer off-screen.

A camera on a turntable, as for the real TreeViz tree1 (portrait photos from about 1.3 m, level with
the middle of the trunk): ``n`` photos evenly spaced in azimuth, each listed in the tree directory's
manifest with the azimuth the window's camera reports when it looks from that side (degrees
counter-clockwise from +x about +z, the eye's direction from the tree, as ``OrbitCamera``). A few
azimuths also get a label image (each branch one flat colour, the trunk its own, background black)
and ``labels/labels.json`` maps each colour back to its branch id: segmentation ground truth.

PyOpenGL fixes its platform at import and the window uses GLX, so the rendering runs in a child
process (``python -m prunevis.synth.photos TREE OUT --azimuths ...``) with a headless platform (EGL,
else OSMesa). This module imports the renderer only inside that child.
"""

from __future__ import annotations

import argparse
import contextlib
import json
import os
import shutil
import subprocess
import sys
import tempfile
from dataclasses import replace
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np

from ..errors import PrunevisError
from ..model import Photo, Tree, read_tree_dir, write_tree_dir
from ..model.atomic import TEMP_PREFIX, atomic_directory
from ..model.images import encode_png
from ..model.treedir import MANIFEST

if TYPE_CHECKING:
    from ..render.camera import OrbitCamera

PHOTO_SIZE = (310, 750)  # width, height in pixels: the real tree1 photos (portrait)
FOV_DEG = 60.0  # vertical field of view of the photo camera
MIN_DISTANCE_M = 1.2  # the paper's indoor setting: 1.2-1.5 m from the tree
MARGIN = 1.04  # the tree's height fills 1/MARGIN of the picture's height
START_AZIMUTH_DEG = -90.0  # the first photo looks from -y, as the window's home view
LABEL_VIEWS = 4  # label images at this many of the photo azimuths, evenly spread
TRUNK_RGB = (120, 80, 40)  # the Kinect simulator's trunk colour (synth/kinect.py labels.png)
BACKGROUND_RGB = (0, 0, 0)
LABELS_DIR = "labels"
LABELS_JSON = "labels.json"
# what write_tree_dir writes; anything else in the tree directory (capture/, stereo/, ...) is kept
CANONICAL = frozenset({MANIFEST, "trunk", "branches", "tree.obj", "photos", "truth.json", LABELS_DIR})


def photo_azimuths(n: int, start_deg: float = START_AZIMUTH_DEG) -> np.ndarray:
    """(n,) float degrees in [-180, 180): ``start_deg`` and every 360/n degrees counter-clockwise after it."""
    if n < 1:
        raise PrunevisError(f"turntable photos: need at least one photo, got {n}")
    return (start_deg + 360.0 * np.arange(n) / n + 180.0) % 360.0 - 180.0


def label_indices(n: int, views: int = LABEL_VIEWS) -> list[int]:
    """Indices of the photos (of ``n``) that also get a label image: ``views`` of them, evenly spread."""
    if views <= 0:
        return []
    return sorted({int(k * n // min(views, n)) for k in range(min(views, n))})


def photo_camera(tree: Tree, azimuth_deg: float, size: tuple[int, int] = PHOTO_SIZE) -> OrbitCamera:
    """The turntable camera at ``azimuth_deg`` (degrees): level with the middle of the tree's height,
    aimed at the trunk's axis, far enough (at least MIN_DISTANCE_M metres) that the tree's height fits
    the picture's height with a vertical field of view of FOV_DEG. ``size`` (w, h) pixels is only
    checked (the vertical field of view does not depend on the width)."""
    from ..render.camera import OrbitCamera, tree_bounds

    if size[0] < 1 or size[1] < 1:
        raise PrunevisError(f"photo size {size[0]}x{size[1]} must be positive")
    lo, hi = tree_bounds(tree)
    base = tree.trunk.circles.centers[0] if len(tree.trunk.circles.centers) else (lo + hi) / 2.0
    half_height = max(float(hi[2] - lo[2]) / 2.0, 0.05)
    target = np.array([base[0], base[1], lo[2] + half_height])
    distance = max(MIN_DISTANCE_M, MARGIN * half_height / np.tan(np.radians(FOV_DEG) / 2.0))
    return OrbitCamera(azimuth_deg=float(azimuth_deg), elevation_deg=0.0, distance=float(distance),
                       target=target, fov_deg=FOV_DEG)


def label_palette(n: int) -> np.ndarray:
    """(n, 3) uint8 distinct branch colours (golden-ratio hues, as the Kinect simulator's labels.png),
    none equal to the trunk's or the background's colour."""
    colours: list[tuple[int, int, int]] = []
    taken = {TRUNK_RGB, BACKGROUND_RGB}
    k = 1
    while len(colours) < n:
        hue = (k * 0.618034) % 1.0
        level = 1.0 - 0.35 * ((k // 64) % 2)  # a darker set past 64 hues, so colours stay apart
        rgb = np.clip([abs(hue * 6 - 3) - 1, 2 - abs(hue * 6 - 2), 2 - abs(hue * 6 - 4)], 0, 1) * level
        colour = tuple(int(round(255 * c)) for c in rgb)
        if colour not in taken:
            taken.add(colour)
            colours.append(colour)
        k += 1
    return np.array(colours, dtype=np.uint8).reshape(n, 3)


def _hex(rgb: tuple[int, ...] | np.ndarray) -> str:
    return "#" + "".join(f"{int(c):02x}" for c in rgb)


def label_image(ids: np.ndarray, branch_ids: list[int]) -> np.ndarray:
    """(h, w, 3) uint8 label picture of an id image (h, w) int (branch id, -1 trunk, -2 nothing)."""
    palette = np.vstack([np.array([BACKGROUND_RGB, TRUNK_RGB], np.uint8), label_palette(len(branch_ids))])
    keys = np.array([-2, -1] + list(branch_ids), dtype=np.int64)
    order = np.argsort(keys)
    pos = np.clip(np.searchsorted(keys[order], ids), 0, len(keys) - 1)
    found = keys[order][pos] == ids
    return np.where(found[..., None], palette[order][pos], np.array(BACKGROUND_RGB, np.uint8))


def decode_label_image(image: np.ndarray, colors: dict[str, int], trunk: str = _hex(TRUNK_RGB)) -> np.ndarray:
    """(h, w) int64 of a label picture (h, w, 3) uint8: branch id, -1 trunk, -2 background or unknown.

    ``colors`` is labels.json's "colors" ({"#rrggbb": branch id}); ``trunk`` its "trunk" colour."""
    rgb = np.asarray(image)[..., :3].astype(np.int64)
    code = (rgb[..., 0] << 16) | (rgb[..., 1] << 8) | rgb[..., 2]
    table = {int(trunk[1:], 16): -1, **{int(c[1:], 16): int(b) for c, b in colors.items()}}
    keys = np.array(sorted(table), dtype=np.int64)
    values = np.array([table[k] for k in keys], dtype=np.int64)
    pos = np.clip(np.searchsorted(keys, code), 0, len(keys) - 1)
    return np.where(keys[pos] == code, values[pos], -2)


def read_labels(tree_dir: Path) -> dict:
    """labels/labels.json of a tree directory, with each image's "file" made a Path to it."""
    path = Path(tree_dir) / LABELS_DIR / LABELS_JSON
    try:
        meta = json.loads(path.read_text())
        for entry in meta["images"]:
            entry["file"] = path.parent / entry["file"]
    except (OSError, ValueError, KeyError, TypeError) as exc:
        raise PrunevisError(f"{path}: cannot read the label index ({exc})") from None
    return meta


# -- the child process: renders, imports OpenGL ---------------------------------------------------
def render_views(tree: Tree, folder: Path, azimuths: np.ndarray, labelled: list[int],
                 size: tuple[int, int] = PHOTO_SIZE, backend: str = "auto") -> None:
    """Render photo_NNN.png for each azimuth (degrees) into ``folder``, and label_NNN.png for the
    indices in ``labelled``, with labels.json. Needs a headless GL platform chosen before OpenGL is
    imported (the ``__main__`` entry does that)."""
    from ..render.headless import render_frames

    folder = Path(folder)
    (folder / LABELS_DIR).mkdir(parents=True, exist_ok=True)
    branch_ids = tree.branch_ids
    images = []
    cameras = (photo_camera(tree, float(azimuth), size) for azimuth in azimuths)
    with contextlib.closing(render_frames(tree, cameras, size=size, backend=backend)) as frames:
        for i, (azimuth, (image, renderer)) in enumerate(zip(azimuths, frames)):
            (folder / f"photo_{i:03d}.png").write_bytes(encode_png(image, compress_level=3))
            if i in labelled:
                name = f"label_{i:03d}.png"
                picture = label_image(renderer.branch_id_image(), branch_ids)
                (folder / LABELS_DIR / name).write_bytes(encode_png(picture, compress_level=3))
                images.append({"file": name, "azimuth_deg": float(azimuth), "photo": f"photos/{i:03d}.png"})
    meta = {"background": _hex(BACKGROUND_RGB), "trunk": _hex(TRUNK_RGB),
            "colors": {_hex(c): b for c, b in zip(label_palette(len(branch_ids)), branch_ids)},
            "size": list(size), "fov_deg": FOV_DEG, "images": images}
    (folder / LABELS_DIR / LABELS_JSON).write_text(json.dumps(meta, indent=1) + "\n")


def _child_main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog="python -m prunevis.synth.photos",
                                     description="render turntable photos and label images of a tree")
    parser.add_argument("tree", help="tree directory or any layout load_tree reads")
    parser.add_argument("out", help="folder for photo_NNN.png and labels/")
    parser.add_argument("--azimuths", required=True, help="comma-separated azimuths in degrees")
    parser.add_argument("--labelled", default="", help="comma-separated photo indices that get a label image")
    parser.add_argument("--size", default=f"{PHOTO_SIZE[0]}x{PHOTO_SIZE[1]}", help="WIDTHxHEIGHT pixels")
    parser.add_argument("--backend", choices=("auto", "egl", "osmesa"), default="auto")
    args = parser.parse_args(argv)
    try:
        from ..render.headless import prepare_platform

        backend = prepare_platform(args.backend)  # before anything imports OpenGL
        from ..model import load_tree

        width, height = (int(v) for v in args.size.lower().split("x"))
        azimuths = np.array([float(a) for a in args.azimuths.split(",") if a.strip()])
        labelled = [int(i) for i in args.labelled.split(",") if i.strip()]
        render_views(load_tree(args.tree), Path(args.out), azimuths, labelled, (width, height), backend)
    except (PrunevisError, ValueError) as exc:
        sys.stderr.write(f"error: {exc}\n")
        return 2
    return 0


# -- the caller's side: child process, then the tree directory rewritten with its photos -----------
def _child_env(backend: str) -> dict[str, str]:
    """The environment for the renderer's process: a headless PyOpenGL platform, never the window's GLX."""
    env = dict(os.environ)
    if backend != "auto":
        env["PYOPENGL_PLATFORM"] = backend
    elif env.get("PYOPENGL_PLATFORM") not in ("egl", "osmesa"):
        env.pop("PYOPENGL_PLATFORM", None)  # the child probes EGL, then OSMesa
    return env


def _link_or_copy(src: str, dst: str) -> None:
    try:
        os.link(src, dst)
    except OSError:
        shutil.copy2(src, dst)


def _keep(entry: Path, into: Path) -> None:
    """Hard-link (or copy) a file or folder of the old tree directory into the new one."""
    if entry.is_dir() and not entry.is_symlink():
        shutil.copytree(entry, into / entry.name, symlinks=True, copy_function=_link_or_copy)
    elif entry.is_symlink():
        os.symlink(os.readlink(entry), into / entry.name)
    else:
        _link_or_copy(str(entry), str(into / entry.name))


def _install(tree: Tree, out_dir: Path, photos: list[Photo], labels: Path) -> None:
    """Replace ``out_dir`` atomically by ``tree`` with ``photos`` and the label folder ``labels``,
    keeping every other file or folder already there (a capture, a stereo pair, ...)."""
    kept = [] if not out_dir.is_dir() else [e for e in sorted(out_dir.iterdir())
                                            if e.name not in CANONICAL and not e.name.startswith(TEMP_PREFIX)]
    with atomic_directory(out_dir) as tmp:
        staged = write_tree_dir(replace(tree, photos=tuple(photos)), tmp / (TEMP_PREFIX + "tree"))
        for entry in staged.iterdir():
            os.replace(entry, tmp / entry.name)
        staged.rmdir()
        for entry in kept:
            _keep(entry, tmp)
        os.replace(labels, tmp / LABELS_DIR)


def write_turntable_photos(tree: Tree, out_dir: Path, n: int, size: tuple[int, int] = PHOTO_SIZE,
                           label_views: int = LABEL_VIEWS, backend: str = "auto",
                           start_deg: float = START_AZIMUTH_DEG, timeout_s: float | None = None) -> tuple[Photo, ...]:
    """Render ``n`` turntable photos of ``tree`` and (re)write the tree directory ``out_dir`` with them.

    The photos go to ``out_dir/photos/NNN.png``, listed in tree.json with their azimuths (degrees,
    ``photo_azimuths(n, start_deg)``); ``label_views`` of them get a label image in ``out_dir/labels/``.
    Other folders already in ``out_dir`` (capture/, stereo/) are kept; ``out_dir`` is replaced
    atomically. ``size`` (w, h) pixels. The renderer's process reads the tree from ``out_dir`` when
    ``tree.path`` is that tree directory (as after ``prunevis synth`` wrote it), else from a temporary
    copy of ``tree``. Returns the photos as the tree directory now lists them.
    Raises PrunevisError when ``out_dir`` holds something other than a tree or rendering fails.
    """
    out_dir = Path(out_dir)
    if out_dir.exists() and not (out_dir.is_dir() and ((out_dir / MANIFEST).is_file() or not any(out_dir.iterdir()))):
        raise PrunevisError(f"{out_dir}: exists and is not a tree directory; refusing to replace it")
    azimuths = photo_azimuths(n, start_deg)
    labelled = label_indices(n, label_views)
    out_dir.parent.mkdir(parents=True, exist_ok=True)
    with tempfile.TemporaryDirectory(prefix=TEMP_PREFIX + "photos-", dir=out_dir.parent) as work:
        work_dir = Path(work)
        source = tree.path
        if source is None or Path(source).resolve() != out_dir.resolve() or not (out_dir / MANIFEST).is_file():
            source = write_tree_dir(tree, work_dir / "tree")  # the child reads the tree from a directory
        command = [sys.executable, "-m", "prunevis.synth.photos", str(source), str(work_dir / "render"),
                   "--azimuths=" + ",".join(repr(float(a)) for a in azimuths),
                   "--labelled=" + ",".join(map(str, labelled)), f"--size={size[0]}x{size[1]}",
                   "--backend", backend]
        try:
            done = subprocess.run(command, env=_child_env(backend), capture_output=True, text=True,
                                  timeout=timeout_s or 120.0 + 10.0 * n)
        except subprocess.TimeoutExpired:
            raise PrunevisError(f"{out_dir}: rendering {n} photos timed out") from None
        if done.returncode != 0:
            lines = [ln for ln in (done.stderr or "").strip().splitlines() if ln.strip()]
            reason = lines[-1].removeprefix("error: ") if lines else f"exit status {done.returncode}"
            raise PrunevisError(f"{out_dir}: turntable photos: {reason}")
        render = work_dir / "render"
        photos = [Photo(render / f"photo_{i:03d}.png", float(a)) for i, a in enumerate(azimuths)]
        _install(tree, out_dir, photos, render / LABELS_DIR)
    return read_tree_dir(out_dir).photos


if __name__ == "__main__":
    sys.exit(_child_main())
