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


def test_settings_before_or_after_the_verb_reach_every_verb(tmp_path) -> None:  # noqa: ANN001
    from prunevis.cli import VERBS, build_parser

    parser = build_parser()
    given = str(tmp_path / "mine.json")
    for verb in VERBS:
        try:
            args = parser.parse_known_args(["--settings", given, verb])[0]
        except SystemExit:  # a verb with required arguments: its own parse is tested elsewhere
            continue
        assert args.settings == given, verb
    assert parser.parse_args(["view", "--settings", given]).settings == given
    assert parser.parse_args(["view"]).settings is None


def test_view_uses_the_settings_file_given_before_the_verb(tmp_path) -> None:  # noqa: ANN001
    from prunevis.pruning.settings import Settings, save_settings

    path = tmp_path / "mine.json"
    save_settings(Settings().with_target(0.77), path)
    env = {k: v for k, v in os.environ.items() if k not in ("DISPLAY", "WAYLAND_DISPLAY", "PYOPENGL_PLATFORM")}
    proc = subprocess.run([sys.executable, "-m", "prunevis", "--settings", str(path), "view", "--picture",
                           str(tmp_path / "v.png")], env=env, capture_output=True, text=True, timeout=120, cwd=tmp_path)
    assert proc.returncode == 0, proc.stderr
    assert "(target 0.77)" in proc.stdout
