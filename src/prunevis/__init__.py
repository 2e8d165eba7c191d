"""prunevis: dormant pruning of fruit trees (viewer, pruning simulator, reconstruction, evaluation)."""

__version__ = "0.1.0"
