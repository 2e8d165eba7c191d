"""A fuzz campaign over every reader: mutate real and generated files, check that only PrunevisError escapes.

    python -m tests.fuzz.campaign --cases 10000 --seed 1     (scripts/fuzz runs this)

Each case copies nothing: it mutates one file of a prepared working copy in place, calls the reader, and
restores the file. Outcomes: ``error`` (a one-line PrunevisError: what we want for junk), ``read`` (the
mutation left a readable input), ``crash`` (any other exception), ``hang`` (over the time bound),
``memory`` (MemoryError under the address-space limit). Exit status 1 when any crash, hang or memory
case was found; each is listed with its seed so it can be replayed and turned into a regression test.
"""

from __future__ import annotations

import argparse
import functools
import os
import random
import re
import resource
import shutil
import signal
import subprocess
import sys
import tempfile
import time
import traceback
import warnings
from collections import Counter, defaultdict
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path

from prunevis.errors import PrunevisError

from .qsm_targets import QSM_FILES, qsm_folders, read_qsm_target, target_name

REAL = Path(__file__).resolve().parents[2].parent / "shared" / "real"
TREEVIZ_SMALL = Path(__file__).resolve().parents[1] / "fixtures" / "treeviz-small"  # when tree4 is absent
# readers fuzzed only on real files, and the file or folder each needs (reported when it is missing)
REAL_INPUTS = {"obj": REAL / "treeviz" / "tree4" / "tree.obj", "qsm": REAL / "qsm" / "Tree_1_TreeQSM.txt",
               "capture": REAL / "datr-apple", "rgbd": REAL / "datr-apple", "cloud.ply": REAL / "datr-apple",
               "cloud.pcd": REAL / "treeviz" / "tree1" / "BranchCircles" / "layers10" / "layer_0.pcd"}
TIME_LIMIT_S = 10.0
CONFIRM_START_S = 20.0  # a fresh interpreter imports numpy, Open3D, ... first
MEMORY_LIMIT_BYTES = 8 * 1024**3


@dataclass
class Target:
    name: str
    root: Path
    files: list[Path]
    read: Callable[[Path], object]


# ----------------------------------------------------------------------------------------------- mutators

NUMBER = re.compile(rb"-?\d+(?:\.\d+)?(?:[eE][-+]?\d+)?")
COUNT = re.compile(rb"(element \w+ |POINTS |WIDTH |HEIGHT |\"(?:width|height)\": ?)(\d+)")
SPECIALS = [b"nan", b"-nan", b"inf", b"-inf", b"1e308", b"-0", b"0", b"-1", b"1e-320", b"", b"x", b"99999999999"]


def truncate(data: bytes, rng: random.Random) -> bytes:
    return data[: rng.randrange(len(data))] if data else data


def bitflip(data: bytes, rng: random.Random) -> bytes:
    if not data:
        return data
    out = bytearray(data)
    for _ in range(rng.randint(1, 8)):
        i = rng.randrange(len(out))
        out[i] ^= 1 << rng.randrange(8)
    return bytes(out)


def numbers(data: bytes, rng: random.Random) -> bytes:
    spans = [m.span() for m in NUMBER.finditer(data[:200_000])]
    if not spans:
        return data + rng.choice(SPECIALS)
    out = data
    for start, end in sorted(rng.sample(spans, min(len(spans), rng.randint(1, 4))), reverse=True):
        out = out[:start] + rng.choice(SPECIALS) + out[end:]
    return out


def huge_count(data: bytes, rng: random.Random) -> bytes:
    matches = list(COUNT.finditer(data[:4096]))
    if not matches:
        return numbers(data, rng)
    m = rng.choice(matches)
    return data[: m.start(2)] + rng.choice([b"1000000000000", b"4294967295", b"-5", b"0"]) + data[m.end(2):]


def empty(data: bytes, rng: random.Random) -> bytes:
    return b""


def encoding(data: bytes, rng: random.Random) -> bytes:
    text = data.decode("latin-1")
    return text.encode(rng.choice(["utf-16", "utf-32", "cp1252"]), errors="replace") if rng.random() < 0.5 \
        else bytes(rng.randrange(128, 256) for _ in range(64)) + data


def junk_lines(data: bytes, rng: random.Random) -> bytes:
    lines = data.split(b"\n")
    i = rng.randrange(len(lines) + 1)
    junk = rng.choice([b"hello world", b"1 2", b"1 2 3 4 5 6 7 8 9", b"\xff\xfe", b"f 1 2 3", b"v 1e308 nan 0"])
    return b"\n".join(lines[:i] + [junk] * rng.randint(1, 3) + lines[i:])


