"""The tree model, tree directories and layouts, and the circle-to-mesh builder (no Qt, no GL)."""

from .layouts import LAYOUTS, load_tree
from .tree import Branch, BranchTruth, Cylinder, GroundTruth, Mesh, Photo, StackedCircles, Tree, Trunk
from .treedir import read_tree_dir, write_tree_dir

__all__ = [
    "LAYOUTS", "Branch", "BranchTruth", "Cylinder", "GroundTruth", "Mesh", "Photo", "StackedCircles",
    "Tree", "Trunk", "load_tree", "read_tree_dir", "write_tree_dir",
]
