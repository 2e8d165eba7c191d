"""Renderer figures on this machine's headless GL (Mesa llvmpipe through EGL), printed as ratios.

- frame time at 1280x800 with read-back of every frame, all passes on (sky, shadow, bark, ground,
  contours of a selection + diameter rank + hover), camera orbiting 2 degrees a frame; baseline measured
  in the same run: the same frames with the tree pass alone (no shadow, no contours). Trees: TreeViz
  tree4 (real, when ../shared/real is present) and a ~200k-triangle synthetic tree.
- the same with the shadow map redrawn every frame (a cut toggled each frame), the worst case.
- pick latency (one-pixel ID render + read), against the 10 ms target.
- ``prunevis render`` wall time, start to PNG, with a cold and with a warm Mesa shader cache.
- how often the kept images (shadow map, sky image) were redrawn while orbiting: once each when cached.
- with ``BENCH_RENDER_AGAINST=<git revision>`` (e.g. ``HEAD~5``): tree4's all-passes frame time of this tree
  and of that revision's renderer, each in fresh processes taking turns (so both see the same machine load),
  printed as a ratio.

Run: scripts/bench render   (or PYOPENGL_PLATFORM=egl python benchmarks/bench_render.py)
"""

from __future__ import annotations

import os
import shutil
import subprocess
import sys
import tempfile
import time
import warnings
from pathlib import Path

from prunevis.render.headless import prepare_platform

BACKEND = prepare_platform(os.environ.get("PRUNEVIS_RENDER_BACKEND", "auto"))

import numpy as np  # noqa: E402

from prunevis.render.camera import default_camera  # noqa: E402
from prunevis.render.headless import HeadlessContext  # noqa: E402
from prunevis.render.state import ViewState  # noqa: E402

SIZE = (1280, 800)
FRAMES = 30
ROOT = Path(__file__).resolve().parents[1]
REAL = ROOT.parent / "shared" / "real" / "treeviz" / "tree4"


def say(text: str) -> None:
    sys.stdout.write(text + "\n")
    sys.stdout.flush()


def frame_times(ctx, renderer, tree, states, frames=FRAMES):
    """(median wall s, median process CPU s) per frame, each frame drawn and read back."""
    from OpenGL import GL

    camera = default_camera(tree)
    renderer.set_tree(tree)
    renderer.draw(ctx.width, ctx.height, camera, states[0], ctx.fbo)
    ctx.read()
    wall, cpu = [], []
    for k in range(frames):
        camera.orbit(2.0, 0.0)
        GL.glFinish()
        t0, c0 = time.perf_counter(), time.process_time()
        renderer.draw(ctx.width, ctx.height, camera, states[k % len(states)], ctx.fbo)
        ctx.read()
        wall.append(time.perf_counter() - t0)
        cpu.append(time.process_time() - c0)
    return float(np.median(wall)), float(np.median(cpu))


def pick_latency(ctx, renderer, tree, state, n=40):
    """(median s reading the last frame's ID pixel, median s with a one-pixel render: camera moved)."""
    camera = default_camera(tree)
    renderer.set_tree(tree)
    renderer.draw(ctx.width, ctx.height, camera, state, ctx.fbo)
    ids = renderer.branch_id_image()
    ys, xs = np.nonzero(ids >= 0)
    rng = np.random.default_rng(1)
    cached, rendered = [], []
    for k in rng.choice(len(xs), min(n, len(xs)), replace=False):
        t0 = time.perf_counter()
        renderer.pick(xs[k], ys[k], ctx.width, ctx.height, camera, state)
        cached.append(time.perf_counter() - t0)
    moved = default_camera(tree)
    for k in rng.choice(len(xs), min(n, len(xs)), replace=False):
        moved.orbit(0.01, 0.0)  # a new camera every pick: the ID buffer is stale
        t0 = time.perf_counter()
        renderer.pick(xs[k], ys[k], ctx.width, ctx.height, moved, state)
        rendered.append(time.perf_counter() - t0)
    return float(np.median(cached)), float(np.median(rendered))


def cli_wall(tree_dir: Path, cache: Path) -> float:
    env = {**{k: v for k, v in os.environ.items() if k != "PYOPENGL_PLATFORM"}, "MESA_SHADER_CACHE_DIR": str(cache)}
    with tempfile.TemporaryDirectory() as tmp:
        t0 = time.perf_counter()
        subprocess.run([sys.executable, "-m", "prunevis", "render", str(tree_dir), "--out", f"{tmp}/shot.png",
                        "--select", "1,3", "--highlight-rank"], env=env, check=True, capture_output=True)
        return time.perf_counter() - t0


def load_tree4():
    from prunevis.model import load_tree

    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        return load_tree(REAL)


def full_state(tree) -> ViewState:
    ids = tree.branch_ids
    return ViewState(selected=(ids[1], ids[3]), current=ids[3], hover=ids[0], highlight_rank=True)


def frames_child() -> int:
    """Child process: tree4 all passes with the renderer on this process's path; prints 'FRAMES wall cpu' (s)."""
    from prunevis.render.renderer import TreeRenderer

    tree = load_tree4()
    with HeadlessContext(SIZE, BACKEND) as ctx:
        renderer = TreeRenderer()
        wall, cpu = frame_times(ctx, renderer, tree, [full_state(tree)])
        renderer.release()
    say(f"FRAMES {wall} {cpu}")
    return 0


