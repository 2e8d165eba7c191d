"""TreeViz loading: ``prunevis info`` on the real trees against ``prunevis --help`` in the same run.

    scripts/bench treeviz

Prints the median wall and CPU seconds of five runs of each command, and the ratio of each to the
baseline (``prunevis --help``: interpreter start, package import, argument parsing). In-process, it also
times the phases of reading tree4 (OBJ parse, registration of the mesh parts, the whole read).
"""

from __future__ import annotations

import resource
import statistics
import subprocess
import sys
import time
import warnings
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
REAL = ROOT.parent / "shared" / "real" / "treeviz"
RUNS = 5


def _say(text: str) -> None:
    sys.stdout.write(text + "\n")
    sys.stdout.flush()


def _timed(cmd: list[str]) -> tuple[float, float]:
    before = resource.getrusage(resource.RUSAGE_CHILDREN)
    start = time.perf_counter()
    subprocess.run(cmd, check=True, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    wall = time.perf_counter() - start
    after = resource.getrusage(resource.RUSAGE_CHILDREN)
    return wall, (after.ru_utime - before.ru_utime) + (after.ru_stime - before.ru_stime)


def _median(cmd: list[str]) -> tuple[float, float]:
    runs = [_timed(cmd) for _ in range(RUNS)]
    return statistics.median(r[0] for r in runs), statistics.median(r[1] for r in runs)


def _phases(tree: Path) -> None:
    import numpy as np

    from prunevis.model import meshmatch
    from prunevis.model.treeviz import read
    from prunevis.model.treeviz_meshes import read_mesh_parts

    warnings.simplefilter("ignore")
    read(tree)  # warm
    t0 = time.process_time()
    parts = read_mesh_parts(tree)
    t1 = time.process_time()
    cyl = np.array([np.loadtxt(tree / "Cylinder" / f"cylinderpara_{i}.txt") for i in range(len(parts.branches))])
    axes = cyl[:, 3:6] / np.linalg.norm(cyl[:, 3:6], axis=1, keepdims=True)
    t2 = time.process_time()
    meshmatch.register_parts([m.vertices for m in parts.branches], parts.trunk.vertices, cyl[:, :3], axes,
                             cyl[:, 7], np.array([0.26, -1.79, 0.0]))
    t3 = time.process_time()
    read(tree)
    t4 = time.process_time()
    _say(f"tree4 in-process CPU: OBJ parse {t1 - t0:.3f} s, registration {t3 - t2:.3f} s, whole read {t4 - t3:.3f} s")


def main() -> int:
    exe = str(Path(sys.executable).with_name("prunevis"))
    base_wall, base_cpu = _median([exe, "--help"])
    _say(f"baseline prunevis --help: wall {base_wall:.3f} s, CPU {base_cpu:.3f} s (median of {RUNS})")
    for name in ("tree4", "tree1"):
        tree = REAL / name
        if not tree.exists():
            _say(f"{name}: skipped, {tree} is absent")
            continue
        wall, cpu = _median([exe, "info", str(tree)])
        _say(f"prunevis info {name}: wall {wall:.3f} s ({wall / base_wall:.1f}x baseline), "
              f"CPU {cpu:.3f} s ({cpu / base_cpu:.1f}x baseline)")
    if (REAL / "tree4").exists():
        _phases(REAL / "tree4")
    return 0


if __name__ == "__main__":
    sys.exit(main())
