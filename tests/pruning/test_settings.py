from __future__ import annotations

import json

import pytest

from prunevis.errors import PrunevisError
from prunevis.pruning.settings import MldCoefficients, Settings, load_settings, save_settings
from prunevis.pruning.severity import NOT_PRUNED_ENOUGH, SEVERELY_PRUNED, WELL_PRUNED, classify


def test_round_trip(tmp_path):
    s = Settings(target_ltr=1.5, well_low_factor=0.5, mld=MldCoefficients(-0.87, 0.553, 4.29), cut_distance_m=0.02)
    path = save_settings(s, tmp_path / "sub" / "settings.json")
    assert load_settings(path) == s
    assert not [p for p in path.parent.iterdir() if p.name != "settings.json"]  # no temporary left over


def test_default_file_absent_gives_defaults(tmp_path, monkeypatch):
    monkeypatch.setattr("platformdirs.user_config_dir", lambda *a, **k: str(tmp_path / "cfg"))
    assert load_settings() == Settings()
    save_settings(Settings(target_ltr=2.0))
    assert (tmp_path / "cfg" / "settings.json").exists()
    assert load_settings().target_ltr == 2.0


@pytest.mark.parametrize("content, message", [
    ("{", "invalid JSON"),
    ('{"target_ltr": -1}', "must be > 0"),
    ('{"target_ltr": "x"}', "finite number"),
    ('{"well_low_factor": 1.2}', "below well_high_factor"),
    ('{"colour": 1}', "unknown key"),
    ('{"mld": {"a": 1, "d": 2}}', "keys a, b, c"),
    ('{"version": 9}', "unsupported version"),
    ("[]", "JSON object"),
])
def test_bad_files_name_the_file(tmp_path, content, message):
    path = tmp_path / "bad.json"
    path.write_text(content)
    with pytest.raises(PrunevisError, match=message) as info:
        load_settings(path)
    assert str(path) in str(info.value)


def test_missing_explicit_file(tmp_path):
    with pytest.raises(PrunevisError, match="does not exist"):
        load_settings(tmp_path / "nope.json")


def test_partial_file_takes_defaults(tmp_path):
    path = tmp_path / "s.json"
    path.write_text(json.dumps({"mld": {"a": -0.87}}))
    s = load_settings(path)
    assert s.mld == MldCoefficients(-0.87, 0.553, 4.29) and s.target_ltr == 1.25


def test_bands_default_bounds():
    assert classify(0.74, 1.25).name == SEVERELY_PRUNED
    assert classify(0.75, 1.25).name == WELL_PRUNED
    assert classify(1.25, 1.25).name == WELL_PRUNED
    assert classify(1.2501, 1.25).name == NOT_PRUNED_ENOUGH
    band = Settings().band(2.0)
    assert band.color_hex.startswith("#") and band.name == NOT_PRUNED_ENOUGH
    assert [b.name for b in Settings().bands()] == [SEVERELY_PRUNED, WELL_PRUNED, NOT_PRUNED_ENOUGH]
