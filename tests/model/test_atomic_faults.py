"""Writes are atomic for real: a writer killed with SIGKILL at random moments leaves the old or the new
version, never a torn one; a full disk or a read-only folder gives a clear error and loses nothing."""

from __future__ import annotations

import errno
import os
import random
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

from prunevis.errors import PrunevisError
from prunevis.model import read_tree_dir, write_tree_dir
from prunevis.model.atomic import write_text_atomic
from tests.conftest import simple_tree

WRITER = """
import sys, itertools
from pathlib import Path
from prunevis.model import write_tree_dir
from prunevis.model.atomic import write_text_atomic
from tests.conftest import simple_tree
target, kind = Path(sys.argv[1]), sys.argv[2]
trees = [simple_tree(3), simple_tree(5)]
print("ready", flush=True)
for i in itertools.count():
    if kind == "tree":
        write_tree_dir(trees[i % 2], target, sides=24)
    else:
        write_text_atomic(target, ("A" if i % 2 else "B") * 200_000 + "\\nend\\n")
"""

ROOT = Path(__file__).resolve().parents[2]


def _kill_many(target: Path, kind: str, rounds: int, check) -> None:
    rng = random.Random(7)
    for _ in range(rounds):
        child = subprocess.Popen([sys.executable, "-c", WRITER, str(target), kind], cwd=ROOT,
                                 stdout=subprocess.PIPE, text=True)
        assert child.stdout.readline().strip() == "ready"
        time.sleep(rng.uniform(0.0, 0.25))
        os.kill(child.pid, signal.SIGKILL)
        child.wait()
        check()


def test_a_tree_directory_survives_kill_9_mid_write(tmp_path: Path) -> None:
    target = tmp_path / "tree"
    write_tree_dir(simple_tree(3), target)

    def check() -> None:
        tree = read_tree_dir(target)  # repairs an interrupted swap first
        assert len(tree.branches) in (3, 5)
        assert all(len(b.mesh.faces) > 0 for b in tree.branches)

    _kill_many(target, "tree", 15, check)


def test_a_plan_file_survives_kill_9_mid_write(tmp_path: Path) -> None:
    target = tmp_path / "plan.json"
    write_text_atomic(target, "B" * 200_000 + "\nend\n")

    def check() -> None:
        text = target.read_text()
        assert text in ("A" * 200_000 + "\nend\n", "B" * 200_000 + "\nend\n")

    _kill_many(target, "text", 15, check)


def test_a_full_disk_loses_nothing(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    target = tmp_path / "tree"
    write_tree_dir(simple_tree(3), target)
    before = sorted(p.relative_to(target) for p in target.rglob("*"))
    real_write = Path.write_text

    def full(self: Path, *args: object, **kwargs: object) -> int:
        if self.name == "tree.obj":
            raise OSError(errno.ENOSPC, os.strerror(errno.ENOSPC), str(self))
        return real_write(self, *args, **kwargs)

    monkeypatch.setattr(Path, "write_text", full)
    with pytest.raises(PrunevisError, match="No space left on device"):
        write_tree_dir(simple_tree(5), target)
    monkeypatch.undo()
    assert len(read_tree_dir(target).branches) == 3
    assert sorted(p.relative_to(target) for p in target.rglob("*")) == before
    assert sorted(p.name for p in tmp_path.iterdir()) == ["tree"]  # no temporary folder left behind


def test_a_read_only_folder_gives_a_clear_error_and_keeps_the_old_file(tmp_path: Path) -> None:
    """As root (who may write anywhere) the folder is made immutable with chattr +i; otherwise chmod 555."""
    folder = tmp_path / "ro"
    folder.mkdir()
    write_text_atomic(folder / "plan.json", "old")
    root = os.geteuid() == 0
    if root:
        done = subprocess.run(["chattr", "+i", str(folder)], capture_output=True, text=True)
        if done.returncode != 0:
            pytest.skip(f"running as root and chattr +i is not available here: {done.stderr.strip()}")
    else:
        folder.chmod(0o555)
    try:
        with pytest.raises(PrunevisError, match=r"plan.json: cannot write: (Permission denied|Operation not)"):
            write_text_atomic(folder / "plan.json", "new")
        assert (folder / "plan.json").read_text() == "old"
        assert sorted(p.name for p in folder.iterdir()) == ["plan.json"]
    finally:
        if root:
            subprocess.run(["chattr", "-i", str(folder)], check=True)
        folder.chmod(0o755)
