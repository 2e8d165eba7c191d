"""The overlay picture of a report: the reconstruction with the true tree drawn over it as a ghost.

PyOpenGL fixes its platform at its first import, so the picture is rendered in a child process
(``python -m prunevis.evaluate.overlay RECON TRUTH OUT.png``) started with ``PYOPENGL_PLATFORM=egl``;
the evaluating process never imports OpenGL. Without a usable renderer the child fails and the report
says why instead of showing the picture.
"""

from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

OVERLAY_TIMEOUT_S = 120.0


def render_overlay(recon: Path, truth: Path | None, out_png: Path,
                   size: tuple[int, int] = (1024, 768)) -> str | None:
    """Render ``recon`` with ``truth`` overlaid (or alone when None) to ``out_png``.

    Returns None on success, else one line saying why no picture was made.
    """
    env = dict(os.environ)
    env.setdefault("PYOPENGL_PLATFORM", "egl")
    cmd = [sys.executable, "-m", "prunevis.evaluate.overlay", str(recon), str(truth or "-"), str(out_png),
           f"{size[0]}x{size[1]}"]
    try:
        proc = subprocess.run(cmd, env=env, capture_output=True, text=True, timeout=OVERLAY_TIMEOUT_S)
    except (OSError, subprocess.TimeoutExpired) as exc:
        return f"the renderer did not run: {exc}"
    if proc.returncode != 0 or not out_png.is_file():
        lines = (proc.stderr or proc.stdout).strip().splitlines()
        return f"rendering is unavailable here: {lines[-1] if lines else f'exit status {proc.returncode}'}"
    return None


def _main(argv: list[str]) -> int:
    recon_path, truth_path, out, size = argv
    from ..model import load_tree
    from ..render.headless import prepare_platform

    prepare_platform("auto")
    import numpy as np

    from ..model.atomic import write_bytes_atomic
    from ..model.images import encode_png
    from ..render.camera import OrbitCamera, tree_bounds
    from ..render.headless import render_image
    from ..render.state import ViewState

    recon = load_tree(recon_path)
    truth = None if truth_path == "-" else load_tree(truth_path)
    lo, hi = tree_bounds(recon)
    if truth is not None:
        tlo, thi = tree_bounds(truth)
        lo, hi = np.minimum(lo, tlo), np.maximum(hi, thi)
    camera = OrbitCamera()
    camera.fit(lo, hi)
    width, height = (int(v) for v in size.split("x"))
    image = render_image(recon, camera, ViewState(shadow=False, overlay=truth), (width, height))
    write_bytes_atomic(Path(out), encode_png(image))
    return 0


if __name__ == "__main__":
    try:
        sys.exit(_main(sys.argv[1:]))
    except Exception as exc:  # the parent reports this line instead of the picture
        sys.stderr.write(f"{type(exc).__name__}: {exc}\n")
        sys.exit(1)
