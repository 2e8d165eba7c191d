"""The short, fixed-seed fuzz campaign CI runs (scripts/fuzz runs the long one)."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]


def test_short_campaign_finds_no_crash_hang_or_memory_blowup() -> None:
    done = subprocess.run([sys.executable, "-m", "tests.fuzz.campaign", "--cases", "300", "--seed", "11"],
                          cwd=ROOT, capture_output=True, text=True, timeout=900)
    assert "| all | 300 |" in done.stdout, done.stdout + done.stderr
    for reader in ("treeqsm-mat", "simpleforest", "archi", "appleqsm"):  # the QSM readers' generated seeds
        assert f"| {reader}.generated |" in done.stdout, done.stdout
    assert done.returncode == 0, done.stdout
    covered = next(line for line in done.stdout.splitlines() if line.startswith("readers covered"))
    for reader in ("canonical", "plan", "treeviz", "cloud.xyz"):  # these need nothing outside the repository
        assert reader in covered, done.stdout
