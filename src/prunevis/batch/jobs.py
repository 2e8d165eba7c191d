"""What a batch is made of: one Job per input tree, from paths or a batch file listing them."""

from __future__ import annotations

import json
import re
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from ..errors import PrunevisError, TreeFormatError
from ..model.textio import read_text

STAGES = ("reconstruct", "evaluate", "prune")


@dataclass(frozen=True)
class Job:
    """One tree: ``input`` is a tree directory, a capture directory or a tree directory holding ``capture/``.

    ``options`` are per-tree overrides: ``target`` (LTR), ``algorithm`` ("ltr"|"mld"), ``seed``, ``truth``
    (a path to the true tree when it is not the input itself).
    """

    tree_id: str
    input: str
    stages: tuple[str, ...]
    options: dict[str, Any] = field(default_factory=dict)


def parse_stages(text: str) -> tuple[str, ...]:
    stages = tuple(s.strip() for s in text.split(",") if s.strip())
    unknown = [s for s in stages if s not in STAGES]
    if not stages or unknown:
        raise PrunevisError(f"--do takes a comma-separated list of {', '.join(STAGES)}; got {text!r}")
    return tuple(s for s in STAGES if s in stages)


def _safe_id(text: str) -> str:
    return re.sub(r"[^A-Za-z0-9_.-]+", "_", text).strip("._") or "tree"


def _unique(ids: list[str]) -> list[str]:
    seen: dict[str, int] = {}
    out = []
    for i in ids:
        n = seen.get(i, 0)
        seen[i] = n + 1
        out.append(i if n == 0 else f"{i}-{n + 1}")
    return out


def jobs_from_file(path: Path, stages: tuple[str, ...]) -> list[Job]:
    """A batch file (JSON): ``{"trees": [{"input": "...", "id": "...", "target": 1.2, ...}, ...]}``.

    Relative inputs are taken relative to the file's folder.
    """
    try:
        data = json.loads(read_text(path))
    except json.JSONDecodeError as exc:
        raise TreeFormatError(path, f"invalid JSON: {exc.msg}", exc.lineno) from None
    trees = data.get("trees") if isinstance(data, dict) else None
    if not isinstance(trees, list) or not trees:
        raise TreeFormatError(path, "a batch file needs a non-empty list 'trees'")
    entries = []
    for i, entry in enumerate(trees):
        if isinstance(entry, str):
            entry = {"input": entry}
        if not isinstance(entry, dict) or not isinstance(entry.get("input"), str):
            raise TreeFormatError(path, f"trees[{i}] needs an 'input' path")
        options = {k: v for k, v in entry.items() if k not in ("input", "id", "do")}
        for key in ("target",):
            if key in options and not (isinstance(options[key], (int, float)) and options[key] > 0):
                raise TreeFormatError(path, f"trees[{i}].{key} must be a positive number")
        if "algorithm" in options and options["algorithm"] not in ("ltr", "mld"):
            raise TreeFormatError(path, f"trees[{i}].algorithm must be 'ltr' or 'mld'")
        src = Path(entry["input"])
        src = src if src.is_absolute() else path.parent / src
        job_stages = parse_stages(entry["do"]) if isinstance(entry.get("do"), str) else stages
        entries.append((str(entry.get("id") or src.name), str(src), job_stages, options))
    ids = _unique([_safe_id(e[0]) for e in entries])
    return [Job(i, src, st, opt) for i, (_, src, st, opt) in zip(ids, entries)]


def jobs_from_inputs(inputs: list[str], stages: tuple[str, ...]) -> list[Job]:
    """Jobs from command-line inputs: directories, or ``.json`` batch files."""
    jobs: list[Job] = []
    for item in inputs:
        path = Path(item)
        if path.is_file() and path.suffix.lower() == ".json":
            jobs.extend(jobs_from_file(path, stages))
        elif path.is_dir():
            jobs.append(Job(_safe_id(path.name), str(path), stages))
        else:
            raise PrunevisError(f"{path}: not a tree directory, capture directory or batch file")
    if not jobs:
        raise PrunevisError("no inputs given")
    ids = _unique([j.tree_id for j in jobs])
    return [Job(i, j.input, j.stages, j.options) for i, j in zip(ids, jobs)]
