"""Find the shipped shaders and data by name, in a source checkout or an installed wheel."""

from __future__ import annotations

from importlib import resources
from pathlib import Path


def _package_dir(package: str) -> Path:
    return Path(str(resources.files(package)))


def shader_path(name: str) -> Path:
    """Path of ``shaders/<name>`` (``name`` like ``"tree.vert.glsl"``)."""
    return _package_dir("prunevis.shaders") / name


def data_path(*parts: str) -> Path:
    """Path inside the bundled ``data/`` folder."""
    return _package_dir("prunevis.data").joinpath(*parts)


def sample_tree_path(name: str = "indoor1") -> Path:
    """The bundled sample tree directory (made by ``scripts/make-sample-data``)."""
    return data_path("trees", name)
