"""The overlay picture of a report: the reconstruction with the true tree drawn over it as a ghost; the
true branches that the reconstruction missed and its spurious branches are painted in their own colours,
and a legend says which is which.

PyOpenGL fixes its platform at its first import, so the picture is rendered in a child process
(``python -m prunevis.evaluate.overlay RECON TRUTH OUT.png WxH [--missed IDS] [--spurious IDS]``) started
with ``PYOPENGL_PLATFORM=egl``; the evaluating process never imports OpenGL. Without a usable renderer the
child fails and the report says why instead of showing the picture. The marks come from the renderer's
branch-ID buffer (each branch's own pixels, widened by ``MARK_WIDEN_PX`` so that thin branches show).
"""

from __future__ import annotations

import argparse
import contextlib
import os
import subprocess
import sys
from collections.abc import Iterable, Sequence
from pathlib import Path

import numpy as np

MISSED_RGB = (235, 45, 35)  # red: a true branch that the reconstruction does not have
SPURIOUS_RGB = (215, 0, 215)  # magenta: a reconstructed branch that matches no true branch
RECON_RGB = (128, 102, 79)  # the bark (render.colors.BARK_LIGHT), for the legend
GHOST_RGB = (160, 190, 165)  # the truth's translucent ghost over the sky, for the legend
MARK_WIDEN_PX = 2
LEGEND_MARGIN_PX = 12
OVERLAY_TIMEOUT_S = 120.0


def _ids(ids: Iterable[int]) -> str:
    return ",".join(str(int(i)) for i in ids)


def render_overlay(recon: Path, truth: Path | None, out_png: Path, size: tuple[int, int] = (1024, 768),
                   missed: Iterable[int] = (), spurious: Iterable[int] = ()) -> str | None:
    """Render ``recon`` with ``truth`` overlaid (or alone when None) to ``out_png``; the truth's branches
    ``missed`` and the reconstruction's ``spurious`` (ids) are painted in ``MISSED_RGB`` and
    ``SPURIOUS_RGB``. A legend is drawn whenever there is a truth or a mark.

    Returns None on success, else one line saying why no picture was made.
    """
    env = dict(os.environ)
    env.setdefault("PYOPENGL_PLATFORM", "egl")
    cmd = [sys.executable, "-m", "prunevis.evaluate.overlay", str(recon), str(truth or "-"), str(out_png),
           f"{size[0]}x{size[1]}", "--missed", _ids(missed), "--spurious", _ids(spurious)]
    try:
        proc = subprocess.run(cmd, env=env, capture_output=True, text=True, timeout=OVERLAY_TIMEOUT_S)
    except (OSError, subprocess.TimeoutExpired) as exc:
        return f"the renderer did not run: {exc}"
    if proc.returncode != 0 or not out_png.is_file():
        lines = (proc.stderr or proc.stdout).strip().splitlines()
        return f"rendering is unavailable here: {lines[-1] if lines else f'exit status {proc.returncode}'}"
    return None


def legend_entries(truth: bool, missed: int, spurious: int, missed_drawn: bool = True) -> list[tuple[str, tuple]]:
    """(label, RGB) of the legend, top to bottom; ``missed``/``spurious`` are the counts shown."""
    entries: list[tuple[str, tuple]] = [("reconstruction", RECON_RGB)]
    if truth:
        entries.append(("truth (translucent ghost)", GHOST_RGB))
    entries.append((f"missed true branch ({missed})" + ("" if missed_drawn or not missed else
                                                        ": no geometry to draw"), MISSED_RGB))
    entries.append((f"spurious branch ({spurious})", SPURIOUS_RGB))
    return entries