def export_revision(rev: str, into: Path) -> Path:
    """``src`` of git revision ``rev`` under ``into``, with its shaders where an installed package has them."""
    archive = subprocess.run(["git", "-C", str(ROOT), "archive", rev, "src", "shaders"], check=True,
                             capture_output=True).stdout
    subprocess.run(["tar", "-x", "-C", str(into)], input=archive, check=True)
    shutil.copytree(into / "shaders", into / "src" / "prunevis" / "shaders")
    (into / "src" / "prunevis" / "data").symlink_to(ROOT / "data")
    return into / "src"


def against_revision(rev: str, rounds: int = 3) -> None:
    """tree4 all-passes frame time of this tree vs revision ``rev``, fresh processes taking turns."""
    def child(pythonpath: Path | None) -> tuple[float, float]:
        env = dict(os.environ)
        if pythonpath is not None:
            env["PYTHONPATH"] = str(pythonpath)
        out = subprocess.run([sys.executable, __file__, "--frames-child"], env=env, check=True,
                             capture_output=True, text=True).stdout
        wall, cpu = (float(v) for v in out.split("FRAMES", 1)[1].split()[:2])
        return wall, cpu

    with tempfile.TemporaryDirectory() as tmp:
        old_src = export_revision(rev, Path(tmp))
        mine, theirs = [], []
        for _ in range(rounds):
            mine.append(child(None))
            theirs.append(child(old_src))
    (w1, c1), (w0, c0) = (np.median(np.array(x), axis=0) for x in (mine, theirs))
    say(f"tree4 all passes against {rev} (fresh processes taking turns, {rounds} each, median of medians): "
        f"{rev} {w0 * 1e3:.1f} ms/frame (CPU {c0 * 1e3:.1f} ms), this tree {w1 * 1e3:.1f} ms/frame "
        f"(CPU {c1 * 1e3:.1f} ms) = {w0 / w1:.2f}x faster wall, {c0 / c1:.2f}x less CPU")


def main() -> int:
    from prunevis.render.renderer import TreeRenderer
    from prunevis.synth.tree import generate_tree

    trees = []
    if REAL.exists():
        trees.append(("tree4", load_tree4()))
    else:
        say(f"(skipping tree4: {REAL} is not present)")
    trees.append(("synth-200k", generate_tree(3, 40, 3.0, True, 78)))
    say(f"backend {BACKEND}, {SIZE[0]}x{SIZE[1]}, read-back every frame, median of {FRAMES} frames, "
          f"load average {os.getloadavg()[0]:.1f} on {os.cpu_count()} CPUs")
    with HeadlessContext(SIZE, BACKEND) as ctx:
        renderer = TreeRenderer()
        for name, tree in trees:
            ids = tree.branch_ids
            full = [full_state(tree)]
            plain = [ViewState(shadow=False)]
            recast = [ViewState(selected=(ids[1],), current=ids[1], highlight_rank=True, cut=frozenset([ids[k % 2]]))
                      for k in range(2)]
            wall0, cpu0 = frame_times(ctx, renderer, tree, plain)
            before = dict(getattr(renderer, "redraws", {}))
            wall1, cpu1 = frame_times(ctx, renderer, tree, full)
            redrawn = {k: v - before.get(k, 0) for k, v in getattr(renderer, "redraws", {}).items()}
            wall2, cpu2 = frame_times(ctx, renderer, tree, recast)
            tris = renderer.geometry.triangle_count
            say(f"{name} ({tris} triangles):")
            say(f"  baseline, no shadow, no contours: {wall0 * 1e3:6.1f} ms/frame ({1 / wall0:5.1f} fps), "
                f"CPU {cpu0 * 1e3:.1f} ms")
            say(f"  all passes: {wall1 * 1e3:6.1f} ms/frame ({1 / wall1:5.1f} fps), CPU {cpu1 * 1e3:.1f} ms"
                f"  = {wall1 / wall0:.2f}x baseline, {1 / wall1 / 30:.2f}x the 30 fps target")
            if redrawn:
                say(f"  kept images redrawn while orbiting {FRAMES + 1} frames: "
                    + ", ".join(f"{k} {v}x" for k, v in sorted(redrawn.items())))
            say(f"  all passes, shadow redrawn every frame: {wall2 * 1e3:6.1f} ms/frame ({1 / wall2:5.1f} fps), "
                f"CPU {cpu2 * 1e3:.1f} ms  = {wall2 / wall0:.2f}x baseline")
            cached, rendered = pick_latency(ctx, renderer, tree, full[0])
            say(f"  pick, last frame's ID pixel: {cached * 1e3:.2f} ms = {cached / 0.010:.2f}x the 10 ms target; "
                f"after a camera move (one-pixel render): {rendered * 1e3:.2f} ms = {rendered / 0.010:.2f}x")
        renderer.release()
    if REAL.exists():
        with tempfile.TemporaryDirectory() as cache:
            cold = cli_wall(REAL, Path(cache))
            warm = cli_wall(REAL, Path(cache))
        say(f"prunevis render tree4 1280x800, start to PNG: cold shader cache {cold:.2f} s, warm {warm:.2f} s "
            f"= {warm / 2.0:.2f}x the 2 s target (warm/cold {warm / cold:.2f})")
    against = os.environ.get("BENCH_RENDER_AGAINST")
    if against and REAL.exists():
        against_revision(against)
    return 0


if __name__ == "__main__":
    if sys.argv[1:] == ["--frames-child"]:
        sys.exit(frames_child())
    sys.exit(main())
