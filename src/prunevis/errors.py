"""One error family for everything a user can get wrong."""

from __future__ import annotations

from pathlib import Path


class PrunevisError(Exception):
    """Base of every error that reaches the user as one line."""


class TreeFormatError(PrunevisError):
    """A file or directory that cannot be read as a tree (or part of one).

    ``path`` names the file, ``line`` the 1-based line where there is one, ``reason`` what is wrong.
    """

    def __init__(self, path: str | Path, reason: str, line: int | None = None) -> None:
        self.path = Path(path)
        self.reason = reason
        self.line = line
        where = f"{self.path}:{line}" if line is not None else f"{self.path}"
        super().__init__(f"{where}: {reason}")


class PruningError(PrunevisError):
    """An impossible pruning request (unknown branch, empty criteria, target <= 0, ...)."""


class PrunevisWarning(UserWarning):
    """Something was read but repaired or dropped; the message names the file."""
