"""The wheel ships every package, the shaders and the bundled data (the list in pyproject is explicit)."""

from __future__ import annotations

import re
import sys
from pathlib import Path

if sys.version_info >= (3, 11):
    import tomllib
else:  # Python 3.10
    import tomli as tomllib

ROOT = Path(__file__).resolve().parents[1]


def test_every_package_is_listed_in_pyproject() -> None:
    config = tomllib.loads((ROOT / "pyproject.toml").read_text())["tool"]["setuptools"]
    listed = set(config["packages"])
    found = {".".join(p.parent.relative_to(ROOT / "src").parts) for p in (ROOT / "src").rglob("__init__.py")}
    assert found <= listed, f"add to [tool.setuptools] packages: {sorted(found - listed)}"
    assert config["package-dir"]["prunevis.shaders"] == "shaders"


def test_resources_are_found_by_name() -> None:
    from prunevis.resources import data_path, shader_path

    assert shader_path("x.glsl").parent == ROOT / "shaders"
    assert data_path().resolve() == (ROOT / "data").resolve()


def test_version_matches() -> None:
    import prunevis

    text = (ROOT / "pyproject.toml").read_text()
    assert re.search(r'^version = "([^"]+)"', text, re.M).group(1) == prunevis.__version__
