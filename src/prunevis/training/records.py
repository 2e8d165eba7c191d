"""Training records: one JSON file per session (trainee, tree, reference, cuts in order with times, score).

``CutLog`` follows a PruningSession's events and keeps every cut, undo and reset with its time (seconds
since the start); ``make_record`` puts it together with the score; ``write_record`` writes it atomically;
``read_record`` checks a file and names it (and the field) when it is wrong.
"""

from __future__ import annotations

import json
import math
import re
import time
from collections.abc import Callable
from dataclasses import dataclass
from datetime import datetime, timezone
from pathlib import Path
from typing import Any

from ..errors import PrunevisError
from ..model.atomic import write_text_atomic
from ..model.textio import read_json
from .score import Reference, TrainingScore

RECORD_FORMAT = "prunevis-training-record"
RECORD_VERSION = 1


class CutLog:
    """Listens to ``session.events`` and logs each change of the cut set as
    ``{"time_s", "action": "cut"|"restore"|"reset", "branches": [ids]}`` (times from ``clock``, seconds).

    "restore" is an undo (or any uncut); a redo is a "cut" again. ``order`` gives the branches cut now, in
    the order they were (last) cut.
    """

    def __init__(self, session: Any, clock: Callable[[], float] = time.monotonic) -> None:
        self.session = session
        self.clock = clock
        self.start = clock()
        self.started_at = datetime.now(timezone.utc)
        self.events: list[dict] = []
        self._cut: frozenset[int] = frozenset(session.cut)
        self._order: list[int] = sorted(self._cut)
        session.events.connect(self._on_event)

    def detach(self) -> None:
        self.session.events.disconnect(self._on_event)

    def elapsed_s(self) -> float:
        return float(self.clock() - self.start)

    def _on_event(self, event: Any) -> None:
        if event.kind not in ("cuts", "reset"):
            return
        now = frozenset(self.session.cut)
        added, removed = now - self._cut, self._cut - now
        t = round(self.elapsed_s(), 3)
        if event.kind == "reset":
            self.events.append({"time_s": t, "action": "reset", "branches": sorted(removed)})
        elif removed:
            self.events.append({"time_s": t, "action": "restore", "branches": sorted(removed)})
        if added:
            self.events.append({"time_s": t, "action": "cut", "branches": sorted(added)})
        self._order = [b for b in self._order if b in now] + sorted(added)
        self._cut = now

    @property
    def order(self) -> list[int]:
        return list(self._order)


def _now_iso(when: datetime | None = None) -> str:
    return (when or datetime.now(timezone.utc)).astimezone(timezone.utc).isoformat(timespec="seconds")


def make_record(trainee: str, tree: Any, reference: Reference, score: TrainingScore, log: CutLog | None = None,
                *, exercise: dict | None = None, duration_s: float | None = None) -> dict:
    """The JSON-ready record of one training session (see docs/training.md for every field)."""
    events = [] if log is None else list(log.events)
    cuts = [] if log is None else log.order
    if log is not None and sorted(cuts) != sorted(score.trainee):
        raise PrunevisError("the cut log does not match the scored cuts")
    if log is None:
        cuts = list(score.trainee)
    times = {}
    for e in events:
        if e["action"] == "cut":
            for b in e["branches"]:
                times[b] = e["time_s"]
    record = {
        "format": RECORD_FORMAT, "version": RECORD_VERSION, "trainee": trainee.strip(),
        "tree": {"name": tree.name, "path": None if tree.path is None else str(tree.path),
                 "branches": len(tree.branches)},
        "reference": reference.to_dict(),
        "started_at": _now_iso(None if log is None else log.started_at), "finished_at": _now_iso(),
        "duration_s": round(float(duration_s if duration_s is not None else (log.elapsed_s() if log else 0.0)), 3),
        "cuts": [{"branch": int(b), "time_s": times.get(b)} for b in cuts],
        "events": events,
        "score": score.to_dict(),
    }
    if exercise is not None:
        record["exercise"] = exercise
    check_record(record, "record")
    return record


def _slug(text: str) -> str:
    return re.sub(r"[^A-Za-z0-9_.-]+", "-", text.strip()).strip("-.") or "trainee"


def record_filename(record: dict) -> str:
    """``<trainee>_<tree>_<UTC time>.json`` with unsafe characters replaced."""
    stamp = record["finished_at"].replace(":", "").replace("-", "").replace("+0000", "Z")
    return f"{_slug(record['trainee'])}_{_slug(record['tree']['name'])}_{stamp}.json"


def write_record(record: dict, path: Path | str) -> Path:
    """Write ``record`` atomically to ``path``; a folder (an existing one, or any path not ending in .json,
    created when missing) gets a fresh file named by ``record_filename``. Returns the file written."""
    p = Path(path)
    if p.is_dir() or p.suffix.lower() != ".json":
        p = p / record_filename(record)
        k = 1
        while p.exists():
            p = p.with_name(f"{p.stem.rsplit('~', 1)[0]}~{k}.json")
            k += 1
    check_record(record, str(p))
    write_text_atomic(p, json.dumps(record, indent=2) + "\n")
    return p


@dataclass(frozen=True)
class _Field:
    key: str
    kind: tuple[type, ...]


_TOP = (_Field("trainee", (str,)), _Field("tree", (dict,)), _Field("reference", (dict,)),
        _Field("started_at", (str,)), _Field("finished_at", (str,)), _Field("duration_s", (int, float)),
        _Field("cuts", (list,)), _Field("events", (list,)), _Field("score", (dict,)))
_SCORE = (_Field("score", (int,)), _Field("agreement", (int, float)), _Field("ltr_after", (int, float)),
          _Field("band", (str,)), _Field("common", (list,)), _Field("missed", (list,)), _Field("extra", (list,)))


def _check_fields(data: dict, fields: tuple[_Field, ...], where: str, prefix: str = "") -> None:
    for f in fields:
        if f.key not in data:
            raise PrunevisError(f"{where}: training record: missing {prefix + f.key!r}")
        value = data[f.key]
        if isinstance(value, bool) or not isinstance(value, f.kind) or \
                (isinstance(value, float) and not math.isfinite(value)):
            raise PrunevisError(f"{where}: training record: {prefix + f.key!r} has a bad value {value!r}")


def check_record(data: object, where: str) -> dict:
    """``data`` itself once it is a training record of a known version; else raise PrunevisError naming ``where``."""
    if not isinstance(data, dict) or data.get("format") != RECORD_FORMAT:
        raise PrunevisError(f"{where}: not a training record (format is not {RECORD_FORMAT!r})")
    if data.get("version") != RECORD_VERSION:
        raise PrunevisError(f"{where}: training record version {data.get('version')!r} is not supported")
    _check_fields(data, _TOP, where)
    if not data["trainee"].strip():
        raise PrunevisError(f"{where}: training record: the trainee has no name")
    if not isinstance(data["tree"].get("name"), str):
        raise PrunevisError(f"{where}: training record: 'tree' has no name")
    _check_fields(data["score"], _SCORE, where, "score.")
    if not 0 <= data["score"]["score"] <= 100:
        raise PrunevisError(f"{where}: training record: score {data['score']['score']} is outside 0-100")
    for k, cut in enumerate(data["cuts"]):
        if not isinstance(cut, dict) or isinstance(cut.get("branch"), bool) or not isinstance(cut.get("branch"), int):
            raise PrunevisError(f"{where}: training record: cuts[{k}] has no branch id")
    return data


def read_record(path: Path | str) -> dict:
    """Read and check one record file."""
    p = Path(path)
    return check_record(read_json(p), str(p))