MUTATORS: dict[str, Callable[[bytes, random.Random], bytes]] = {
    "truncate": truncate, "bitflip": bitflip, "numbers": numbers, "huge-count": huge_count, "empty": empty,
    "encoding": encoding, "junk-lines": junk_lines,
}
STRUCTURAL = ("folder-for-file", "symlink-loop", "deleted", "dev-zero")


def apply_structural(kind: str, path: Path) -> None:
    path.unlink()
    if kind == "folder-for-file":
        path.mkdir()
    elif kind == "symlink-loop":
        path.symlink_to(path.name)
    elif kind == "dev-zero":
        path.symlink_to("/dev/zero")


# ------------------------------------------------------------------------------------------------ targets

def read_target(name: str, root: Path) -> object:
    """Call the reader of target ``name`` on its working copy ``root`` (also used by --confirm)."""
    from prunevis.model import load_tree

    if name in ("canonical", "treeviz"):
        return load_tree(root)
    if name == "plan":
        from prunevis.pruning.plan import read_plan

        return read_plan(root / "plan.json")
    if name == "obj":
        from prunevis.model.obj import read_obj

        return read_obj(root / "tree.obj")
    if name == "qsm":
        return load_tree(root / "tree_qsm.txt")
    if target_name(name) in QSM_FILES:
        return read_qsm_target(name, root)
    if name == "capture":
        from prunevis.recon.capture import read_capture

        return read_capture(root)
    if name == "rgbd":
        from prunevis.stereo.camera import read_camera, read_color, read_depth_mm

        return (read_camera(root / "intrinsics.json"), read_color(root / "color.png"),
                read_depth_mm(root / "depth_mm.png"))
    if name.startswith("cloud."):
        from prunevis.recon.clouds import read_cloud

        return read_cloud(root / (("layer" if name == "cloud.pcd" else "points") + name[5:]))
    raise ValueError(f"unknown target {name!r}")


def _files(root: Path, limit_bytes: int = 8 * 1024**2) -> list[Path]:
    return sorted(p for p in root.rglob("*") if p.is_file() and p.stat().st_size <= limit_bytes)


def build_targets(work: Path) -> list[Target]:
    """Working copies of each reader's inputs: generated ones always, real ones where shared/real exists."""
    from prunevis.model import load_tree, write_tree_dir
    from prunevis.pruning.plan import make_plan, read_plan, write_plan
    from prunevis.synth.tree import generate_tree

    targets = []
    tree = generate_tree(3, n_branches=10)
    canonical = write_tree_dir(tree, work / "canonical", sides=6)
    targets.append(Target("canonical", canonical, _files(canonical), load_tree))
    plan = write_plan(make_plan(tree, [tree.branches[0].id]), work / "plan" / "plan.json")
    targets.append(Target("plan", plan.parent, [plan], lambda root: read_plan(root / "plan.json")))
    tv = work / "treeviz"
    shutil.copytree(REAL / "treeviz" / "tree4" if (REAL / "treeviz" / "tree4").is_dir() else TREEVIZ_SMALL, tv)
    (tv / "tree.obj").unlink(missing_ok=True)  # meshes are fuzzed below, through the PLY parts and the OBJ target
    targets.append(Target("treeviz", tv, _files(tv, 400_000), load_tree))
    if (REAL / "treeviz" / "tree4").is_dir():
        obj = work / "obj"
        obj.mkdir()
        shutil.copy(REAL / "treeviz" / "tree4" / "tree.obj", obj / "tree.obj")
        from prunevis.model.obj import read_obj

        targets.append(Target("obj", obj, [obj / "tree.obj"], lambda root: read_obj(root / "tree.obj")))
    if (REAL / "qsm").is_dir():
        q = work / "qsm"
        q.mkdir()
        shutil.copy(REAL / "qsm" / "Tree_1_TreeQSM.txt", q / "tree_qsm.txt")
        targets.append(Target("qsm", q, [q / "tree_qsm.txt"], lambda root: load_tree(root / "tree_qsm.txt")))
    for name, folder, path in qsm_folders(work, REAL):
        targets.append(Target(name, folder, [path], functools.partial(read_qsm_target, name)))
    targets += _cloud_and_capture_targets(work)
    targets += _stereo_targets(work)
    return targets


