"""Many trees in one run: per-tree work on a Dask cluster (local by default), resumable, one result table."""
