"""Tool access for pruning plans: joins the plan's cut geometry (``pruning``) and the distance engine
(``geometry``). Used by ``prunevis prune/render/batch --access`` and the window."""

from __future__ import annotations

from collections.abc import Iterable, Sequence

import numpy as np

from .errors import PrunevisError
from .geometry.access import AccessTable, CutAccess, Tool
from .geometry.obstacles import TreeObstacles
from .model import Tree
from .pruning.measure import TreeMeasures, measure_tree
from .pruning.plan import Plan, cut_geometry, make_plan
from .pruning.settings import Settings


def settings_tool(settings: Settings, radius_m: float | None = None, standoff_m: float | None = None) -> Tool:
    """The tool of ``settings``, with ``radius_m`` / ``standoff_m`` (metres) overriding it where given."""
    radius = settings.tool_radius_m if radius_m is None else float(radius_m)
    standoff = settings.tool_standoff_m if standoff_m is None else float(standoff_m)
    if not (np.isfinite(radius) and radius > 0):
        raise PrunevisError(f"tool radius must be > 0 cm, got {radius * 100:g}")
    if not (np.isfinite(standoff) and standoff > radius):
        raise PrunevisError(f"tool standoff ({standoff * 100:g} cm) must exceed the tool radius ({radius * 100:g} cm)")
    return Tool(radius, standoff)


def tree_frusta(tree: Tree) -> tuple[np.ndarray, ...] | None:
    """The frusta (p0, r0, p1, r1, piece) of the tree directory's ``obstacles/obstacles.json`` (citrus route),
    or None where it has none."""
    if tree.path is None or not (tree.path / "obstacles" / "obstacles.json").is_file():
        return None
    from .stereo.obstacle_io import read_obstacles

    model = read_obstacles(tree.path / "obstacles" / "obstacles.json")
    if model.frame != "tree":
        raise PrunevisError(f"{tree.path / 'obstacles' / 'obstacles.json'}: frame {model.frame!r}, expected 'tree'")
    return model.p0, model.r0, model.p1, model.r1, model.piece


def access_table(tree: Tree, branch_ids: Sequence[int], tool: Tool, *, measures: TreeMeasures | None = None,
                 cut_distance_m: float | None = None, obstacles: TreeObstacles | None = None,
                 n_directions: int = 256) -> AccessTable:
    """Distance bounds for cutting ``branch_ids`` of ``tree`` (cut points as the plan places them)."""
    measures = measures or measure_tree(tree)
    arr = measures.arrays
    points, _, approach = cut_geometry(arr, arr.index_of(list(branch_ids)), cut_distance_m)
    obstacles = obstacles or TreeObstacles(tree, tree_frusta(tree))
    return AccessTable(obstacles, branch_ids, points, approach, tool, tree.ground_z, n_directions)


def settled_access_table(tree: Tree, branch_ids: Sequence[int], tool: Tool, **kwargs) -> AccessTable:
    """``access_table`` (same arguments) with the bounds the cutting order of all ``branch_ids`` needs
    already worked out: for a caller whose later queries must be quick (the window's main thread)."""
    table = access_table(tree, branch_ids, tool, **kwargs)
    table.cutting_order(list(branch_ids))
    return table


def access_by_branch(found: Iterable[CutAccess]) -> dict[int, dict]:
    """{branch id: the access block and checked approach} as ``make_plan(access=...)`` takes it."""
    return {c.branch: {**c.to_dict(), "approach": [float(x) for x in c.direction]} for c in found}


def plan_with_access(tree: Tree, cut_ids: Sequence[int], tool: Tool, *, measures: TreeMeasures | None = None,
                     table: AccessTable | None = None, base_cut_ids: Iterable[int] = (), rule: dict | None = None,
                     settings: Settings | None = None, cut_distance_m: float | None = None) -> Plan:
    """``make_plan`` with every cut checked for access and the cuts in the order that reaches most of them
    (``table``: one already covering ``cut_ids``; the other arguments as make_plan's)."""
    measures = measures or measure_tree(tree)
    settings = settings or Settings()
    distance = settings.cut_distance_m if cut_distance_m is None else cut_distance_m
    base = [int(b) for b in base_cut_ids]
    if table is None:
        table = access_table(tree, cut_ids, tool, measures=measures, cut_distance_m=distance)
    found = table.cutting_order(list(dict.fromkeys(int(b) for b in cut_ids)), base)
    return make_plan(tree, cut_ids, measures=measures, base_cut_ids=base, tool=tool.to_dict(),
                     access=access_by_branch(found), rule=rule, settings=settings, cut_distance_m=distance)
