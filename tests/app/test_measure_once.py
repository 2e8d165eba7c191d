"""Opening a tree in the window measures it once: the loader, the manual and automatic sessions and the
panels share the measures kept for that Tree."""

from __future__ import annotations

import prunevis.pruning.measure as measure

from .conftest import open_and_wait


def test_opening_a_tree_measures_it_once(qtbot, make_window, treeviz_small, monkeypatch) -> None:  # noqa: ANN001
    window = make_window()
    calls = []
    real = measure.measure_batch

    def counting(batch):  # noqa: ANN001, ANN202
        calls.append(len(batch.ground_z))
        return real(batch)

    monkeypatch.setattr(measure, "measure_batch", counting)
    tree = open_and_wait(qtbot, window, treeviz_small)
    assert calls == [1]
    assert window.manual.session.measures is window.auto.session.measures is measure.measure_tree(tree)
    assert calls == [1]
