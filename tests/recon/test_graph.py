import numpy as np

from prunevis.recon.graph import column_max, column_min, distinct_rows, voxelise


def test_column_bounds_are_numpys_min_and_max_down_the_rows():
    rng = np.random.default_rng(2)
    for a in (rng.normal(size=(1, 3)), rng.normal(size=(5000, 3)) + 1e6, rng.integers(-9, 9, size=(300, 4)),
              np.where(rng.random((50, 3)) < 0.1, np.nan, rng.normal(size=(50, 3)))):
        for mine, numpys in ((column_min(a), a.min(axis=0)), (column_max(a), a.max(axis=0))):
            assert mine.dtype == numpys.dtype
            assert np.array_equal(mine, numpys, equal_nan=True)


def test_distinct_rows_are_numpys_unique_rows():
    rng = np.random.default_rng(3)
    for n in (0, 1, 2, 7, 500):
        points = np.round(rng.normal(size=(n, 3)), 1)  # many repeats
        points = np.vstack([points, points[: n // 2]])
        assert np.array_equal(distinct_rows(points), np.unique(points, axis=0))


def test_voxelise_orders_voxels_as_unique_rows_of_their_keys():
    rng = np.random.default_rng(4)
    points = rng.uniform(-1.0, 1.0, size=(2000, 3)) + 1e6  # UTM-sized: keys from the cloud's own corner
    of_point, centres, counts = voxelise(points, 0.25)
    keys = np.floor((points - points.min(axis=0)) / 0.25).astype(np.int64)
    _, inverse, expected_counts = np.unique(keys, axis=0, return_inverse=True, return_counts=True)
    assert np.array_equal(of_point, inverse.reshape(-1))
    assert np.array_equal(counts, expected_counts)
    for v in (0, len(counts) // 2, len(counts) - 1):
        assert np.allclose(centres[v], points[of_point == v].mean(axis=0), rtol=0, atol=1e-9)
