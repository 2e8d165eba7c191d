"""Turntable photos and label images: manifest, azimuth convention, mirrored views, labels back to branches."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
from PIL import Image

from prunevis.cli import main
from prunevis.errors import PrunevisError
from prunevis.model import load_tree, write_tree_dir
from prunevis.render.camera import default_camera
from prunevis.synth.photos import (
    BACKGROUND_RGB,
    TRUNK_RGB,
    decode_label_image,
    label_image,
    label_palette,
    photo_azimuths,
    photo_camera,
    read_labels,
    write_turntable_photos,
)
from tests.conftest import simple_tree, skip_unless_ci

N = 8
SIZE = (124, 300)


def _render_or_skip(*args, **kwargs):
    try:
        return write_turntable_photos(*args, **kwargs)
    except PrunevisError as exc:
        if "no headless OpenGL" in str(exc):
            skip_unless_ci(f"headless rendering unavailable: {exc}")
        raise


@pytest.fixture(scope="module")
def shot(tmp_path_factory):
    """A tree directory with a stand-in capture and stereo folder, then N photos, all labelled."""
    tree = simple_tree()
    out = tmp_path_factory.mktemp("photos") / "tree"
    write_tree_dir(tree, out)
    (out / "capture" / "front").mkdir(parents=True)
    (out / "capture" / "front" / "depth.png").write_bytes(b"depth bytes")
    (out / "stereo").mkdir()
    (out / "stereo" / "left.png").write_bytes(b"left bytes")
    photos = _render_or_skip(tree, out, N, size=SIZE, label_views=N)
    return tree, out, photos


def _photo(path: Path) -> np.ndarray:
    return np.asarray(Image.open(path).convert("RGB")).astype(np.int64)


def _ids(entry: dict, meta: dict) -> np.ndarray:
    return decode_label_image(np.asarray(Image.open(entry["file"])), meta["colors"], meta["trunk"])


def test_photos_listed_evenly_spaced_and_loaded(shot) -> None:
    tree, out, photos = shot
    files = sorted((out / "photos").glob("*.png"))
    assert len(files) == N and len(photos) == N
    manifest = json.loads((out / "tree.json").read_text())
    assert [p["file"] for p in manifest["photos"]] == [f"photos/{f.name}" for f in files]
    azimuths = np.array([p["azimuth_deg"] for p in manifest["photos"]])
    assert azimuths[0] == -90.0
    steps = (np.diff(np.append(azimuths, azimuths[0])) + 360.0) % 360.0
    assert np.allclose(steps, 360.0 / N)
    loaded = load_tree(out)
    assert [p.azimuth_deg for p in loaded.photos] == list(azimuths)
    assert all(p.path.is_file() for p in loaded.photos)
    assert Image.open(loaded.photos[0].path).size == SIZE
    assert len(loaded.branches) == len(tree.branches)


def test_sibling_folders_survive_the_rewrite(shot) -> None:
    _, out, _ = shot
    assert (out / "capture" / "front" / "depth.png").read_bytes() == b"depth bytes"
    assert (out / "stereo" / "left.png").read_bytes() == b"left bytes"
    assert not list(out.parent.glob(".prunevis-*"))


def test_photo_at_a_differs_from_a_plus_180_as_its_mirror(shot) -> None:
    """Seen from the other side a tree is its mirror image (up to perspective): what lies left of the trunk
    at A lies right of it at A + 180, height band by height band."""
    _, out, photos = shot
    h = SIZE[1] // 2  # the top half: sky behind the tree (the camera is level with the trunk's middle)
    x = np.arange(SIZE[0]) + 0.5 - SIZE[0] / 2
    left, right = x < -12, x > 12  # outside the trunk's band
    correlations = []
    for i in range(N // 2):
        a, b = _photo(photos[i].path)[:h], _photo(photos[i + N // 2].path)[:h]
        sil_a, sil_b = (p[..., 0] - p[..., 2] > -10 for p in (a, b))  # bark is red-brown, sky blue
        assert 0.01 < sil_a.mean() < 0.5 and (sil_a != sil_b).mean() > 0.002
        side_a, side_b = ((s[:, left].sum(1) - s[:, right].sum(1)).reshape(-1, 10).sum(1) for s in (sil_a, sil_b))
        correlations.append(np.corrcoef(side_a, -side_b)[0, 1])
    assert min(correlations) > 0.0 and np.mean(correlations) > 0.5, correlations


def test_label_silhouette_is_the_photo_silhouette(shot) -> None:
    _, out, photos = shot
    meta = read_labels(out)
    assert len(meta["images"]) == N
    h = SIZE[1] // 2
    for entry, photo in zip(meta["images"], photos):
        assert entry["azimuth_deg"] == photo.azimuth_deg and out / entry["photo"] == photo.path
        tree_px = _ids(entry, meta)[:h] > -2
        p = _photo(photo.path)[:h]
        assert ((p[..., 0] - p[..., 2] > -10) == tree_px).mean() > 0.98


def _polyline_distance(points: np.ndarray, line: np.ndarray) -> np.ndarray:
    """(n,) pixels from each point (n, 2) to the polyline (m, 2)."""
    a, b = line[:-1][None], line[1:][None]
    p = points[:, None]
    t = np.clip(((p - a) * (b - a)).sum(-1) / np.maximum(((b - a) ** 2).sum(-1), 1e-12), 0, 1)
    return np.linalg.norm(p - (a + t[..., None] * (b - a)), axis=-1).min(axis=1)


def test_label_pixels_lie_on_their_branch(shot) -> None:
    tree, out, _ = shot
    meta = read_labels(out)
    assert sorted(meta["colors"].values()) == tree.branch_ids
    f_px = SIZE[1] / 2 / np.tan(np.radians(meta["fov_deg"]) / 2)
    for entry in meta["images"]:
        ids = _ids(entry, meta)
        camera = photo_camera(tree, entry["azimuth_deg"], SIZE)
        eye = camera.eye()
        for part_id, circles in [(-1, tree.trunk.circles)] + [(b.id, b.circles) for b in tree.branches]:
            ys, xs = np.nonzero(ids == part_id)
            if part_id == -1:
                assert len(xs) > 100  # the trunk is always seen
            if not len(xs):
                continue
            line = camera.project(circles.centers, *SIZE)
            reach = (circles.radii / np.linalg.norm(circles.centers - eye, axis=1)).max() * f_px
            d = _polyline_distance(np.column_stack([xs, ys]) + 0.5, line)
            assert d.max() < reach + 2.0, (entry["file"].name, part_id, d.max(), reach)


def test_azimuth_convention_puts_branches_on_the_right_side(shot) -> None:
    """At azimuth A the camera's right is (-sin A, cos A, 0): a branch growing towards azimuth phi shows
    right of the trunk where sin(phi - A) > 0, as the window's camera sees it."""
    tree, out, _ = shot
    meta = read_labels(out)
    checked = 0
    for entry in meta["images"]:
        ids = _ids(entry, meta)
        trunk_x = np.nonzero(ids == -1)[1].mean()
        for b in tree.branches:
            d = b.circles.centers[-1] - b.circles.centers[0]
            side = np.sin(np.arctan2(d[1], d[0]) - np.radians(entry["azimuth_deg"]))
            xs = np.nonzero(ids == b.id)[1]
            if abs(side) > 0.5 and len(xs) > 10:
                assert np.sign(xs.mean() - trunk_x) == np.sign(side), (entry["azimuth_deg"], b.id)
                # the window's own camera at that azimuth (its home framing) sees the branch on that side too
                window = default_camera(tree, entry["azimuth_deg"]).project(
                    np.array([b.circles.centers[-1], tree.trunk.circles.centers[0]]), 640, 400)
                assert np.sign(window[0, 0] - window[1, 0]) == np.sign(side)
                checked += 1
    assert checked >= N


