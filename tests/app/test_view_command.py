"""``prunevis view`` without a display: the summary, and the picture the window would show."""

from __future__ import annotations

import os
import subprocess
import sys

import numpy as np


def test_view_without_display_prints_summary_and_writes_picture(tmp_path) -> None:  # noqa: ANN001
    env = {k: v for k, v in os.environ.items() if k not in ("DISPLAY", "WAYLAND_DISPLAY", "PYOPENGL_PLATFORM")}
    out = tmp_path / "view.png"
    proc = subprocess.run([sys.executable, "-m", "prunevis", "view", "--picture", str(out)], env=env,
                          capture_output=True, text=True, timeout=120, cwd=tmp_path)
    assert proc.returncode == 0, proc.stderr
    assert "no display" in proc.stderr and "indoor1" in proc.stdout
    if "no off-screen OpenGL" in proc.stderr:
        assert not out.exists()
        return
    from PIL import Image

    image = np.asarray(Image.open(out))
    assert image.shape == (800, 1280, 3) and image.std() > 5
    assert f"picture: {out}" in proc.stdout
