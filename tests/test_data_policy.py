"""The tests' data policy: the fixture inside the repository stays small and licensed; missing real data is a
skip on a clone alone and a failure under CI."""

from __future__ import annotations

import pytest

from tests.conftest import REAL, TREEVIZ_SMALL, real_path


def test_the_treeviz_fixture_is_small_and_carries_its_licence():
    files = [p for p in TREEVIZ_SMALL.rglob("*") if p.is_file()]
    assert sum(p.stat().st_size for p in files) < 2_000_000
    licence = (TREEVIZ_SMALL / "LICENSE-TreeViz").read_text()
    assert licence.startswith("MIT License") and "Copyright (c) 2017 Fangda Li" in licence
    assert not any(p.suffix == ".pcd" for p in files), "the point slices stay in shared/real"


def test_missing_real_data_skips_on_a_clone_and_fails_under_ci(monkeypatch):
    monkeypatch.delenv("CI", raising=False)
    with pytest.raises(pytest.skip.Exception, match="not present"):
        real_path("no-such-data-set")
    monkeypatch.setenv("CI", "true")
    with pytest.raises(pytest.fail.Exception, match="CI must have it"):
        real_path("no-such-data-set")
    if REAL.is_dir():
        assert real_path() == REAL
