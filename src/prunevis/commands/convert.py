"""``prunevis convert IN OUT [--to FORMAT]``: write a tree of any layout as another tool reads it."""

from __future__ import annotations

import argparse
import warnings
from pathlib import Path

HELP = ("convert a tree (any layout: prunevis, TreeViz, TreeQSM, SimpleForest, aRchi, AppleQSM) to a prunevis "
        "directory, TreeQSM text, an rTwig-named cylinder CSV or a mesh (OBJ/PLY, one part per branch)")

FORMATS = {"canonical": "prunevis tree directory", "treeqsm": "TreeQSM 15-column text (.txt)",
           "csv": "cylinder CSV in rTwig's standardised column names (.csv)",
           "obj": "OBJ mesh, one object per branch (.obj)", "ply": "PLY mesh, a part index per face (.ply)"}
BY_SUFFIX = {".txt": "treeqsm", ".csv": "csv", ".obj": "obj", ".ply": "ply", "": "canonical"}


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("input", metavar="IN", help="the tree to convert (any layout, detected by content)")
    parser.add_argument("output", metavar="OUT", help="where to write it (replaced atomically)")
    parser.add_argument("--to", choices=tuple(FORMATS), default=None,
                        help="output format (default from OUT's extension: .txt TreeQSM, .csv cylinder CSV, "
                        ".obj, .ply, no extension a prunevis directory)")
    parser.add_argument("--sides", type=int, default=16, help="ring sides of meshes built from circles (16)")


def output_format(output: Path, to: str | None) -> str:
    from ..errors import PrunevisError

    if to is not None:
        return to
    fmt = BY_SUFFIX.get(output.suffix.lower())
    if fmt is None:
        raise PrunevisError(f"{output}: cannot tell the format from the extension {output.suffix!r}; "
                            f"use --to ({', '.join(FORMATS)})")
    return fmt


def convert(input_path: Path, output: Path, fmt: str, sides: int = 16) -> list[str]:
    """Read ``input_path`` and write it to ``output`` as ``fmt``; returns what could not be written."""
    from ..model import load_tree, write_tree_dir
    from ..model.atomic import write_bytes_atomic, write_text_atomic
    from ..model.cylinders import secondary_note

    tree = load_tree(input_path)
    note = secondary_note(tree)
    lost = [] if note is None else [note]
    if fmt == "canonical":
        write_tree_dir(tree, output, sides=sides)
    elif fmt in ("obj", "ply"):
        from ..model.mesh_write import obj_bytes, ply_bytes

        write_bytes_atomic(output, (obj_bytes if fmt == "obj" else ply_bytes)(tree, sides))
    else:
        from ..model.qsm_write import rtwig_csv_text, tree_cylinders, treeqsm_text

        cylinders, more = tree_cylinders(tree)
        write_text_atomic(output, (treeqsm_text if fmt == "treeqsm" else rtwig_csv_text)(cylinders))
        lost += more
    return lost


def run(args: argparse.Namespace) -> int:
    from ..errors import PrunevisError, PrunevisWarning

    if args.sides < 3:
        raise PrunevisError(f"--sides must be at least 3, got {args.sides}")
    output = Path(args.output)
    fmt = output_format(output, args.to)
    if Path(args.input).resolve() == output.resolve():
        raise PrunevisError(f"{output}: the output would replace the input")
    for message in convert(Path(args.input), output, fmt, args.sides):
        warnings.warn(f"{output}: {message}", PrunevisWarning, stacklevel=1)
    print(f"wrote {output} ({FORMATS[fmt]})")
    return 0