def _stereo_targets(work: Path) -> list[Target]:
    """The citrus route's RGB-D inputs: intrinsics JSON, colour and depth images (the real DATR frame)."""
    datr = REAL / "datr-apple"
    if not datr.is_dir():
        return []
    from prunevis.stereo.camera import read_camera, read_color, read_depth_mm

    folder = work / "rgbd"
    folder.mkdir()
    for name in ("frame_00001_color.png", "frame_00001_depth_mm.png", "frame_00001_intrinsics.json"):
        shutil.copy(datr / name, folder / name.replace("frame_00001_", ""))

    def read(root: Path) -> object:
        return (read_camera(root / "intrinsics.json"), read_color(root / "color.png"),
                read_depth_mm(root / "depth_mm.png"))

    return [Target("rgbd", folder, _files(folder), read)]


def _cloud_and_capture_targets(work: Path) -> list[Target]:
    try:
        from prunevis.recon.capture import read_capture
        from prunevis.recon.clouds import read_cloud
    except ModuleNotFoundError:
        return []
    out = []
    clouds = work / "clouds"
    clouds.mkdir()
    pcd = REAL / "treeviz" / "tree1" / "BranchCircles" / "layers10" / "layer_0.pcd"
    if pcd.is_file():
        shutil.copy(pcd, clouds / "layer.pcd")
    datr = REAL / "datr-apple"
    if datr.is_dir():
        head, _, body = (datr / "frame_00001_points.ply").read_bytes().partition(b"end_header\n")
        n = 2000
        head = re.sub(rb"element vertex \d+", b"element vertex %d" % n, head)
        (clouds / "points.ply").write_bytes(head + b"end_header\n" + body[: n * 24])
        cap = work / "capture" / "front"
        cap.mkdir(parents=True)
        shutil.copy(datr / "frame_00001_depth_mm.png", cap / "depth.png")
        shutil.copy(datr / "frame_00001_intrinsics.json", cap / "intrinsics.json")
        out.append(Target("capture", cap.parent, _files(cap.parent), read_capture))
    (clouds / "points.xyz").write_text("".join(f"{i * 0.01} {i * 0.02} {i * 0.03}\n" for i in range(200)))
    for f in _files(clouds):
        out.append(Target(f"cloud{f.suffix}", clouds, [f], lambda root, name=f.name: read_cloud(root / name)))
    return out


# ------------------------------------------------------------------------------------------------ running

def _call(target: Target) -> tuple[str, str]:
    """Call the reader (in a forked child); return (outcome, detail)."""
    try:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            target.read(target.root)
        return "read", ""
    except PrunevisError as exc:
        text = str(exc)
        return ("error", text) if "\n" not in text else ("crash", "multi-line error: " + text)
    except MemoryError:
        return "memory", "MemoryError"
    except Exception as exc:  # noqa: BLE001 - this is what the campaign looks for
        where = traceback.extract_tb(exc.__traceback__)[-1]
        first = f"{type(exc).__name__}: {exc}".splitlines()[0][:300]
        return "crash", f"{first} @ {where.filename.rsplit('/', 2)[-1]}:{where.lineno}"


def _in_child(target: Target) -> tuple[str, str]:
    """Run the reader in a forked child with a memory limit, killed after TIME_LIMIT_S (C code included)."""
    read_end, write_end = os.pipe()
    pid = os.fork()
    if pid == 0:  # child
        os.close(read_end)
        try:
            quiet = os.open(os.devnull, os.O_WRONLY)  # C libraries (Open3D, RPly) print their own warnings
            os.dup2(quiet, 1)
            os.dup2(quiet, 2)
            resource.setrlimit(resource.RLIMIT_AS, (MEMORY_LIMIT_BYTES, MEMORY_LIMIT_BYTES))
            outcome, detail = _call(target)
            os.write(write_end, f"{outcome}\t{detail}".encode(errors="replace")[:4000])
        finally:
            os._exit(0)
    os.close(write_end)
    deadline = time.monotonic() + TIME_LIMIT_S
    while True:
        done, status = os.waitpid(pid, os.WNOHANG)
        if done:
            break
        if time.monotonic() > deadline:
            os.kill(pid, signal.SIGKILL)
            os.waitpid(pid, 0)
            os.close(read_end)
            return "hang", f"over {TIME_LIMIT_S:.0f} s"
        time.sleep(0.002)
    data = os.read(read_end, 8192).decode(errors="replace")
    os.close(read_end)
    if not data:
        return "crash", f"reader process died (status {status})"
    outcome, _, detail = data.partition("\t")
    return outcome, detail


def _confirm(target: Target) -> tuple[str, str]:
    """Run the reader in a fresh interpreter (no fork) with the same bounds; its outcome is the case's."""
    command = [sys.executable, "-m", "tests.fuzz.campaign", "--confirm", target.name, str(target.root)]
    try:
        done = subprocess.run(command, capture_output=True, text=True, timeout=TIME_LIMIT_S + CONFIRM_START_S,
                              cwd=Path(__file__).resolve().parents[2])
    except subprocess.TimeoutExpired:
        return "hang", f"over {TIME_LIMIT_S:.0f} s, also in a fresh process"
    last = (done.stdout.strip().splitlines() or ["crash\tno outcome printed: " + done.stderr[-300:]])[-1]
    outcome, _, detail = last.partition("\t")
    return outcome, detail


