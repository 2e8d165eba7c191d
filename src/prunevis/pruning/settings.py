"""Pruning settings shared by the CLI and the window: target LTR, severity bands, MLD coefficients.

One JSON file, ``settings.json`` in the user's config folder (``platformdirs.user_config_dir("prunevis")``),
or the file given with ``--settings FILE``. Read files are validated (a bad file raises PrunevisError naming
it); writes are atomic. A missing default file means the defaults; a missing explicit file is an error.
"""

from __future__ import annotations

import json
import math
from dataclasses import asdict, dataclass, field, replace
from pathlib import Path

from ..errors import PrunevisError
from ..model.atomic import write_text_atomic
from ..model.textio import read_json
from . import severity

SETTINGS_VERSION = 2  # 2 adds tool_radius_m and tool_standoff_m; version 1 files still load
# MD = a + b TC + c LTR (paper equation 3): TC in cm, MD in mm. The original tool used a = -0.87.
PAPER_MLD = (0.87, 0.553, 4.29)
ORIGINAL_TOOL_MLD = (-0.87, 0.553, 4.29)


@dataclass(frozen=True)
class MldCoefficients:
    """MD [mm] = a + b TC [cm] + c LTR (paper equation 3)."""

    a: float = PAPER_MLD[0]
    b: float = PAPER_MLD[1]
    c: float = PAPER_MLD[2]


@dataclass(frozen=True)
class Settings:
    """target_ltr: unitless; well_low_factor / well_high_factor: the Well Pruned band is
    [low x target, high x target]; mld: equation 3's coefficients; cut_distance_m: the cut point's distance
    from the trunk surface along the branch axis (None: at the branch's first circle); tool_radius_m and
    tool_standoff_m: the pruning tool of the access check (a capsule of that radius, that long)."""

    target_ltr: float = 1.25
    well_low_factor: float = 0.6
    well_high_factor: float = 1.0
    mld: MldCoefficients = field(default_factory=MldCoefficients)
    cut_distance_m: float | None = None
    tool_radius_m: float = 0.015
    tool_standoff_m: float = 0.30

    def band(self, ltr_value: float) -> severity.Band:
        return severity.classify(ltr_value, self.target_ltr, self.well_low_factor, self.well_high_factor)

    def bands(self) -> tuple[severity.Band, severity.Band, severity.Band]:
        return severity.bands(self.target_ltr, self.well_low_factor, self.well_high_factor)

    def with_target(self, target_ltr: float) -> Settings:
        return replace(self, target_ltr=target_ltr)


def default_settings_path() -> Path:
    """The settings file in the user's config folder (it may not exist)."""
    import platformdirs

    return Path(platformdirs.user_config_dir("prunevis")) / "settings.json"


def settings_to_dict(settings: Settings) -> dict:
    data = {"version": SETTINGS_VERSION, **asdict(settings)}
    return data


def _number(path: Path, data: dict, key: str, positive: bool = False, minimum: float | None = None) -> float:
    value = data[key]
    if isinstance(value, bool) or not isinstance(value, (int, float)) or not math.isfinite(value):
        raise PrunevisError(f"{path}: settings: {key!r} must be a finite number, got {value!r}")
    if positive and value <= 0:
        raise PrunevisError(f"{path}: settings: {key!r} must be > 0, got {value}")
    if minimum is not None and value < minimum:
        raise PrunevisError(f"{path}: settings: {key!r} must be >= {minimum}, got {value}")
    return float(value)


def settings_from_dict(data: object, path: Path) -> Settings:
    """Validate a parsed settings document; missing keys take their defaults, unknown keys are errors."""
    if not isinstance(data, dict):
        raise PrunevisError(f"{path}: settings: expected a JSON object")
    known = {"version", "target_ltr", "well_low_factor", "well_high_factor", "mld", "cut_distance_m",
             "tool_radius_m", "tool_standoff_m"}
    unknown = sorted(set(data) - known)
    if unknown:
        raise PrunevisError(f"{path}: settings: unknown key(s) {', '.join(map(repr, unknown))}")
    version = data.get("version", SETTINGS_VERSION)
    if version not in (1, SETTINGS_VERSION) or isinstance(version, bool):
        raise PrunevisError(f"{path}: settings: unsupported version {version!r} (expected 1 or {SETTINGS_VERSION})")
    if version == 1 and {"tool_radius_m", "tool_standoff_m"} & set(data):
        raise PrunevisError(f"{path}: settings: tool_radius_m / tool_standoff_m need version {SETTINGS_VERSION}")
    defaults = Settings()
    kwargs: dict = {}
    if "target_ltr" in data:
        kwargs["target_ltr"] = _number(path, data, "target_ltr", positive=True)
    for key in ("well_low_factor", "well_high_factor"):
        if key in data:
            kwargs[key] = _number(path, data, key, minimum=0.0)
    low = kwargs.get("well_low_factor", defaults.well_low_factor)
    high = kwargs.get("well_high_factor", defaults.well_high_factor)
    if not low < high:
        raise PrunevisError(f"{path}: settings: well_low_factor ({low}) must be below well_high_factor ({high})")
    if "mld" in data:
        mld = data["mld"]
        if not isinstance(mld, dict) or set(mld) - {"a", "b", "c"}:
            raise PrunevisError(f"{path}: settings: 'mld' must be an object with keys a, b, c")
        base = asdict(defaults.mld)
        kwargs["mld"] = MldCoefficients(**{k: _number(path, {**base, **mld}, k) for k in ("a", "b", "c")})
    if data.get("cut_distance_m") is not None:
        kwargs["cut_distance_m"] = _number(path, data, "cut_distance_m", minimum=0.0)
    for key in ("tool_radius_m", "tool_standoff_m"):
        if key in data:
            kwargs[key] = _number(path, data, key, positive=True)
    radius = kwargs.get("tool_radius_m", defaults.tool_radius_m)
    standoff = kwargs.get("tool_standoff_m", defaults.tool_standoff_m)
    if not standoff > radius:
        raise PrunevisError(f"{path}: settings: tool_standoff_m ({standoff}) must exceed tool_radius_m ({radius})")
    return replace(defaults, **kwargs)


def load_settings(path: Path | str | None = None) -> Settings:
    """Read settings from ``path`` (or the user's config folder); defaults where the default file is absent."""
    explicit = path is not None
    p = Path(path) if path is not None else default_settings_path()
    if not p.exists():
        if explicit:
            raise PrunevisError(f"{p}: settings file does not exist")
        return Settings()
    data = read_json(p)
    return settings_from_dict(data, p)


def save_settings(settings: Settings, path: Path | str | None = None) -> Path:
    """Write ``settings`` atomically to ``path`` (or the user's config folder); returns the path written."""
    p = Path(path) if path is not None else default_settings_path()
    settings_from_dict(settings_to_dict(settings), p)  # never write a file we would refuse to read
    write_text_atomic(p, json.dumps(settings_to_dict(settings), indent=2) + "\n")
    return p
