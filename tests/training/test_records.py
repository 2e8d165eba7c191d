"""Training records (cut log with times, JSON round trip, checks), class summary (CSV, plot) and exercises."""

from __future__ import annotations

import csv
import io
import json

import pytest

from prunevis.errors import PrunevisError, PrunevisWarning
from prunevis.model import write_tree_dir
from prunevis.pruning.session import PruningSession
from prunevis.training.exercise import Exercise, ExerciseItem, read_exercise, write_exercise
from prunevis.training.records import CutLog, make_record, read_record, write_record
from prunevis.training.score import ReferenceSpec, reference_cuts, score_cuts
from prunevis.training.summary import (
    ROW_COLUMNS,
    find_records,
    plot_summary,
    record_row,
    rows_to_csv,
    summarize,
    summary_figure,
)
from tests.training.test_score import area_tree


class Clock:
    def __init__(self) -> None:
        self.t = 100.0

    def __call__(self) -> float:
        return self.t


def played(trainee: str = "Ana", steps=((0,),), tree=None):  # noqa: ANN001, ANN201
    """A record of ``trainee`` cutting ``steps`` (one cut operation each, 2 s apart) on the area tree."""
    tree = tree or area_tree()
    session = PruningSession(tree)
    clock = Clock()
    log = CutLog(session, clock)
    for ids in steps:
        clock.t += 2.0
        session.cut_branches(ids)
    ref = reference_cuts(tree, ReferenceSpec("ltr"), measures=session.measures)
    score = score_cuts(session.measures, log.order, ref)
    return make_record(trainee, tree, ref, score, log), log, session, clock


def test_cut_log_keeps_order_times_undo_redo_and_reset():
    tree = area_tree()
    session = PruningSession(tree)
    clock = Clock()
    log = CutLog(session, clock)
    clock.t += 1.5
    session.set_selection([4, 2])
    session.cut_selected()
    clock.t += 1.0
    session.cut_branches([0])
    clock.t += 1.0
    session.undo()
    clock.t += 1.0
    session.redo()
    clock.t += 1.0
    session.undo()
    session.undo()
    clock.t += 0.5
    session.cut_branches([3])
    session.cut_branches([1])
    assert log.order == [3, 1]
    assert [(e["time_s"], e["action"], e["branches"]) for e in log.events] == [
        (1.5, "cut", [2, 4]), (2.5, "cut", [0]), (3.5, "restore", [0]), (4.5, "cut", [0]),
        (5.5, "restore", [0]), (5.5, "restore", [2, 4]), (6.0, "cut", [3]), (6.0, "cut", [1])]
    session.reset()
    assert log.events[-1] == {"time_s": 6.0, "action": "reset", "branches": [1, 3]} and log.order == []
    log.detach()
    session.cut_branches([0])
    assert log.order == []


def test_record_round_trip(tmp_path):
    record, log, session, _ = played(steps=((4,), (0,)))
    assert record["trainee"] == "Ana" and record["tree"]["name"] == "areas" and record["tree"]["branches"] == 5
    assert record["cuts"] == [{"branch": 4, "time_s": 2.0}, {"branch": 0, "time_s": 4.0}]
    assert record["reference"]["kind"] == "ltr" and record["reference"]["cuts"] == [0]
    assert record["score"]["score"] == 91 and record["score"]["extra"] == [4]
    assert record["duration_s"] == 4.0
    path = write_record(record, tmp_path)
    assert path.parent == tmp_path and path.name.startswith("Ana_areas_") and path.suffix == ".json"
    again = write_record(record, tmp_path)
    assert again != path and again.exists()  # never overwrites an earlier session
    assert read_record(path) == record
    assert not [p for p in tmp_path.iterdir() if p.name.startswith(".prunevis-tmp")]


