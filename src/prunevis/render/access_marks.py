"""Access marks for pictures: each checked cut as a disc (green reachable, red blocked) with its place in
the cutting order, its branch and what blocks it, and the current cut's tool drawn along its path.

Drawn over the rendered image (like the id labels), from a plan's cut dicts with their access blocks, so
the window and headless runs show the same marks.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from .camera import OrbitCamera

REACHABLE = (40, 200, 90)
BLOCKED = (235, 50, 40)
TOOL = (255, 210, 40)


def access_caption(cut: dict) -> str:
    """'3: branch 12' for the third cut, reachable; '5: branch 4 blocked by trunk, branch 7' for a blocked one
    (the place in the order and the branch ids told apart)."""
    acc = cut["access"]
    head = f"{acc['order']}: branch {cut['branch']}"
    if acc["reachable"]:
        return head
    names = [b if isinstance(b, str) else f"branch {b}" for b in acc["blocked_by"]]
    return f"{head} blocked by {', '.join(names)}" if names else f"{head} blocked: no clear direction"


def tool_outline(cut: dict, tool: dict) -> tuple[np.ndarray, np.ndarray]:
    """(start, tip) (3,) metres of the tool's axis for ``cut``: cut_point - S approach to cut_point - R approach."""
    p, d = np.asarray(cut["cut_point_m"], float), np.asarray(cut["approach"], float)
    return p - float(tool["standoff_m"]) * d, p - float(tool["radius_m"]) * d


def draw_access(image: np.ndarray, camera: OrbitCamera, cuts: Sequence[dict], tool: dict | None,
                current: int | None = None) -> np.ndarray:
    """A copy of ``image`` (h, w, 3) uint8 with the marks of ``cuts`` (plan cut dicts with "access") and,
    for the cut of branch ``current`` (None: the first in order), the tool as a capsule along its path."""
    from .labels import text_canvas

    h, w = image.shape[:2]
    picture, draw, font = text_canvas(image, h // 50)
    checked = [c for c in cuts if "access" in c]
    if current is None and checked:
        current = int(checked[0]["branch"])
    r = max(4, h // 110)
    for cut in checked:
        (x, y), = camera.project(np.asarray(cut["cut_point_m"], float), w, h)
        colour = REACHABLE if cut["access"]["reachable"] else BLOCKED
        draw.ellipse((x - r, y - r, x + r, y + r), fill=(*colour, 255), outline=(0, 0, 0, 255))
        text = access_caption(cut)
        left, top, rt, bottom = draw.textbbox((x + 2 * r, y), text, font=font, anchor="lm")
        draw.rectangle((left - 3, top - 2, rt + 3, bottom + 2), fill=(0, 0, 0, 150))
        draw.text((x + 2 * r, y), text, fill=(*colour, 255), font=font, anchor="lm")
    right = camera.view_matrix()[0, :3]
    for cut in checked:  # the current cut's tool last, over the captions
        if tool is not None and int(cut["branch"]) == current:
            start, tip = tool_outline(cut, tool)
            ends = camera.project(np.stack([start, tip, tip + float(tool["radius_m"]) * right]), w, h)
            width = max(2, int(round(2 * np.linalg.norm(ends[2] - ends[1]))))
            draw.line([tuple(ends[0]), tuple(ends[1])], fill=(*TOOL, 170), width=width)
            r = width / 2
            for x, y in ends[:2]:
                draw.ellipse((x - r, y - r, x + r, y + r), fill=(*TOOL, 170))
    return np.asarray(picture).copy()
