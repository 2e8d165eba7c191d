"""Exercises: a folder with ``exercise.json`` listing trees, each with its reference, played in order.

::

    {"format": "prunevis-exercise", "version": 1, "title": "Week 1: tall spindle",
     "target_ltr": 1.25,
     "trees": [{"tree": "trees/a", "reference": "ltr"},
               {"tree": "trees/b", "reference": {"kind": "mld", "target": 1.1}, "note": "mind the MLD"},
               {"tree": "/data/tree4", "reference": {"kind": "plan", "plan": "plans/tree4.json"}}]}

Relative paths are taken from the folder holding ``exercise.json``. ``target_ltr`` (optional) is the
default target of the LTR and MLD references; a reference as a string is "ltr", "mld" or a plan path.
"""

from __future__ import annotations

import json
import math
from dataclasses import dataclass
from pathlib import Path

from ..errors import PrunevisError
from ..model.atomic import write_text_atomic
from ..model.textio import read_json
from .score import ReferenceSpec

EXERCISE_FORMAT = "prunevis-exercise"
EXERCISE_VERSION = 1
EXERCISE_FILE = "exercise.json"


@dataclass(frozen=True)
class ExerciseItem:
    """One tree of an exercise: ``tree`` (a path load_tree reads), its reference, an optional note."""

    tree: Path
    reference: ReferenceSpec
    note: str = ""

    @property
    def name(self) -> str:
        return self.tree.name


@dataclass(frozen=True)
class Exercise:
    """Trees to prune in order; ``path`` is the exercise.json file (None when made in memory)."""

    title: str
    items: tuple[ExerciseItem, ...]
    path: Path | None = None

    def __len__(self) -> int:
        return len(self.items)

    def to_dict(self) -> dict:
        base = None if self.path is None else self.path.parent
        trees = []
        for item in self.items:
            tree = str(item.tree)
            if base is not None and item.tree.is_relative_to(base):
                tree = item.tree.relative_to(base).as_posix()
            ref = item.reference.to_dict()
            if "plan" in ref and base is not None and Path(ref["plan"]).is_relative_to(base):
                ref["plan"] = Path(ref["plan"]).relative_to(base).as_posix()
            entry = {"tree": tree, "reference": ref}
            if item.note:
                entry["note"] = item.note
            trees.append(entry)
        return {"format": EXERCISE_FORMAT, "version": EXERCISE_VERSION, "title": self.title, "trees": trees}


def exercise_file(path: Path | str) -> Path:
    """``path`` itself when it is a file, else ``path/exercise.json``."""
    p = Path(path)
    return p / EXERCISE_FILE if p.is_dir() else p


def _reference(where: str, value: object, target: float | None, base: Path) -> ReferenceSpec:
    if isinstance(value, str):
        return ReferenceSpec.parse(value, target, base)
    if not isinstance(value, dict) or value.get("kind") not in ("ltr", "mld", "plan"):
        raise PrunevisError(f"{where}: reference must be 'ltr', 'mld', a plan path or "
                            "{'kind': 'ltr'|'mld'|'plan', ...}")
    unknown = sorted(set(value) - {"kind", "target", "plan"})
    if unknown:
        raise PrunevisError(f"{where}: reference has unknown key(s) {', '.join(map(repr, unknown))}")
    t = value.get("target", target)
    if t is not None and (isinstance(t, bool) or not isinstance(t, (int, float)) or not math.isfinite(t) or t <= 0):
        raise PrunevisError(f"{where}: reference target must be a positive number, got {t!r}")
    plan = value.get("plan")
    if value["kind"] == "plan":
        if not isinstance(plan, str) or not plan:
            raise PrunevisError(f"{where}: a plan reference needs 'plan': the plan file's path")
        p = Path(plan)
        plan = str(p if p.is_absolute() else base / p)
        if not Path(plan).is_file():
            raise PrunevisError(f"{where}: plan file {plan} does not exist")
    return ReferenceSpec(value["kind"], None if t is None else float(t), plan if value["kind"] == "plan" else None)


def exercise_from_dict(data: object, path: Path) -> Exercise:
    """Check a parsed exercise document; errors name the file and the entry (``trees[2]``)."""
    if not isinstance(data, dict) or data.get("format") != EXERCISE_FORMAT:
        raise PrunevisError(f"{path}: not an exercise (format is not {EXERCISE_FORMAT!r})")
    if data.get("version") != EXERCISE_VERSION:
        raise PrunevisError(f"{path}: exercise version {data.get('version')!r} is not supported")
    unknown = sorted(set(data) - {"format", "version", "title", "target_ltr", "trees"})
    if unknown:
        raise PrunevisError(f"{path}: exercise: unknown key(s) {', '.join(map(repr, unknown))}")
    target = data.get("target_ltr")
    if target is not None and (isinstance(target, bool) or not isinstance(target, (int, float))
                               or not math.isfinite(target) or target <= 0):
        raise PrunevisError(f"{path}: exercise: 'target_ltr' must be a positive number, got {target!r}")
    trees = data.get("trees")
    if not isinstance(trees, list) or not trees:
        raise PrunevisError(f"{path}: exercise: 'trees' must be a non-empty list")
    base = path.parent
    items = []
    for k, entry in enumerate(trees):
        where = f"{path}: trees[{k}]"
        if not isinstance(entry, dict) or not isinstance(entry.get("tree"), str) or not entry["tree"]:
            raise PrunevisError(f"{where}: each entry needs 'tree': a tree directory or file")
        extra = sorted(set(entry) - {"tree", "reference", "note"})
        if extra:
            raise PrunevisError(f"{where}: unknown key(s) {', '.join(map(repr, extra))}")
        tree = Path(entry["tree"])
        tree = tree if tree.is_absolute() else base / tree
        if not tree.exists():
            raise PrunevisError(f"{where}: tree {tree} does not exist")
        note = entry.get("note", "")
        if not isinstance(note, str):
            raise PrunevisError(f"{where}: 'note' must be text")
        items.append(ExerciseItem(tree, _reference(where, entry.get("reference", "ltr"), target, base), note))
    title = data.get("title") or path.parent.name
    if not isinstance(title, str):
        raise PrunevisError(f"{path}: exercise: 'title' must be text")
    return Exercise(title, tuple(items), path)


def read_exercise(path: Path | str) -> Exercise:
    """Read ``exercise.json`` (or the one inside the folder ``path``)."""
    p = exercise_file(path)
    data = read_json(p)
    return exercise_from_dict(data, p)


def write_exercise(exercise: Exercise, path: Path | str) -> Path:
    """Write ``exercise`` atomically to ``path`` (a folder gets ``exercise.json``); paths inside the folder are
    written relative to it. The file is read back first in memory, so a written exercise always reads."""
    p = Path(path)
    p = p / EXERCISE_FILE if p.is_dir() or not p.suffix else p
    placed = Exercise(exercise.title, exercise.items, p.resolve())
    data = placed.to_dict()
    exercise_from_dict(data, p.resolve())
    write_text_atomic(p, json.dumps(data, indent=2) + "\n")
    return p