def run_case(target: Target, rng: random.Random) -> tuple[str, str, str]:
    """One mutation of one file of ``target``; returns (mutation, outcome, detail). The file is restored."""
    path = rng.choice(target.files)
    original = path.read_bytes()
    structural = rng.random() < 0.08
    mutation = rng.choice(STRUCTURAL) if structural else rng.choice(list(MUTATORS))
    try:
        if structural:
            apply_structural(mutation, path)
        else:
            path.write_bytes(MUTATORS[mutation](original, rng))
        outcome, detail = _in_child(target)
        if outcome == "hang":  # a forked child can deadlock on locks its parent's threads held: confirm afresh
            outcome, detail = _confirm(target)
    finally:
        if path.is_symlink() or path.is_file():
            path.unlink()
        elif path.is_dir():
            shutil.rmtree(path)
        path.write_bytes(original)
    return f"{path.relative_to(target.root)}:{mutation}", outcome, detail


def campaign(cases: int, seed: int, only: str | None = None) -> tuple[Counter, list[str], float]:
    with tempfile.TemporaryDirectory(prefix="prunevis-fuzz-") as tmp:
        targets = [t for t in build_targets(Path(tmp)) if only in (None, t.name, target_name(t.name))]
        if not targets:
            raise SystemExit(f"no reader named {only!r} has inputs here (see --help)")
        counts: Counter = Counter()
        findings: list[str] = []
        start = time.perf_counter()
        for i in range(cases):
            rng = random.Random(seed * 1_000_003 + i)
            target = targets[i % len(targets)]
            what, outcome, detail = run_case(target, rng)
            counts[(target.name, outcome)] += 1
            if outcome in ("crash", "hang", "memory"):
                findings.append(f"case {i} seed {seed} [{target.name}] {what}: {outcome}: {detail}")
        return counts, findings, time.perf_counter() - start


def table(counts: Counter) -> str:
    outcomes = ["error", "read", "crash", "hang", "memory"]
    by_target: dict[str, Counter] = defaultdict(Counter)
    for (name, outcome), n in counts.items():
        by_target[name][outcome] += n
    rows = ["| reader | cases | " + " | ".join(outcomes) + " |", "|---|---:|" + "---:|" * len(outcomes)]
    for name in sorted(by_target):
        c = by_target[name]
        rows.append(f"| {name} | {sum(c.values())} | " + " | ".join(str(c[o]) for o in outcomes) + " |")
    total = Counter()
    for c in by_target.values():
        total.update(c)
    rows.append(f"| all | {sum(total.values())} | " + " | ".join(str(total[o]) for o in outcomes) + " |")
    return "\n".join(rows)


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--cases", type=int, default=10_000)
    parser.add_argument("--seed", type=int, default=1)
    parser.add_argument("--confirm", nargs=2, metavar=("READER", "ROOT"), help=argparse.SUPPRESS)
    parser.add_argument("--only", help="one reader (canonical, plan, treeviz, obj, qsm, treeqsm-mat, simpleforest, "
                        "archi, appleqsm, capture, cloud.pcd, ...; archi also runs archi.generated)")
    args = parser.parse_args(argv)
    if args.confirm:
        name, root = args.confirm
        resource.setrlimit(resource.RLIMIT_AS, (MEMORY_LIMIT_BYTES, MEMORY_LIMIT_BYTES))
        print("\t".join(_call(Target(name, Path(root), [], functools.partial(read_target, name)))))
        return 0
    counts, findings, seconds = campaign(args.cases, args.seed, args.only)
    print(table(counts))
    print(f"\n{sum(counts.values())} cases in {seconds:.1f} s, {len(findings)} findings")
    for line in findings[:50]:
        print(" -", line)
    covered = sorted({name for name, _ in counts})
    missing = {} if args.only else {n: p for n, p in REAL_INPUTS.items() if n not in covered}
    print(f"readers covered ({len(covered)}): {', '.join(covered)}")
    for name, path in sorted(missing.items()):
        print(f"reader not covered: {name} (its real input {path} is missing)")
    if missing and os.environ.get("CI"):
        print("CI must cover every reader: the real data in shared/real is missing")
        return 1
    return 1 if findings else 0


if __name__ == "__main__":
    sys.exit(main())