def draw_legend(image: np.ndarray, entries: Sequence[tuple[str, tuple]]) -> np.ndarray:
    """A copy of ``image`` (h, w, 3) uint8 with a legend box in the top-left corner: a colour swatch and
    a label per entry."""
    from PIL import Image, ImageDraw, ImageFont

    picture = Image.fromarray(image)
    draw = ImageDraw.Draw(picture, "RGBA")
    try:
        font = ImageFont.load_default(size=max(11, image.shape[0] // 48))
    except TypeError:  # Pillow without a scalable default font
        font = ImageFont.load_default()
    line = max(draw.textbbox((0, 0), label, font=font)[3] for label, _ in entries) + 6
    swatch = line - 6
    width = max(draw.textbbox((0, 0), label, font=font)[2] for label, _ in entries) + swatch + 22
    x0 = y0 = LEGEND_MARGIN_PX
    draw.rectangle((x0, y0, x0 + width, y0 + 8 + line * len(entries)), fill=(25, 25, 25))
    for k, (label, rgb) in enumerate(entries):
        top = y0 + 6 + k * line
        draw.rectangle((x0 + 6, top, x0 + 6 + swatch, top + swatch), fill=tuple(rgb))
        draw.text((x0 + swatch + 14, top), label, fill=(255, 255, 255), font=font)
    return np.asarray(picture).copy()


def paint(image: np.ndarray, mask: np.ndarray, rgb: tuple) -> None:
    """Paint ``mask`` (h, w) bool, widened by ``MARK_WIDEN_PX``, in ``rgb`` on ``image`` in place."""
    if not mask.any():
        return
    from scipy.ndimage import binary_dilation

    image[binary_dilation(mask, iterations=MARK_WIDEN_PX)] = rgb


def _id_list(text: str) -> list[int]:
    return [int(v) for v in text.split(",") if v.strip()]


def _main(argv: list[str]) -> int:
    parser = argparse.ArgumentParser(prog="prunevis.evaluate.overlay")
    parser.add_argument("recon")
    parser.add_argument("truth")
    parser.add_argument("out")
    parser.add_argument("size")
    parser.add_argument("--missed", type=_id_list, default=[])
    parser.add_argument("--spurious", type=_id_list, default=[])
    args = parser.parse_args(argv)
    from ..model import load_tree
    from ..render.headless import prepare_platform

    prepare_platform("auto")

    from ..model.atomic import write_bytes_atomic
    from ..model.images import encode_png
    from ..render.camera import OrbitCamera, tree_bounds
    from ..render.headless import render_frames
    from ..render.state import ViewState

    recon = load_tree(args.recon)
    truth = None if args.truth == "-" else load_tree(args.truth)
    lo, hi = tree_bounds(recon)
    if truth is not None:
        tlo, thi = tree_bounds(truth)
        lo, hi = np.minimum(lo, tlo), np.maximum(hi, thi)
    camera = OrbitCamera()
    camera.fit(lo, hi)
    width, height = (int(v) for v in args.size.split("x"))
    missed = [i for i in args.missed if truth is not None and any(b.id == i for b in truth.branches)]
    with contextlib.closing(render_frames(recon, [camera], ViewState(shadow=False, overlay=truth),
                                          (width, height))) as frames:
        image, renderer = next(frames)
        spurious_mask = np.isin(renderer.branch_id_image(), args.spurious)
    missed_mask = np.zeros_like(spurious_mask)
    if truth is not None and missed:  # the missed branches alone, from the same camera
        hidden = frozenset(b.id for b in truth.branches if b.id not in missed)
        with contextlib.closing(render_frames(truth, [camera], ViewState(shadow=False, cut=hidden),
                                              (width, height))) as frames:
            missed_mask = np.isin(next(frames)[1].branch_id_image(), missed)
    image = image.copy()
    paint(image, spurious_mask, SPURIOUS_RGB)
    paint(image, missed_mask, MISSED_RGB)
    if truth is not None or args.missed or args.spurious:
        image = draw_legend(image, legend_entries(truth is not None, len(args.missed), len(args.spurious),
                                                  missed_drawn=truth is not None))
    write_bytes_atomic(Path(args.out), encode_png(image))
    return 0


if __name__ == "__main__":
    try:
        sys.exit(_main(sys.argv[1:]))
    except Exception as exc:  # the parent reports this line instead of the picture
        sys.stderr.write(f"{type(exc).__name__}: {exc}\n")
        sys.exit(1)