@pytest.mark.parametrize(("change", "message"), [
    (lambda r: r.pop("trainee"), "missing 'trainee'"),
    (lambda r: r.update(trainee="  "), "no name"),
    (lambda r: r["score"].update(score=130), "outside 0-100"),
    (lambda r: r["score"].update(agreement="high"), "'score.agreement' has a bad value"),
    (lambda r: r.update(version=7), "version 7"),
    (lambda r: r["cuts"].append({"time_s": 1.0}), r"cuts\[2\] has no branch"),
])
def test_bad_records_name_the_file(tmp_path, change, message):
    record, *_ = played(steps=((4,), (0,)))
    change(record)
    path = tmp_path / "r.json"
    path.write_text(json.dumps(record))
    with pytest.raises(PrunevisError, match=rf"r\.json: .*{message}"):
        read_record(path)


def test_invalid_json_names_file_and_line(tmp_path):
    path = tmp_path / "broken.json"
    path.write_text('{\n  "format": "prunevis-training-record",\n  "trainee": oops\n}')
    with pytest.raises(PrunevisError, match=r"broken\.json:3: invalid JSON"):
        read_record(path)


def test_class_summary_rows_csv_and_plot(tmp_path):
    records = [played("Ana", ((0,),))[0], played("Ben", ((1,),))[0], played("Ana", ((4, 0),))[0],
               played("Ben", ((),))[0]]
    (tmp_path / "week1").mkdir()
    paths = [write_record(r, tmp_path / ("week1" if k % 2 else "")) for k, r in enumerate(records)]
    (tmp_path / "exercise.json").write_text(json.dumps({"format": "prunevis-exercise"}))
    with pytest.warns(PrunevisWarning, match="exercise.json: not a training record"):
        found = find_records(tmp_path)
    assert sorted(p for p, _ in found) == sorted(paths)
    by = {s.trainee: s for s in summarize([r for _, r in found])}
    assert by["Ana"].sessions == 2 and by["Ana"].mean_score == pytest.approx((100 + 91) / 2)
    assert by["Ana"].best_score == 100 and by["Ana"].well_pruned == 2
    assert by["Ben"].mean_score == pytest.approx((40 + 20) / 2) and by["Ben"].well_pruned == 0
    rows = [record_row(r, p) for p, r in found]
    table = list(csv.DictReader(io.StringIO(rows_to_csv(rows))))
    assert tuple(table[0]) == ROW_COLUMNS and len(table) == 4
    assert sorted(int(t["score"]) for t in table) == [20, 40, 91, 100]
    out = plot_summary([r for _, r in found], tmp_path / "class.png")
    assert out.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n" and out.stat().st_size > 5000
    with pytest.raises(PrunevisError, match="no training records"):
        plot_summary([], tmp_path / "none.png")


@pytest.mark.parametrize("per_trainee", [1, 2, 7])
def test_the_session_axis_shows_whole_sessions_only(per_trainee):
    """Session numbers are counts: no 0.96 ... 1.04 ticks when each trainee has one session, and every
    session from the first to the last has room on the axis."""
    records = [played(name, ((0,),))[0] for name in ("Ana", "Ben") for _ in range(per_trainee)]
    fig = summary_figure(records)
    fig.canvas.draw()
    axis = fig.axes[0]
    lo, hi = axis.get_xlim()
    ticks = [t for t in axis.get_xticks() if lo <= t <= hi]
    assert ticks and all(float(t).is_integer() for t in ticks), ticks
    assert lo < 1 and hi > per_trainee
    labels = [t.get_text() for t in axis.get_xticklabels() if t.get_text()]
    assert labels and all(label.lstrip("−-").isdigit() for label in labels), labels


def test_a_damaged_record_in_a_class_folder_is_an_error(tmp_path):
    write_record(played()[0], tmp_path)
    (tmp_path / "half.json").write_text('{"format": "prunevis-training-record", "trainee": "x"')
    with pytest.raises(PrunevisError, match=r"half\.json:1: invalid JSON"):
        find_records(tmp_path)
    with pytest.raises(PrunevisError, match="not a folder"):
        find_records(tmp_path / "nowhere")


