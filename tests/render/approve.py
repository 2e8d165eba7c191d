"""Regenerate the approved images: ``python -m tests.render.approve [NAME ...]`` (look at them before committing)."""

from __future__ import annotations

import sys
import warnings

from prunevis.render.headless import prepare_platform


def main(names: list[str]) -> int:
    backend = prepare_platform("auto")
    from PIL import Image

    from prunevis.render.headless import HeadlessContext
    from prunevis.render.renderer import TreeRenderer
    from tests.render.conftest import SIZE
    from tests.render.image_match import APPROVED
    from tests.render.scenes import SCENES

    APPROVED.mkdir(exist_ok=True)
    with HeadlessContext(SIZE, backend) as ctx:
        for name in names or list(SCENES):
            with warnings.catch_warnings():
                warnings.simplefilter("ignore")
                tree, camera, state = SCENES[name]()
            renderer = TreeRenderer()
            renderer.set_tree(tree)
            renderer.draw(ctx.width, ctx.height, camera, state, ctx.fbo)
            Image.fromarray(ctx.read()).save(APPROVED / f"{name}.png", optimize=True)
            renderer.release()
            print(f"{APPROVED / name}.png ({backend})")
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
