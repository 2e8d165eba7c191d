"""``prunevis render``: PNGs, turntables, errors, both headless backends."""

from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
from PIL import Image

from prunevis.cli import main
from prunevis.model import write_tree_dir
from tests.conftest import simple_tree
from tests.render.image_match import image_difference


@pytest.fixture
def tree_dir(tmp_path: Path) -> Path:
    path = tmp_path / "simple"
    write_tree_dir(simple_tree(), path)
    return path


def test_render_png_with_options(gl_context, tree_dir, tmp_path, capsys):
    out = tmp_path / "shot.png"
    code = main(["render", str(tree_dir), "--out", str(out), "--size", "160x100", "--azimuth", "-60",
                 "--elevation", "20", "--select", "0,2", "--cut", "1", "--highlight-rank", "--no-shadow"])
    assert code == 0
    image = np.asarray(Image.open(out))
    assert image.shape == (100, 160, 3)
    assert "160x100" in capsys.readouterr().out
    plain = tmp_path / "plain.png"
    assert main(["render", str(tree_dir), "--out", str(plain), "--size", "160x100"]) == 0
    assert image_difference(image, np.asarray(Image.open(plain)))[0] > 0.5


def test_turntable_frames_and_gif(gl_context, tree_dir, tmp_path):
    frames = tmp_path / "frames"
    assert main(["render", str(tree_dir), "--out", str(frames), "--turntable", "3", "--size", "80x50"]) == 0
    files = sorted(frames.glob("frame_*.png"))
    assert [f.name for f in files] == ["frame_0000.png", "frame_0001.png", "frame_0002.png"]
    a, b = (np.asarray(Image.open(f)) for f in files[:2])
    assert not np.array_equal(a, b)  # the camera turned
    gif = tmp_path / "turn.gif"
    assert main(["render", str(tree_dir), "--out", str(gif), "--turntable", "2", "--size", "80x50"]) == 0
    assert Image.open(gif).n_frames == 2


def test_mp4_turntable_or_a_clear_error(gl_context, tree_dir, tmp_path, capsys):
    import importlib.util

    out = tmp_path / "turn.mp4"
    code = main(["render", str(tree_dir), "--out", str(out), "--turntable", "2", "--size", "80x48"])
    if importlib.util.find_spec("imageio_ffmpeg") is None:
        assert code == 2 and "imageio-ffmpeg" in capsys.readouterr().err
        assert not out.exists() and not list(tmp_path.glob(".prunevis-tmp-*"))
    else:
        assert code == 0 and out.stat().st_size > 0


@pytest.mark.parametrize("argv, message", [
    (["--size", "12by4"], "--size"),
    (["--select", "0,42"], "no branch 42"),
    (["--cut", "x"], "--cut"),
    (["--turntable", "3"], "turntable"),
])
def test_bad_options_are_one_line_errors(gl_context, tree_dir, tmp_path, capsys, argv, message):
    assert main(["render", str(tree_dir), "--out", str(tmp_path / "x.png"), *argv]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and message in err[0]
    assert not (tmp_path / "x.png").exists()


def test_render_treeviz_layout(gl_context, tree4, tmp_path):
    out = tmp_path / "tree4.png"
    assert main(["render", str(tree4), "--out", str(out), "--size", "160x100", "--select", "3"]) == 0
    assert np.asarray(Image.open(out)).shape == (100, 160, 3)


@pytest.mark.parametrize("backend", ["osmesa", "auto"])
def test_backend_in_a_fresh_process_draws_the_same_picture(gl_context, tree_dir, tmp_path, backend):
    env = {k: v for k, v in os.environ.items() if k != "PYOPENGL_PLATFORM"}
    out = tmp_path / f"{backend}.png"
    cmd = [sys.executable, "-m", "prunevis", "render", str(tree_dir), "--out", str(out), "--size", "160x100",
           "--backend", backend]
    done = subprocess.run(cmd, env=env, capture_output=True, text=True, timeout=120)
    assert done.returncode == 0, done.stderr
    here = tmp_path / "here.png"
    assert main(["render", str(tree_dir), "--out", str(here), "--size", "160x100"]) == 0
    mean, fraction = image_difference(np.asarray(Image.open(out)), np.asarray(Image.open(here)))
    assert mean < 1.0 and fraction < 0.01


def test_auto_falls_back_to_osmesa_when_egl_does_not_initialise(gl_context):
    code = ("import prunevis.render.headless as h\n"
            "h._egl_works = lambda: False\n"
            "print(h.prepare_platform('auto'))\n"
            "import os, sys; assert 'OpenGL' not in sys.modules; print(os.environ['PYOPENGL_PLATFORM'])\n")
    env = {k: v for k, v in os.environ.items() if k != "PYOPENGL_PLATFORM"}
    done = subprocess.run([sys.executable, "-c", code], env=env, capture_output=True, text=True, timeout=60)
    assert done.returncode == 0, done.stderr
    assert done.stdout.split() == ["osmesa", "osmesa"]


def test_show_ids_labels_the_drawn_branches(gl_context, tree_dir, tmp_path):
    from prunevis.render.camera import default_camera
    from prunevis.render.labels import visible_labels
    from prunevis.render.state import ViewState

    plain, labelled = tmp_path / "plain.png", tmp_path / "ids.png"
    base = ["render", str(tree_dir), "--size", "320x200", "--cut", "1"]
    assert main([*base, "--out", str(plain)]) == 0
    assert main([*base, "--out", str(labelled), "--show-ids"]) == 0
    a, b = (np.asarray(Image.open(p)).astype(int) for p in (plain, labelled))
    tree = simple_tree()
    spots = visible_labels(tree, default_camera(tree), ViewState(cut=frozenset([1])), 320, 200)
    assert sorted(spots) == [0, 2, 3]
    for x, y in spots.values():  # a dark box with white text at each label
        patch = np.abs(a - b)[int(y) - 4:int(y) + 5, int(x) - 4:int(x) + 5]
        assert patch.max() > 60
