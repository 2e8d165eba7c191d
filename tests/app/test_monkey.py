"""The window under stress: a few hundred random but legal user actions on a real tree.

No exception may reach Qt (pytest-qt fails the test on one), and after every action the LTR the window shows
equals the engine's recomputation from the session's cut set.
"""

from __future__ import annotations

import random
import re

from PySide6.QtCore import QPoint, Qt

from prunevis.pruning.measure import ltr, measure_tree

from .conftest import click_view, open_and_wait

ACTIONS = 300
SEED = 2026


def _shown_ltr(window) -> float:  # noqa: ANN001
    panel = window.manual_panel if window.active is window.manual else window.auto_panel
    match = re.match(r"LTR (\d+\.\d+) - ", panel.severity.ltr_label.text())
    assert match, f"LTR label reads {panel.severity.ltr_label.text()!r}"
    return float(match.group(1))


def test_three_hundred_random_actions(qtbot, make_window, dialogs, treeviz_small, tmp_path) -> None:  # noqa: ANN001
    window = make_window()
    tree = open_and_wait(qtbot, window, treeviz_small)
    measures = measure_tree(tree)
    broken = tmp_path / "broken"
    broken.mkdir()
    (broken / "tree.json").write_text("{ half a manifest")
    rng = random.Random(SEED)
    view = window.view
    acts = window.action
    auto = window.auto_panel
    done: list[str] = []
    most_cut = 0

    def click() -> None:
        w, h = view.width(), view.height()
        click_view(qtbot, window, QPoint(rng.randrange(w), rng.randrange(h)), ctrl=rng.random() < 0.4)

    def drag() -> None:
        start = QPoint(rng.randrange(view.width()), rng.randrange(view.height()))
        qtbot.mousePress(view, Qt.MouseButton.LeftButton, pos=start)
        qtbot.mouseMove(view, start + QPoint(rng.randint(-60, 60), rng.randint(-40, 40)))
        qtbot.mouseRelease(view, Qt.MouseButton.LeftButton, pos=start)

    def toggle_criterion() -> None:
        rng.choice([auto.diameter.check, auto.angle.check, auto.ratio.check, auto.ltr_check, auto.and_check]).toggle()

    def target() -> None:
        auto.target.setValue(rng.uniform(0.3, 3.0))

    def apply() -> None:
        if window.active is window.auto:
            auto.apply_button.click()

    def broken_dir() -> None:
        with qtbot.waitSignal(window.loadFailed, timeout=20_000):
            window.open_tree(broken)

    moves = [
        (click, 30), (drag, 4), (acts["cut_current"].trigger, 8), (acts["cut_selected"].trigger, 6),
        (acts["undo"].trigger, 8), (acts["redo"].trigger, 5), (acts["reset"].trigger, 2),
        (acts["analyze"].toggle, 3), (acts["highlight_rank"].toggle, 3), (acts["show_ids"].toggle, 2),
        (acts["manual_mode"].trigger, 3), (acts["auto_mode"].trigger, 3), (toggle_criterion, 6), (target, 3),
        (apply, 8), (acts["reset_view"].trigger, 1), (broken_dir, 1),
    ]
    functions, weights = zip(*moves)
    for step in range(ACTIONS):
        move = rng.choices(functions, weights)[0]
        move()
        done.append(getattr(move, "__name__", "?"))
        qtbot.wait(1)
        session = window.active.session
        assert window.tree is tree, f"step {step}: the tree changed"
        expected = ltr(measures, session.cut)
        assert abs(_shown_ltr(window) - expected) < 0.006, f"step {step} after {done[-5:]}: shown LTR is stale"
        assert session.current is None or session.current in session.selected
        most_cut = max(most_cut, len(session.cut))
    assert {c[0] for c in dialogs.calls} <= {"critical"}
    assert len(dialogs.calls) == done.count("broken_dir")
    assert done.count("click") > 50
    assert most_cut >= 2, "the random actions never cut two branches: the monkey did not reach the engine"