def test_exercise_round_trip_relative_paths(tmp_path):
    folder = tmp_path / "ex"
    a = write_tree_dir(area_tree(name="a"), folder / "trees" / "a")
    b = write_tree_dir(area_tree(name="b"), tmp_path / "elsewhere" / "b")
    from prunevis.pruning.plan import make_plan, write_plan

    plan = write_plan(make_plan(area_tree(name="b"), [1]), folder / "plans" / "b.json")
    ex = Exercise("Week 1", (ExerciseItem(a.resolve(), ReferenceSpec("ltr", 1.1), "first"),
                             ExerciseItem(b.resolve(), ReferenceSpec("plan", plan_path=str(plan.resolve())))))
    path = write_exercise(ex, folder)
    data = json.loads(path.read_text())
    assert path == folder / "exercise.json"
    assert data["trees"][0] == {"tree": "trees/a", "reference": {"kind": "ltr", "target": 1.1}, "note": "first"}
    assert data["trees"][1]["tree"] == str(b.resolve()) and data["trees"][1]["reference"]["plan"] == "plans/b.json"
    back = read_exercise(folder)
    assert back.title == "Week 1" and len(back) == 2 and back.items[0].tree == folder / "trees" / "a"
    assert back.items[0].reference == ReferenceSpec("ltr", 1.1) and back.items[0].note == "first"
    assert back.items[1].reference.kind == "plan" and back.items[1].reference.plan_path.endswith("plans/b.json")


@pytest.mark.parametrize(("doc", "message"), [
    ({"format": "other"}, "not an exercise"),
    ({"format": "prunevis-exercise", "version": 1, "trees": []}, "non-empty list"),
    ({"format": "prunevis-exercise", "version": 1, "trees": [{"tree": "missing"}]}, r"trees\[0\]: tree .* not exist"),
    ({"format": "prunevis-exercise", "version": 1, "trees": [{"tree": "t", "reference": {"kind": "guess"}}]},
     r"trees\[0\]: reference must be"),
    ({"format": "prunevis-exercise", "version": 1, "trees": [{"tree": "t", "reference": {"kind": "plan"}}]},
     r"trees\[0\]: a plan reference needs"),
    ({"format": "prunevis-exercise", "version": 1, "trees": [{"tree": "t", "colour": 1}]}, "unknown key"),
    ({"format": "prunevis-exercise", "version": 1, "target_ltr": 0, "trees": [{"tree": "t"}]}, "positive"),
])
def test_bad_exercises(tmp_path, doc, message):
    write_tree_dir(area_tree(), tmp_path / "t")
    (tmp_path / "exercise.json").write_text(json.dumps(doc))
    with pytest.raises(PrunevisError, match=rf"exercise\.json.*{message}"):
        read_exercise(tmp_path)


def test_checked_session_reads_like_the_session_and_changes_nothing():
    from prunevis.training.review import CheckedSession

    record, log, session, _ = played(steps=((4,), (0,)))
    session.set_selection([1])
    ref = reference_cuts(session.tree, ReferenceSpec("ltr"), measures=session.measures)
    checked = CheckedSession(session, score_cuts(session.measures, log.order, ref))
    seen = []
    checked.events.connect(seen.append)
    assert checked.cut == {0, 4} and checked.selected == () and checked.current is None
    assert checked.ltr() == pytest.approx(session.ltr()) and checked.band() == session.band()
    assert not checked.can_undo and not checked.can_redo and checked.result.score == 91
    checked.select(1)
    checked.toggle(2)
    checked.set_selection([2, 3])
    assert checked.cut_selected() == frozenset() and checked.cut_branches([1]) == frozenset()
    assert checked.undo() == frozenset() and checked.redo() == frozenset()
    checked.reset()
    assert checked.cut == {0, 4} and checked.selected == () and seen == []
    assert session.cut == {0, 4} and session.selected == (1,)  # the scored session is untouched too