def test_synth_cli_writes_photos_and_keeps_the_capture(tmp_path, capsys) -> None:
    out = tmp_path / "t"
    code = main(["synth", str(out), "--seed", "5", "--branches", "10", "--height", "1.4", "--no-shoots",
                 "--sides", "8", "--views", "front", "--photos", "4"])
    if code != 0 and "no headless OpenGL" in capsys.readouterr().err:
        skip_unless_ci("headless rendering unavailable")
    assert code == 0
    tree = load_tree(out)
    assert [p.azimuth_deg for p in tree.photos] == [-90.0, 0.0, 90.0, -180.0]
    assert (out / "capture" / "capture.json").is_file() and (out / "capture" / "front" / "depth.png").is_file()
    assert len(read_labels(out)["images"]) == 4
    assert tree.truth is not None and len(tree.branches) == 10


def test_a_failed_render_leaves_the_tree_directory_alone(tmp_path, monkeypatch) -> None:
    out = tmp_path / "t"
    write_tree_dir(simple_tree(), out)
    (out / "capture").mkdir()
    before = sorted(p.relative_to(out) for p in out.rglob("*"))

    def failing(command, **kwargs):
        assert kwargs["env"].get("PYOPENGL_PLATFORM") in (None, "egl", "osmesa")  # never the window's GLX
        return subprocess.CompletedProcess(command, 2, "", "Traceback...\nerror: EGL: no context here\n")

    monkeypatch.setenv("PYOPENGL_PLATFORM", "glx")
    monkeypatch.setattr("prunevis.synth.photos.subprocess.run", failing)
    with pytest.raises(PrunevisError, match="turntable photos: EGL: no context here$"):
        write_turntable_photos(simple_tree(), out, 4)
    assert sorted(p.relative_to(out) for p in out.rglob("*")) == before
    assert not list(tmp_path.glob(".prunevis-*"))


def test_refuses_a_folder_that_is_not_a_tree(tmp_path) -> None:
    (tmp_path / "x").mkdir()
    (tmp_path / "x" / "notes.txt").write_text("mine")
    with pytest.raises(PrunevisError, match="not a tree directory"):
        write_turntable_photos(simple_tree(), tmp_path / "x", 4)
    with pytest.raises(PrunevisError, match="at least one photo"):
        photo_azimuths(0)


def test_child_reports_one_line_on_a_bad_tree(tmp_path) -> None:
    done = subprocess.run([sys.executable, "-m", "prunevis.synth.photos", str(tmp_path / "missing"),
                           str(tmp_path / "o"), "--azimuths=0"], capture_output=True, text=True, timeout=60)
    assert done.returncode == 2
    lines = done.stderr.strip().splitlines()
    assert len(lines) == 1 and "missing" in lines[0]


def test_palette_is_distinct_and_round_trips() -> None:
    colours = label_palette(300)
    as_tuples = {tuple(c) for c in colours}
    assert len(as_tuples) == 300 and TRUNK_RGB not in as_tuples and BACKGROUND_RGB not in as_tuples
    ids = np.array([[-2, -1, 7], [3, 7, -2]])
    picture = label_image(ids, [3, 7])
    colors = {"#" + "".join(f"{int(v):02x}" for v in c): b for c, b in zip(label_palette(2), [3, 7])}
    assert np.array_equal(decode_label_image(picture, colors), ids)
