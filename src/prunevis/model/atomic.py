"""Atomic writes: a reader sees the old file (or folder) or the complete new one, never a torn one."""

from __future__ import annotations

import contextlib
import os
import shutil
import tempfile
from collections.abc import Iterator
from pathlib import Path

from ..errors import PrunevisError

ASIDE_SUFFIX = ".prunevis-old"
TEMP_PREFIX = ".prunevis-tmp-"


def _fail(path: Path, exc: OSError) -> PrunevisError:
    return PrunevisError(f"{path}: cannot write: {exc.strerror or exc}")


def write_bytes_atomic(path: Path, data: bytes) -> None:
    """Write ``data`` to a temporary sibling, fsync it, and rename it over ``path``."""
    path = Path(path)
    fd = -1
    tmp = ""
    try:
        path.parent.mkdir(parents=True, exist_ok=True)
        fd, tmp = tempfile.mkstemp(prefix=TEMP_PREFIX, dir=path.parent)
        with os.fdopen(fd, "wb") as handle:
            fd = -1
            handle.write(data)
            handle.flush()
            os.fsync(handle.fileno())
        os.replace(tmp, path)
        tmp = ""
    except OSError as exc:
        raise _fail(path, exc) from None
    finally:
        if fd >= 0:
            os.close(fd)
        if tmp:
            with contextlib.suppress(OSError):
                os.unlink(tmp)


def write_text_atomic(path: Path, text: str) -> None:
    write_bytes_atomic(path, text.encode("utf-8"))


def repair_interrupted_swap(target: Path) -> None:
    """Finish or undo a directory swap that was interrupted (called before reading ``target``).

    If ``target`` is missing but ``target.prunevis-old`` exists, the old folder is put back; if both
    exist, the new one made it into place and the old one is removed.
    """
    target = Path(target)
    aside = target.with_name(target.name + ASIDE_SUFFIX)
    if aside.is_dir():
        if not target.exists():
            os.replace(aside, target)
        else:
            shutil.rmtree(aside, ignore_errors=True)


@contextlib.contextmanager
def atomic_directory(target: Path) -> Iterator[Path]:
    """Yield a temporary sibling folder to fill; on success it replaces ``target`` in two renames.

    An existing ``target`` is first renamed aside, then the new folder renamed into place, then the old
    one removed. ``repair_interrupted_swap`` completes a swap a crash interrupted. On error the
    temporary folder is removed and ``target`` is untouched.
    """
    target = Path(target)
    try:
        target.parent.mkdir(parents=True, exist_ok=True)
        repair_interrupted_swap(target)
        tmp = Path(tempfile.mkdtemp(prefix=TEMP_PREFIX + target.name + "-", dir=target.parent))
    except OSError as exc:
        raise _fail(target, exc) from None
    try:
        yield tmp
        aside = target.with_name(target.name + ASIDE_SUFFIX)
        if target.exists():
            os.replace(target, aside)
        os.replace(tmp, target)
        shutil.rmtree(aside, ignore_errors=True)
    except OSError as exc:
        shutil.rmtree(tmp, ignore_errors=True)
        raise _fail(target, exc) from None
    except BaseException:
        shutil.rmtree(tmp, ignore_errors=True)
        raise
